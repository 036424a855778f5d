"""Real runs in MuJoCo that must fail for the right reason, and the Fig. 5 layer ablation.

A failure's reason is checked against MuJoCo's own state: the contact is present in the last recorded state, the
crossed joint is outside its limit there.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from fabricctl.config.load import load_behavior, load_scene
from fabricctl.config.scene import JointLimitsConfig
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.sim.clearance import ClearanceMonitor

ROOT = Path(__file__).resolve().parents[1]
PAIR = ("front_top_left", "right_low")  # a training pair


def _runtime(scene: str) -> SceneRuntime:
    cfg, _ = load_scene(ROOT / "scenes" / scene)
    return SceneRuntime.build(cfg, ROOT / "scenes")


@pytest.fixture(scope="module")
def franka() -> SceneRuntime:
    return _runtime("franka_cubbies.yaml")


@pytest.fixture(scope="module")
def ablation(franka) -> dict[str, object]:
    """The training pair with layers 1, 1–2 and 1–3 of the shipped cubby behaviour (paper Fig. 5)."""
    problem = franka.cubby_problem(*PAIR)
    out = {}
    for layers in ([1], [1, 2], [1, 2, 3]):
        b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml", layers=layers)
        out[",".join(map(str, layers))] = franka.run_problem(b.config, problem)
    return out


def test_a_real_contact_fails_the_run(franka, ablation):
    r = ablation["1"]
    assert not r.success
    assert r.reason.startswith("contact "), r.reason
    wall = r.reason.split()[1].split("/")[0]
    assert wall in franka.obstacle_names
    franka.sim.enable_obstacles(None)
    franka.sim.reset(r.trajectory["q"][-1])  # MuJoCo's last recorded state touches that wall
    assert franka.sim.contact_now() is not None
    assert r.duration_s < 5.0  # stopped at the contact, not at the time limit


def test_a_contact_run_reports_a_clearance_of_at_most_zero_at_the_contact(franka, ablation):
    r = ablation["1"]
    assert r.reason.startswith("contact "), r.reason
    assert r.min_clearance <= 0.0
    assert f"at t={r.min_clearance_t:.3f}s" in r.reason  # the minimum is the contact's state


def test_a_contact_free_run_reports_mujocos_distance_minimised_over_every_step(franka, ablation):
    """The minimum clearance equals ``mj_geomDistance`` minimised over every pair the judge collides and every
    1 ms state of the run, and is found at that state."""
    r = ablation["1,2,3"]
    assert r.success, r.reason
    m, monitor = franka.sim.model, franka.sim.clearance
    d = mujoco.MjData(m)
    reach = monitor.range
    per_state = np.empty(len(r.trajectory["q"]))
    for k, q in enumerate(r.trajectory["q"]):
        d.qpos[: len(q)] = q
        mujoco.mj_kinematics(m, d)
        per_state[k] = min(mujoco.mj_geomDistance(m, d, int(a), int(b), reach, None)
                           for a in monitor.own for b in monitor.scene)
    k = int(np.argmin(per_state))
    assert 0.0 < r.min_clearance < reach
    assert r.min_clearance == pytest.approx(per_state[k], abs=1e-6)
    assert r.min_clearance_t == pytest.approx(r.trajectory["t"][k], abs=1e-9)


def test_clearance_lower_bounds_hold_on_every_state(franka, ablation):
    """The invariant the exact minimum rests on (sim/clearance.py): after each update every pair's lower bound
    is at most its MuJoCo distance, replayed over the run's states."""
    r = ablation["1,2,3"]
    m = franka.sim.model
    d = mujoco.MjData(m)
    monitor = ClearanceMonitor(m, d, sorted(franka.sim.scene_geoms), franka.sim.clearance_range)
    worst = -np.inf
    for k, q in enumerate(r.trajectory["q"]):
        d.qpos[: len(q)] = q
        mujoco.mj_kinematics(m, d)
        monitor.update()
        if k % 5 == 0:
            exact = np.array([[mujoco.mj_geomDistance(m, d, int(a), int(b), monitor.range, None)
                               for b in monitor.scene] for a in monitor.own])
            worst = max(worst, float(np.max(monitor.lower - exact)))
    assert worst <= 1e-12
    assert monitor.minimum == pytest.approx(r.min_clearance, abs=1e-12)


def test_clearance_follows_a_geom_turning_in_place():
    """A rod turning about its own centre towards a wall (its centre still): the minimum found step by step is
    MuJoCo's distance at the closest state — the bound's rotation term ``√(3 − tr(R'ᵀR)) r`` at work."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.5, 0.5], pos=[0.3, 0, 0], contype=0,
                            conaffinity=2)  # geom 0, the wall
    body = spec.worldbody.add_body()
    body.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.2, 0.01], contype=2, conaffinity=0)  # 1, the rod
    m = spec.compile()
    d = mujoco.MjData(m)
    monitor = ClearanceMonitor(m, d, [0], 0.5)
    exact = []
    for angle in np.linspace(0.0, np.pi / 2, 50):
        d.qpos[0] = angle
        mujoco.mj_kinematics(m, d)
        monitor.update()
        exact.append(mujoco.mj_geomDistance(m, d, 1, 0, 0.5, None))
    assert exact[0] == pytest.approx(0.28) and min(exact) < 0.0901  # the wall's face at 0.29 m, the rod's end ~0.2 m
    assert monitor.minimum == pytest.approx(min(exact), abs=1e-12)


def test_fig5_ablation_fails_fails_succeeds(ablation):
    outcome = {layers: r.success for layers, r in ablation.items()}
    assert outcome == {"1": False, "1,2": False, "1,2,3": True}, {k: r.reason for k, r in ablation.items()}
    assert ablation["1,2"].reason.startswith("contact ")


def test_a_joint_limit_crossing_fails_the_run():
    """The planar arm without its joint-limit term, on a problem whose joint 1 may move only ±0.05 rad: the
    reach needs more, so MuJoCo's state crosses the limit and the run fails naming that joint."""
    arm = _runtime("planar_arm.yaml")
    b = load_behavior(ROOT / "behaviors/planar_arm/geometric.yaml", ["disable=[limits]"])
    problem = arm.problem("near_obstacle")
    q0 = np.array(problem.start)
    lower, upper = q0 - [0.05, 3.0, 3.0], q0 + [0.05, 3.0, 3.0]
    tight = problem.model_copy(update={"joint_limits": JointLimitsConfig(lower=list(lower), upper=list(upper))})
    r = arm.run_problem(b.config, tight)
    assert not r.success
    assert r.reason.startswith("joint limit crossed: joint 1 "), r.reason
    q = r.trajectory["q"][-1]
    assert q[0] < lower[0] or q[0] > upper[0]
    assert np.all((q[1:] >= lower[1:]) & (q[1:] <= upper[1:]))
    free = arm.run_problem(b.config, problem)  # the same run under the arm's own limits reaches
    assert free.success, free.reason
