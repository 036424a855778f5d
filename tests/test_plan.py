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
from fabricctl.fabric import kernels
from fabricctl.fabric.plan import Plan
from fabricctl.geometry import Box, Solid, quat_matrix
from fabricctl.sim.runner import run
from fabricctl.terms.planned_path import PathCarrot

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
    nodes = [n for n in f.tree.nodes() if n.name.endswith(("/distances", "/shapes"))]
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
    """Layers 1–3 run as: the postures (root), all joint limits as one block (their escape terms as another, layer
    2's bearing pull on the base joint as a third), the tool point, all spheres × walls as one block, all self-collision
    pairs as one block — no per-term fallbacks."""
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    problem = franka.cubby_problem("front_top_left", "right_low")
    f = fabric_for(franka, b, problem)
    kinds = sorted(type(blk).__name__ for blk in f.plan._blocks)
    assert kinds == ["_BoxBlock", *["_LimitBlock"] * 3, "_PairBlock", "_PointBlock", "_PointBlock"]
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


# ------------------------------------------------------------------------------------------------ generic worlds
GOAL = np.array([0.55, 0.1, 0.45])
GOAL_QUAT = (0.7071068, 0.0, 0.7071068, 0.0)


def _unit(v) -> tuple[float, float, float, float]:
    v = np.asarray(v, dtype=float)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def generic_world(rng, boxes: int, others: int) -> tuple[list[Box], list[Solid]]:
    """Boxes and spheres/cylinders/capsules 0.45–1 m from the base, at random orientations."""

    def centre():
        d = rng.normal(size=3)
        d[2] = abs(d[2])
        return d / np.linalg.norm(d) * rng.uniform(0.45, 1.0) + np.array([0.0, 0.0, 0.3])

    bs = [Box(centre(), rng.uniform(0.05, 0.3, 3), name=f"b{i}", quat=_unit(rng.normal(size=4))) for i in range(boxes)]
    kinds = ("sphere", "cylinder", "capsule")
    ss = [
        Solid(kinds[i % 3], centre(), _unit(rng.normal(size=4)), rng.uniform(0.02, 0.1), rng.uniform(0.1, 0.4))
        for i in range(others)
    ]
    return bs, ss


def generic_fabric(rt, boxes, solids, goal=GOAL, quat=GOAL_QUAT, behavior="generic.yaml"):
    b = load_behavior(ROOT / "behaviors/franka" / behavior).config
    return compile_fabric(
        b, rt.system, goal, [], None, boxes, [], None, fast=True, solids=solids,
        goal_frame="panda_hand", goal_rotation=quat_matrix(quat),
    )


def _states(f, rng, start, count=10):
    out = []
    for _ in range(400):
        q = start + rng.normal(scale=0.3, size=7)
        if _collision_free(f, q):
            out.append((q, rng.normal(size=7)))
            if len(out) == count:
                break
    assert len(out) >= count // 2
    return out


READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.mark.parametrize("others", [0, 6], ids=["boxes", "boxes+solids"])
def test_generic_pose_fabric(franka, others):
    """The generic behaviour with a pose goal (orientation points, hand attraction) among boxes and solids:
    plan equals tree, and every block is compiled (no tree fall-back)."""
    rng = np.random.default_rng(21 + others)
    boxes, solids = generic_world(rng, 8, others)
    f = generic_fabric(franka, boxes, solids)
    kinds = {type(blk).__name__ for blk in f.plan._blocks}
    assert "_Fallback" not in kinds and "_BaseTerms" not in kinds, kinds
    for q, qd in _states(f, rng, READY):
        compare(f, q, qd)


SMOOTH = ["overrides.walls.gate_band=0.3", "overrides.self.gate_band=0.3", "overrides.joint_limits.gate_band=0.3"]
STEP = ["overrides.walls.gate_band=0", "overrides.self.gate_band=0", "overrides.joint_limits.gate_band=0"]


@pytest.mark.parametrize("generic", [False, True], ids=["cubbies", "generic"])
def test_smooth_gates_plan_equals_tree(franka, generic):
    """Smooth velocity gates (``terms/separable.py``) on the walls, the self-collision pairs and the joint limits,
    boxes and primitive solids: the plan's four channels equal the tree's, and the gates change the metric at
    these states (the band is crossed)."""
    rng = np.random.default_rng(31 + generic)
    if generic:
        boxes, solids = generic_world(rng, 8, 6)
        b = load_behavior(ROOT / "behaviors/franka/generic.yaml", SMOOTH).config
        f = compile_fabric(b, franka.system, GOAL, [], None, boxes, [], None, fast=True, solids=solids,
                           goal_frame="panda_hand", goal_rotation=quat_matrix(GOAL_QUAT))  # fmt: skip
        b0 = load_behavior(ROOT / "behaviors/franka/generic.yaml", STEP).config
        plain = compile_fabric(b0, franka.system, GOAL, [], None, boxes, [], None, fast=True, solids=solids,
                               goal_frame="panda_hand", goal_rotation=quat_matrix(GOAL_QUAT))  # fmt: skip
        states = _states(f, rng, READY)
    else:
        problem = franka.cubby_problem("front_top_left", "right_low")
        f = fabric_for(franka, load_behavior(ROOT / "behaviors/franka/cubbies.yaml", SMOOTH).config, problem)
        plain = fabric_for(franka, load_behavior(ROOT / "behaviors/franka/cubbies.yaml", STEP).config, problem)
        states = _states(f, rng, np.array(problem.start))
    differ = 0
    for q, qd in states:
        compare(f, q, qd)
        a, b = f.plan.channels(q, qd), plain.plan.channels(q, qd)
        differ += not np.allclose(a.geometry.dense(), b.geometry.dense(), rtol=1e-9, atol=0)
    assert differ >= len(states) // 2


def test_generic_plan_equals_tree_at_the_approach_switch(franka):
    """The approach term's line switch (``terms/approach.py``) acts within ``1/α_s`` of ``y₂ = r``: goals placed so
    the hand is there, where both of ``∇Ψ``'s parts are large, and plan equals tree."""
    rng = np.random.default_rng(8)
    f = generic_fabric(franka, *generic_world(rng, 4, 2))
    R = quat_matrix(GOAL_QUAT)
    a, u = R[:, 2], R[:, 0]  # approach axis and a direction normal to it
    kin = franka.system.kinematics
    for q, qd in _states(f, rng, READY, 4):
        kin.update(q, np.zeros(7))
        p = kin.placement("panda_hand").translation
        for y2 in (0.06, 0.075, 0.09):
            f.set_goal(p + y2 * u + 0.1 * a, R)
            compare(f, q, qd)


def test_frame_batch_offset_points(franka):
    """Points fixed in a frame (the orientation points) by the frame kernel equal ``FrameOffsetPoint``."""
    from fabricctl.maps.frame import FrameOffsetPoint

    kin = franka.system.kinematics
    offsets = np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.03, -0.02, 0.1]])
    batch = kin.batch(["panda_hand"] * 3, offsets)
    rng = np.random.default_rng(4)
    for _ in range(10):
        q, qd = rng.uniform(-2.0, 2.0, 7), rng.normal(size=7)
        batch.update(q, qd)
        kin.update(q, qd)
        for k, o in enumerate(offsets):
            p, J, c = FrameOffsetPoint(kin, "panda_hand", o)(q, qd)
            np.testing.assert_allclose(batch.P[k], p, rtol=0, atol=1e-12)
            np.testing.assert_allclose(batch.J[k], J, rtol=0, atol=1e-12)
            np.testing.assert_allclose(batch.C[k], c, rtol=0, atol=1e-11)


def _shelf(center) -> Solid:
    from fabricctl.geometry import load_mesh

    V, F = load_mesh(ROOT / "scenes/meshes/shelf.obj", 1.0)
    return Solid("mesh", np.asarray(center, dtype=float), vertices=V, faces=F, name="shelf")


def test_generic_fabric_with_a_mesh(franka):
    rng = np.random.default_rng(5)
    boxes, solids = generic_world(rng, 3, 3)
    f = generic_fabric(franka, boxes, [*solids, _shelf([0.5, 0.0, 0.25])])
    for q, qd in _states(f, rng, READY, 6):
        compare(f, q, qd)


def test_broad_phase_changes_nothing(franka):
    """Skipping the pairs whose contribution is exactly zero (receding from a shape's bounding ball for the gated
    barrier, beyond the reach of the escape term; primitives in the kernel, meshes before coal) leaves every
    channel bit for bit as evaluating all pairs, and it does skip pairs."""
    from fabricctl.fabric.plan import _ShapeBlock

    rng = np.random.default_rng(9)
    boxes, solids = generic_world(rng, 2, 9)
    f = generic_fabric(franka, boxes, [*solids, _shelf([0.5, 0.0, 0.25])])
    (blk,) = [b for b in f.plan._blocks if isinstance(b, _ShapeBlock)]
    assert blk.cull and len(blk.bank) == len(f.tree.node("walls/shapes").terms)
    seen = []
    real = blk.map.coal_pairs

    def spy(P, V, C, shapes, active=None):
        seen.append(0 if active is None else int((~active).sum()) + len(blk.map.other) - len(shapes))
        return real(P, V, C, shapes, active)

    blk.map.coal_pairs = spy
    for q, qd in _states(f, rng, READY, 8):
        culled = f.plan.channels(q, qd)
        blk.set_cull(False)
        full = f.plan.channels(q, qd)
        blk.set_cull(True)
        for a, b in zip(culled._parts(), full._parts(), strict=True):
            assert np.array_equal(a.dense(), b.dense()) and np.array_equal(a.f, b.f)
    assert sum(seen) > 0


def _box_certified(blk, P, V) -> int:
    """How many sphere–box pairs the box broad phase certifies as exactly zero (numpy, the kernel's test for the
    gated barrier + ungated escape bank: receding from the bounding ball and outside it by radius and margin)."""
    rows, _, cen, _, vel, _, off, rho = blk.kernel[:8]
    D = P[rows][:, None] - cen[None]  # (K, B, 3)
    W = V[rows][:, None] - vel[None]
    rec = np.einsum("kbi,kbi->kb", D, W) >= rho[None] * np.sqrt((W * W).sum(axis=2))
    out = np.sqrt((D * D).sum(axis=2)) - rho[None] - off[:, None] >= 0.0
    return int((rec & out).sum())


@pytest.mark.parametrize("moving", [False, True], ids=["static", "moving"])
def test_box_broad_phase_changes_nothing(franka, moving):
    """The box kernel's broad phase (a sphere–box pair skipped where it recedes from the box's bounding ball, for
    the gated barrier, and lies outside it by its radius and margin, for the escape term) leaves every channel bit
    for bit as evaluating all pairs, on static boxes and on boxes that translate (relative velocity); it does
    skip pairs (certified ones exist, and a ball too small to hold the box, ρ = 0, changes the result); a bank with
    an ungated barrier is never culled."""
    from fabricctl.fabric.plan import _BoxBlock

    rng = np.random.default_rng(31)
    boxes, _ = generic_world(rng, 8, 0)
    f = generic_fabric(franka, boxes, [])
    (blk,) = [b for b in f.plan._blocks if isinstance(b, _BoxBlock)]
    assert blk.cull
    if moving:
        blk.map.velocities[:] = rng.normal(scale=0.3, size=blk.map.velocities.shape)
        blk.map.accelerations[:] = rng.normal(scale=0.3, size=blk.map.accelerations.shape)
        f.plan.refresh_world()
    rho = blk.kernel[7].copy()
    certified = broken = 0
    for q, qd in _states(f, rng, READY, 8):
        culled = f.plan.channels(q, qd)
        batch = blk.batch
        certified += _box_certified(blk, batch.P, batch.V)
        blk.set_cull(False)
        full = f.plan.channels(q, qd)
        blk.set_cull(True)
        for a, b in zip(culled._parts(), full._parts(), strict=True):
            assert np.array_equal(a.dense(), b.dense()) and np.array_equal(a.f, b.f)
            assert np.array_equal(np.signbit(a.dense()), np.signbit(b.dense()))
        blk.kernel[7][:] = 0.0  # a ball that does not hold its box: its certificate is wrong
        bad = f.plan.channels(q, qd)
        blk.kernel[7][:] = rho
        broken += not all(np.array_equal(a.f, b.f) for a, b in zip(bad._parts(), full._parts(), strict=True))
    assert certified > 0 and broken > 0
    ungated = blk.kernel[9].copy()
    ungated[:, kernels.MGATE] = 0.0
    assert kernels.box_cull_mode(ungated)[0] == 0
    assert kernels.box_cull_mode(blk.kernel[9])[0] != 0


# ------------------------------------------------------------------------------------------------ every type
def _types(b) -> set[str]:
    off = set(b.disable)
    types = {t.type for layer in b.layers if layer.enabled and layer.name not in off for t in layer.terms
             if t.enabled and t.name not in off}
    return types | ({b.objective.type} if b.objective is not None else set())


def test_every_registered_term_type_runs_compiled(particles, franka):
    """Every registered term type (and every map it places) has a compiled form: the shipped fabrics that use
    them run without a tree fall-back, and their plans equal their trees."""
    from fabricctl.terms import REGISTRY

    rng = np.random.default_rng(12)
    fabrics = []
    for name in PARTICLE_BEHAVIORS:
        b = load_behavior(ROOT / "behaviors/particles" / name).config
        fabrics.append((b, fabric_for(particles, b, particles.problems()[0]), None))
    if (ROOT / "scenes/planar_arm.yaml").exists():
        arm = runtime("planar_arm.yaml")
        b = load_behavior(ROOT / "behaviors/planar_arm/geometric.yaml").config
        p = arm.problems()[0]
        fabrics.append((b, fabric_for(arm, b, p), np.array(p.start)))
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    p = franka.cubby_problem("front_top_left", "right_low")
    fabrics.append((b, fabric_for(franka, b, p), np.array(p.start)))
    boxes, solids = generic_world(rng, 4, 3)
    fabrics.append((load_behavior(ROOT / "behaviors/franka/generic.yaml").config, generic_fabric(franka, boxes, solids),
                    READY))
    # obstacles declared moving (`motion:`), moving: the moving-obstacle barrier on its own map
    boxes, solids = generic_world(rng, 1, 2)
    boxes = [replace(o, moving=True) for o in boxes]
    solids = [replace(o, moving=True) for o in solids]
    f = generic_fabric(franka, boxes, solids)
    for i, o in enumerate(boxes + solids):
        f.set_obstacle_pose(i, o.center, None, rng.normal(scale=0.3, size=3), rng.normal(scale=0.3, size=3))
    fabrics.append((load_behavior(ROOT / "behaviors/franka/generic.yaml").config, f, READY))
    # the planner-guided layer, its path planned from the ready pose (its carrot map is evaluated by the tree)
    boxes, solids = generic_world(rng, 2, 1)
    f = generic_fabric(franka, boxes, solids, behavior="generic_planned.yaml")
    f.begin(READY)
    fabrics.append((load_behavior(ROOT / "behaviors/franka/generic_planned.yaml").config, f, READY))
    covered: set[str] = set()
    maps: set[type] = set()
    for b, f, start in fabrics:
        maps |= {type(node.map) for node in f.tree.nodes() if node is not f.tree.root}
        fallbacks = [blk for blk in f.plan._blocks if type(blk).__name__ in ("_Fallback", "_BaseTerms")]
        assert all(type(getattr(blk, "node", None) and blk.node.map) in TREE_ONLY_TERMS.values()
                   for blk in fallbacks), (b.name, fallbacks)  # fmt: skip
        covered |= _types(b)
        for _ in range(3):
            if start is None:
                q = rng.uniform(-3.5, 3.5, 2)
                if not all(np.linalg.norm(q - c) > 1.05 * r for c, r in particles.circles):
                    continue
            else:
                q = start + rng.normal(scale=0.05, size=start.shape[0])
            compare(f, q, rng.normal(size=q.shape[0]))
    assert covered == set(REGISTRY), set(REGISTRY) - covered
    maps -= set(TREE_ONLY_TERMS.values())
    assert maps == _library_maps() - set(TREE_ONLY), _library_maps() - maps
    assert all(m.plan_role is not None for m in maps)
    assert all(m.plan_role is None for m in TREE_ONLY)  # a map given a compiled form leaves the list


# The maps the plan still evaluates with the tree's code, each with its reason (none: the moving obstacles'
# `SpheresToMovingShapes` and its barrier have their compiled block, `plan._MovingShapeBlock`).
TREE_ONLY: dict[type, str] = {}

# Term types whose map the plan evaluates with the tree's code, with the map (and the reason): the planner-guided
# path attractor's carrot is a nearest-point search on a path planned at the start (numpy on the tree path; the
# layer is off by default).
TREE_ONLY_TERMS: dict[str, type] = {"planned_path": PathCarrot}


def _library_maps() -> set[type]:
    """Every task map class defined in ``fabricctl.maps``."""
    import importlib
    import pkgutil

    import fabricctl.maps
    from fabricctl.fabric.tree import TaskMap

    out = set()
    for info in pkgutil.iter_modules(fabricctl.maps.__path__):
        mod = importlib.import_module(f"fabricctl.maps.{info.name}")
        out |= {v for v in vars(mod).values() if isinstance(v, type) and issubclass(v, TaskMap) and v is not TaskMap
                and v.__module__ == mod.__name__}
    return out


def test_every_library_shape_declares_its_compiled_form():
    """Every metric and potential shape of the term library overrides ``Shape.compiled`` (its kernel kind and
    parameter row): a new shape without one fails here instead of silently running on the tree."""
    import importlib
    import inspect
    import pkgutil

    import fabricctl.terms
    from fabricctl.terms.shapes import Elementwise, Shape

    found = set()
    for info in pkgutil.iter_modules(fabricctl.terms.__path__):
        mod = importlib.import_module(f"fabricctl.terms.{info.name}")
        found |= {v for v in vars(mod).values() if inspect.isclass(v) and issubclass(v, Shape)
                  and v.__module__ == mod.__name__ and not inspect.isabstract(v)}
    assert len(found) >= 9
    missing = sorted(c.__name__ for c in found if c.compiled is Shape.compiled or c.compiled is Elementwise.compiled)
    assert not missing, missing


def test_kernel_codes_are_the_encoders_codes():
    """``kernels.py`` compiles its kind numbers in as literals (numba caches them with its own source); they
    equal ``codes.py``'s, which the shapes encode to."""
    import ast

    from fabricctl.fabric import codes

    tree = ast.parse((ROOT / "fabricctl/fabric/kernels.py").read_text())
    literal = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Tuple | ast.Constant):
            names = node.targets[0].elts if isinstance(node.targets[0], ast.Tuple) else [node.targets[0]]
            values = node.value.elts if isinstance(node.value, ast.Tuple) else [node.value]
            for n, v in zip(names, values, strict=True):
                if isinstance(v, ast.Constant):
                    literal[n.id] = v.value
    shared = {k: v for k, v in vars(codes).items() if k.isupper() and isinstance(v, int)}
    assert len(shared) >= 20
    assert {k: literal.get(k) for k in shared} == shared
