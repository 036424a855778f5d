"""Rated limits (issue 13): from the robot file into MuJoCo, judged on MuJoCo's state, kept by time scaling."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric.integrators import ErrorControl
from fabricctl.fabric.time_scaling import TimeScaling
from fabricctl.sim.reference import Reference, quintic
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


def test_speed_bound_is_the_largest_clock_squared_that_keeps_speed_and_tool_speed():
    clock = TimeScaling(np.array([2.0, 1.0]), np.array([10.0, 10.0]), tool_speed=1.0, share=1.0)
    assert clock.speed_bound(np.array([1.0, 0.5])) == 1.0
    assert clock.speed_bound(np.array([1.0, 2.0])) == pytest.approx(0.25)  # joint 2 at twice its speed: σ = ½
    assert clock.speed_bound(np.array([1.0, 0.5]), tool_speed=4.0) == pytest.approx(1 / 16)


def _random_step(rng, clock, n=3):
    h = rng.uniform(1e-3, 5e-3)
    points = tuple((f, rng.normal(scale=2.0, size=n), rng.normal(scale=40.0, size=n)) for f in (0.0, 0.5, 1.0))
    return h, points


def _lp(clock, h, points, x_next, x_speed, fixed_x=None):
    """The step's linear programme, written out from its definition and solved by scipy: max x (or, at a fixed
    x, max u) with |(x + f h u) q'' + ½ u q'| ≤ c_p a (the planning share) at every point and
    x + h u ∈ [σ_min², x_next]."""
    lim = clock.plan * clock.acceleration
    rows = []  # (α, β, γ): α x + β u ≤ γ
    for f, v, a in points:
        for sign in (1.0, -1.0):
            rows += [(sign * a[j], sign * (f * h * a[j] + 0.5 * v[j]), lim[j]) for j in range(len(v))]
    rows += [(1.0, h, x_next), (-1.0, -h, -min(clock.sigma_min**2, x_next))]
    alpha, beta, gamma = (np.array(c) for c in zip(*rows, strict=True))
    if fixed_x is None:
        res = linprog([-1.0, 0.0], A_ub=np.stack([alpha, beta], 1), b_ub=gamma, bounds=[(0, x_speed), (None, None)])
    else:
        res = linprog([-1.0], A_ub=beta[:, None], b_ub=gamma - alpha * fixed_x, bounds=[(None, None)])
    return res.x[0] if res.status == 0 else None


def test_backward_and_forward_steps_solve_the_steps_linear_programme_exactly():
    """TOPP-RA's two steps: the largest controllable ``x`` and, from it, the largest ``u`` (scipy's LP agrees)."""
    rng = np.random.default_rng(3)
    clock = TimeScaling(np.array([2.0, 1.5, 2.5]), np.array([15.0, 7.5, 20.0]), share=0.9)
    for _ in range(200):
        h, points = _random_step(rng, clock)
        step = clock.step(h, points)
        x_next, x_speed = rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0)
        X = clock.controllable(step, x_next, x_speed)
        ref = _lp(clock, h, points, x_next, x_speed)
        assert ref is not None and X == pytest.approx(ref, rel=1e-7, abs=1e-9)
        x = X * rng.uniform(0.3, 1.0)
        u = clock.rate(x, step, x_next)
        assert u == pytest.approx(_lp(clock, h, points, x_next, x_speed, fixed_x=x), rel=1e-7, abs=1e-7)
        for f, v, a in points:  # the chosen (x, u) keeps every limit at every checked point
            assert np.all(np.abs((x + f * h * u) * a + 0.5 * u * v) <= clock.plan * clock.acceleration + 1e-6)


def test_a_step_no_rate_can_keep_takes_the_rate_of_least_excess():
    """From an ``x`` above the step's controllable bound (a world that changed under a fixed clock) no ``u`` keeps
    every limit: the clock takes the one of the reach with the smallest worst share of the accelerations (scipy's
    minimax LP agrees) rather than braking as hard as the reach allows."""
    rng = np.random.default_rng(5)
    clock = TimeScaling(np.array([2.0, 1.5, 2.5]), np.array([15.0, 7.5, 20.0]), share=0.9)
    lim = clock.plan * clock.acceleration
    tested = 0
    for _ in range(300):
        h, points = _random_step(rng, clock)
        step = clock.step(h, points)
        x_next = rng.uniform(0.05, 1.0)
        X = clock.controllable(step, x_next, 1.0)
        x = min(1.0, X * rng.uniform(1.3, 4.0))
        if x <= X * 1.01:
            continue
        rows = [(sign * a[j], sign * (f * h * a[j] + 0.5 * v[j]), lim[j])
                for f, v, a in points for sign in (1.0, -1.0) for j in range(len(v))]  # fmt: skip
        lo, hi = (min(clock.sigma_min**2, x_next) - x) / h, (x_next - x) / h
        res = linprog([0.0, 1.0], A_ub=[[be / ga, -1.0] for _, be, ga in rows],
                      b_ub=[-al * x / ga for al, _, ga in rows], bounds=[(lo, hi), (None, None)])  # fmt: skip
        assert res.status == 0
        u = clock.rate(x, step, x_next)
        assert lo - 1e-9 <= u <= hi + 1e-9
        worst = max((al * x + be * u) / ga for al, be, ga in rows)  # the worst share of the limits at u
        assert worst == pytest.approx(res.x[1], rel=1e-6, abs=1e-9)
        tested += 1
    assert tested > 50


def test_quintic_reproduces_a_quintic_polynomial():
    c = np.array([0.3, -1.0, 2.0, 0.5, -4.0, 1.5])
    poly = np.polynomial.Polynomial(c)
    d1, d2 = poly.deriv(), poly.deriv(2)
    h, r = 0.7, np.linspace(0, 1, 9)
    ends = [np.full((r.size, 1), value) for value in (poly(0), d1(0), d2(0), poly(h), d1(h), d2(h))]
    p, v, a, j = quintic(*ends, r, np.full(r.size, h))
    np.testing.assert_allclose(p[:, 0], poly(r * h), atol=1e-12)
    np.testing.assert_allclose(v[:, 0], d1(r * h), atol=1e-11)
    np.testing.assert_allclose(a[:, 0], d2(r * h), atol=1e-10)


def test_scaled_reference_keeps_the_rated_limits_on_the_fabrics_own_path(panda):
    """The reference of a cubby move whose fabric asks for 6× joint 2's rated acceleration: every 1 ms sample
    within the rated speed and acceleration, on the path of the unscaled fabric (same ``q(τ)``)."""
    rt, _ = panda
    problem = rt.cubby_problem("front_bottom_left", "left_low")
    fabric = rt.compile(load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config, problem)
    rated = rt.system.robot.rated
    q0, times = np.array(problem.start), np.arange(0.0, 2.0, 0.001)
    free = Reference(fabric.accel, q0, dt=0.005, control=ErrorControl(max_dt=0.005))
    _, _, a_free, _ = free.at(times)
    assert np.max(np.abs(a_free) / rated.acceleration) > 4.0  # the fabric alone
    clock = TimeScaling(rated.velocity, rated.acceleration, rated.tool_speed)
    scaled = Reference(fabric.accel, q0, dt=0.005, control=ErrorControl(max_dt=0.005), scaling=clock,
                       tool_speed=rt.sim.tool_speed)  # fmt: skip
    q, qd, qdd, sigma = scaled.at(times)
    assert np.max(np.abs(qd) / rated.velocity) <= 0.9 + 1e-6
    assert np.max(np.abs(qdd) / rated.acceleration) <= 1.0
    assert sigma.min() < 0.6
    # the same path: the scaled knots are the free fabric's (the clock does not change the fabric's state)
    n = min(free.n, scaled.n)
    np.testing.assert_array_equal(scaled.Q[:n], free.Q[:n])
    np.testing.assert_array_equal(scaled.tau[:n], free.tau[:n])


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


def test_the_horizon_ends_where_the_clock_can_still_brake():
    """A path at speed 3 rad/s (in fabric time) runs into a region of strong braking just beyond one horizon:
    planned to the speed bound at its end, the clock cannot slow down within the next horizon and the
    reference acceleration overshoots the 2 rad/s² rating; with the viable terminal level it keeps the rating.
    Planned at the executed share (``plan = share``: the default lower planning share would hide the overshoot in
    its slack, and keeps c·a)."""

    def accel(q, qd):
        s = 0.5 * (1.0 + np.tanh((q[0] - 2.0) / 0.05))  # cruise at 3 rad/s, then q'' = −20 q'
        return np.array([(1.0 - s) * 10.0 * (3.0 - qd[0]) - s * 20.0 * qd[0]])

    peaks = {}
    for viable in (True, False):
        clock = TimeScaling(np.array([100.0]), np.array([2.0]), plan=0.9)
        ref = Reference(accel, np.zeros(1), dt=0.005, control=ErrorControl(max_dt=0.005), scaling=clock,
                        viable_end=viable)  # fmt: skip
        q, _, a, _ = ref.at(np.arange(0.0, 20.0, 0.001))
        assert q[-1, 0] > 2.15  # through the braking region
        peaks[viable] = float(np.abs(a).max())
    assert peaks[True] <= 2.0, peaks
    assert peaks[False] > 2.0 * 1.5, peaks
    ref = Reference(accel, np.zeros(1), dt=0.005, control=ErrorControl(max_dt=0.005),
                    scaling=TimeScaling(np.array([100.0]), np.array([2.0])))  # fmt: skip
    assert np.abs(ref.at(np.arange(0.0, 20.0, 0.001))[2]).max() <= 0.9 * 2.0 * (1 + 1e-3)  # c = 0.9, 5 points a step
    x_min = clock.sigma_min**2
    qd, qdd = np.array([3.0]), np.array([0.0])
    u = -(clock.viable(qd, qdd) - x_min) / clock.horizon  # braking at x_b to x_min in one horizon: at the limit
    assert abs(clock.viable(qd, qdd) * qdd[0] + 0.5 * u * qd[0]) == pytest.approx(0.9 * 2.0)
