"""Rated limits (issue 13): from the robot file into MuJoCo, judged on MuJoCo's state, kept by time scaling."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fabricctl.config.load import load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric.time_scaling import TimeScaling
from fabricctl.sim.runner import run

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "franka_cubbies.yaml"


@pytest.fixture(scope="module")
def panda():
    cfg, _ = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    return rt, np.array(rt.cubby_problem("front_top_left", "right_low").start)


def oscillator(joint: int, center: float, omega: float):
    """A reference generator (not a fabric): joint ``joint`` swings about ``center`` at ``omega`` rad/s."""

    def accel(q, qd):
        a = np.zeros_like(q)
        a[joint] = -(omega**2) * (q[joint] - center)
        return a

    return accel


def test_rated_limits_reach_mujoco(panda):
    rt, _ = panda
    m, robot = rt.sim.model, rt.system.robot
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], robot.rated.effort)
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 0], -robot.rated.effort)
    assert m.actuator_ctrllimited.all() and m.jnt_limited[:7].all()
    np.testing.assert_allclose(m.jnt_range[:7], np.stack([robot.lower, robot.upper], axis=1))


def _swing(panda, amplitude=0.5, omega=7.0, **changes):
    """Joint 6 swings with peak speed ``amplitude·omega`` = 3.5 rad/s > 2.61 (its rated speed)."""
    rt, q0 = panda
    settings = replace(rt.settings, duration=1.5, stop_at_rest=False, **changes)
    q0 = q0.copy()
    accel = oscillator(5, q0[5] + amplitude, omega)
    return run("swing", accel, rt.sim, q0, np.zeros(3), settings), q0


def test_a_reference_over_a_rated_speed_fails_naming_the_joint(panda):
    result, _ = _swing(panda, time_scaling=False)
    assert result.reason.startswith("joint 6 speed "), result.reason
    assert "> 2.61 rad/s at t=" in result.reason


def test_time_scaling_runs_the_same_swing_within_the_rated_speed(panda):
    result, q0 = _swing(panda)
    assert not result.reason.startswith(("joint", "diverged")), result.reason
    assert max(result.peaks["speed"]) <= 1.02
    assert result.slowest_clock < 0.8
    swing = result.trajectory["q_ref"][:, 5] - q0[5]
    assert swing.max() > 0.9  # the same path: the swing still reaches its far side (2 × amplitude)


def test_too_strong_a_gain_saturates_the_torques_and_fails(panda):
    result, _ = _swing(panda, time_scaling=False, kp=1e6, kd=2e3, max_speed=100.0)
    traj = result.trajectory
    effort = panda[0].system.robot.rated.effort
    assert np.any(np.abs(traj["tau"]) > effort + 1.0)  # commanded beyond the rated torque ...
    assert np.all(np.abs(traj["tau_applied"]) <= effort + 1e-9)  # ... MuJoCo applied the clipped one
    assert "clipped to" in result.reason and "N·m for longer than one control period" in result.reason


def test_clock_target_is_the_largest_that_keeps_speed_tool_speed_and_acceleration():
    clock = TimeScaling(np.array([2.0, 1.0]), np.array([10.0, 10.0]), tool_speed=1.0, share=1.0)
    assert clock.target(np.array([1.0, 0.5]), np.zeros(2)) == 1.0
    assert clock.target(np.array([1.0, 2.0]), np.zeros(2)) == pytest.approx(0.5)  # joint 2 at twice its speed
    assert clock.target(np.array([1.0, 0.5]), np.zeros(2), tool_speed=4.0) == pytest.approx(0.25)
    assert clock.target(np.zeros(2), np.array([40.0, 0.0])) == pytest.approx(0.5)  # σ² q'' = 10


def test_a_self_collision_fails_the_run(panda):
    """The judge counts the robot's own links touching (MuJoCo skips only parent–child pairs)."""
    rt, _ = panda
    folded = np.array([0.0, 0.5, 0.0, -3.0, 0.0, 0.5, 0.0])  # link 6 folded onto the base
    rt.sim.reset(folded)
    assert (rt.sim.contact_now() or "").startswith("self panda_link0")
    rt.sim.reset(rt.system.robot.default_configuration)
    assert rt.sim.contact_now() is None
    settings = replace(rt.settings, duration=0.05, time_scaling=False)
    result = run("folded", oscillator(0, 0.0, 1.0), rt.sim, folded, np.zeros(3), settings)
    assert result.reason.startswith("contact self "), result.reason
