"""The flat evaluation plan (fabric/plan.py) against the transform tree it is compiled from.

At random states the four root channels and the final joint acceleration agree to 1e-9 (relative to the
channel's scale), on the particle, planar-arm and Franka cubby fabrics; a short simulated run with the plan
follows the tree's run step by step.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fabricctl.compile import compile_fabric
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric.plan import Plan
from fabricctl.sim.runner import run

ROOT = Path(__file__).resolve().parents[1]
TOL = 1e-9


def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= TOL * scale, f"{what}: plan differs from the tree by {err:.3e} (scale {scale:.3e})"


def compare(fabric, q: np.ndarray, qd: np.ndarray) -> None:
    assert isinstance(fabric.plan, Plan)
    tree = fabric.tree.evaluate(q, qd).filled(fabric.tree.dim)
    plan = fabric.plan.channels(q, qd)
    for name, a, b in zip(("geometry", "energy", "forcing", "execution"), plan._parts(), tree._parts(), strict=True):
        _close(a.dense(), b.dense(), f"{name}.M")
        _close(a.f, b.f, f"{name}.f")
    _close(fabric.accel(q, qd), fabric.reference_accel(q, qd), "q̈")
    assert fabric.plan.goal_distance() == pytest.approx(
        float(np.linalg.norm(fabric.tree.node(fabric.goal_space).x)), rel=1e-12, abs=1e-12
    )


def runtime(scene: str) -> SceneRuntime:
    cfg, _ = load_scene(ROOT / "scenes" / scene)
    return SceneRuntime.build(cfg, ROOT / "scenes")


def fabric_for(rt: SceneRuntime, behavior, problem):
    circles = rt.circles if problem.obstacles is None else [rt.circles[i] for i in problem.obstacles]
    limits = None
    if problem.joint_limits is not None:
        limits = (np.array(problem.joint_limits.lower), np.array(problem.joint_limits.upper))
    return compile_fabric(
        behavior,
        rt.system,
        np.array(problem.target, dtype=float),
        circles,
        limits,
        rt.boxes,
        list(rt.cubbies.values()),
        rt.cubbies.get(problem.goal_cubby) if problem.goal_cubby else None,
        fast=True,
    )


# ------------------------------------------------------------------------------------------------ particles
PARTICLE_BEHAVIORS = sorted(  # behaviour files (layer files have top-level `terms:`)
    p.name
    for p in (ROOT / "behaviors/particles").glob("*.yaml")
    if not any(line.startswith("terms:") for line in p.read_text().splitlines())
)


@pytest.fixture(scope="module")
def particles():
    return runtime("particles.yaml")


@pytest.mark.parametrize("name", PARTICLE_BEHAVIORS)
def test_particle_fabrics(particles, name):
    b = load_behavior(ROOT / "behaviors/particles" / name).config
    rng = np.random.default_rng(11)
    for problem in particles.problems()[:3]:
        f = fabric_for(particles, b, problem)
        for _ in range(10):
            while True:
                q = rng.uniform(-3.5, 3.5, 2)
                if all(np.linalg.norm(q - c) > 1.05 * r for c, r in particles.circles):
                    break
            compare(f, q, rng.normal(scale=2.0, size=2))


# ------------------------------------------------------------------------------------------------ planar arm
@pytest.mark.skipif(not (ROOT / "scenes/planar_arm.yaml").exists(), reason="no planar-arm scene")
@pytest.mark.parametrize("name", ["geometric.yaml", "lagrangian.yaml"])
def test_planar_arm_fabrics(name):
    rt = runtime("planar_arm.yaml")
    b = load_behavior(ROOT / "behaviors/planar_arm" / name).config
    rng = np.random.default_rng(5)
    for problem in rt.problems():
        f = fabric_for(rt, b, problem)
        for _ in range(10):
            q = np.array(problem.start) + rng.normal(scale=0.4, size=3)
            compare(f, q, rng.normal(size=3))


# ------------------------------------------------------------------------------------------------ Franka
@pytest.fixture(scope="module")
def franka():
    return runtime("franka_cubbies.yaml")


def _collision_free(f, q) -> bool:
    """All sphere–wall distances positive: the fabric's domain (inside a wall the barrier metric saturates
    and M is singular to 1e16, where no two summation orders agree)."""
    f.tree.forward(q, np.zeros_like(q))
    nodes = [n for n in f.tree.nodes() if n.name.endswith("/distances")]
    return all(float(n.x.min()) > 0.0 for n in nodes)


@pytest.mark.parametrize("layers", [[1], [1, 2], [1, 2, 3]], ids=["layer1", "layers12", "layers123"])
@pytest.mark.parametrize("pair", [("front_top_left", "right_low"), ("left_high", "front_bottom_middle")])
def test_franka_cubby_fabric(franka, layers, pair):
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml", layers=layers).config
    problem = franka.cubby_problem(*pair)
    f = fabric_for(franka, b, problem)
    rng = np.random.default_rng(len(layers))
    checked = 0
    for _ in range(200):
        q = np.array(problem.start) + rng.normal(scale=0.15, size=7)
        if len(layers) == 3 and not _collision_free(f, q):
            continue
        compare(f, q, rng.normal(size=7))
        checked += 1
        if checked == 12:
            break
    assert checked >= 6


def test_franka_plan_batches_every_kind(franka):
    """Layers 1–3 run as: the postures (root), all joint limits as one block (and their escape as another), the
    tool point, all spheres × walls as one block, all self-collision pairs as one block — no per-term fallbacks."""
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    problem = franka.cubby_problem("front_top_left", "right_low")
    f = fabric_for(franka, b, problem)
    kinds = sorted(type(blk).__name__ for blk in f.plan._blocks)
    assert kinds == ["PairBlock", "_BoxBlock", "_LimitBlock", "_LimitBlock", "_PointBlock", "_PointBlock"]
    assert len(f.plan._batches) == 1  # one kinematics pass for every frame


def test_simulated_run_follows_the_tree_step_by_step(franka):
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    problem = franka.cubby_problem("front_top_left", "right_low")
    f = fabric_for(franka, b, problem)
    settings = replace(franka.settings, duration=0.4, stop_at_rest=False)
    target = np.array(problem.target)
    fast = run(problem.id, f.accel, franka.sim, np.array(problem.start), target, settings)
    ref = run(problem.id, f.reference_accel, franka.sim, np.array(problem.start), target, settings)
    assert len(fast.trajectory["t"]) == len(ref.trajectory["t"]) > 300
    for key in ("q", "qd", "q_ref", "point"):
        np.testing.assert_allclose(fast.trajectory[key], ref.trajectory[key], rtol=0, atol=1e-9, err_msg=key)
    assert fast.reason == ref.reason


def test_run_problem_uses_the_plan(franka, monkeypatch):
    seen = []
    real = Plan.accel

    def spy(self, q, qd):
        seen.append(1)
        return real(self, q, qd)

    monkeypatch.setattr(Plan, "accel", spy)
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml", layers=[1]).config
    problem = franka.cubby_problem("front_top_left", "right_low").model_copy()
    rt = franka
    rt_settings = rt.settings
    try:
        rt.settings = replace(rt_settings, duration=0.05)
        rt.run_problem(b, problem)
    finally:
        rt.settings = rt_settings
    assert seen


def test_franka_plan_runs_every_block_compiled(franka):
    """Every block of the layers 1–3 plan runs its numba kernel (no numpy fall-back for a known kind)."""
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    f = fabric_for(franka, b, franka.cubby_problem("front_top_left", "right_low"))
    assert all(blk.kernel is not None for blk in f.plan._blocks)
    assert f.plan.compile_s > 0.0


def test_frame_batch_matches_pinocchio_frames(franka):
    """The compiled frame kernel gives Pinocchio's own frame position, Jacobian and J̇q̇ to 1e-12."""
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    f = fabric_for(franka, b, franka.cubby_problem("front_top_left", "right_low"))
    batch = f.plan._batches[0]
    kin = next(n.map.kinematics for n in f.tree.nodes() if hasattr(n.map, "kinematics"))
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, qd = rng.uniform(-2.0, 2.0, 7), rng.normal(size=7)
        batch.update(q, qd)
        kin.update(q, qd)
        for k, fid in enumerate(batch.ids.tolist()):
            p, J, c = kin.point(fid)
            np.testing.assert_allclose(batch.P[k], p, rtol=0, atol=1e-12)
            np.testing.assert_allclose(batch.J[k], J, rtol=0, atol=1e-12)
            np.testing.assert_allclose(batch.V[k], J @ qd, rtol=0, atol=1e-12)
            np.testing.assert_allclose(batch.C[k], c, rtol=0, atol=1e-11)
