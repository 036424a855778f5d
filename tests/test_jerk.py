"""Reference jerk within the rating (issue 26): the third-order clock, in theory and on a path it must brake on."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fabricctl import load_scene as load_scene_api
from fabricctl.config.load import load_scene
from fabricctl.fabric.integrators import ErrorControl
from fabricctl.fabric.time_scaling import TimeScaling, clock1, duration
from fabricctl.sim import reference
from fabricctl.sim.reference import Reference
from fabricctl.sim.runner import RunSettings

ROOT = Path(__file__).resolve().parents[1]


def test_clock_is_the_closed_form_of_a_quadratic_x_in_fabric_time():
    """``σ̈ = c σ`` in real time is ``x = σ²`` quadratic in ``τ`` with ``dx/dτ = 2σ̇`` and ``d²x/dτ² = 2c``; the
    step's duration ends it at ``τ_i + h``."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        sigma, sigma_dot = rng.uniform(0.02, 1.0), rng.normal(scale=5.0)
        c, s = rng.choice([0.0, 1e-9, 1.0]) * rng.normal(scale=3000.0), rng.uniform(0.0, 0.01)
        sig, sd, tau = clock1(sigma, sigma_dot, c, s)
        if sig <= 0.0:
            continue
        x, u = sigma**2, 2.0 * sigma_dot
        np.testing.assert_allclose(sig**2, x + u * tau + c * tau**2, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(2.0 * sd, u + 2.0 * c * tau, rtol=1e-9, atol=1e-9)
        eps = 1e-7  # dτ/ds = σ
        np.testing.assert_allclose((clock1(sigma, sigma_dot, c, s + eps)[2] - tau) / eps, sig, rtol=1e-5, atol=1e-6)
        h = tau if tau > 1e-6 else 1e-3
        if x + u * h + c * h * h > 0.0 and tau > 1e-6:
            d = duration(sigma, sigma_dot, c, h, math.sqrt(x + u * h + c * h * h))
            np.testing.assert_allclose(d, s, rtol=1e-8)


def _step_points(rng, n=3):
    f = np.linspace(0.0, 1.0, 5)
    return f, rng.normal(scale=1.0, size=(5, n)), rng.normal(scale=5.0, size=(5, n)), rng.normal(scale=1e3, size=(5, n))


def _keeps_limits(clock, state, points, v, sigma=None):
    """Whether slopes ``v`` (an array) keep the rated acceleration, the jerk with the exact ``σ(f) = √x(f)`` (or
    ``sigma`` in its place) and ``x ≥ σ_min²`` at the step's points."""
    x, u, h = state
    f, qd, qdd, qddd = points
    v = np.asarray(v, dtype=float)[:, None, None]
    d = (f * h)[None, :, None]
    xf, uf = x + u * d + 0.5 * v * d * d, u + v * d
    acc = np.abs(xf * qdd + 0.5 * uf * qd) <= clock.share * clock.acceleration * (1 + 1e-9)
    s = np.sqrt(np.maximum(xf, 0)) if sigma is None else sigma
    jerk = s * np.abs(xf * qddd + 1.5 * uf * qdd + 0.5 * v * qd) <= clock.share * clock.jerk * (1 + 1e-9)
    floor = xf[:, 1:, 0].min(axis=1) >= clock.sigma_min**2 * (1 - 1e-9)
    return acc.all(axis=(1, 2)) & jerk.all(axis=(1, 2)) & floor


def _keeps_plan(state, v, X, target, line):
    """Whether slopes ``v`` end within the plan: ``x(Δ) ≤ X``, ``u(Δ) ≤ target``, and the clock braking at
    ``|du/dτ| = V`` from the step's end stays under the window's ``X_s`` at its knots ``s`` (``line = (s, X_s, V)``)."""
    x, u, h = state
    v = np.asarray(v, dtype=float)
    end_x, end_u = x + u * h + 0.5 * v * h * h, u + v * h
    s, Xs, V = line
    brake = end_x[..., None] + end_u[..., None] * s - 0.5 * V * s * s <= Xs * (1 + 1e-9)
    return (end_x <= X * (1 + 1e-9)) & (end_u <= target + 1e-7) & brake.all(axis=-1)


def _window(rng, X):
    """A braking window from ``X``: 6 knots within 20 ms of ``τ``, the bound along them rising or falling."""
    s = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 0.02, 5))])
    return s, np.maximum(X + rng.normal(scale=10.0) * s, 0.01), rng.uniform(1e3, 3e4)


def test_forward_step_keeps_the_exact_limits_and_is_the_largest_slope():
    """Where the forward step keeps everything (level 0), the chosen ``v`` keeps the rated acceleration and the
    exact jerk ``σ(f)(x q''' + 3/2 u q'' + ½ v q')`` (``σ(f) = √x(f)``) at every point and ends within the plan;
    and it is at least the largest ``v`` that keeps them with ``σ`` replaced by its bound 1."""
    rng = np.random.default_rng(1)
    clock = TimeScaling(np.array([2.0, 1.5, 2.5]), np.array([15.0, 7.5, 20.0]), jerk=np.array([7500, 3750, 1e4]))
    grid = np.arange(-1e5, 1e5, 10.0)
    kept = 0
    for _ in range(120):
        points = _step_points(rng)
        state = (rng.uniform(0.05, 0.9), rng.normal(scale=2.0), rng.uniform(1e-3, 5e-3))
        X, target = rng.uniform(0.05, 1.0), rng.normal(scale=20.0)
        line = _window(rng, X)
        v, level = clock.slope(*state, points, (X, 1.0, state[2]), target, line)
        if level == 0:
            kept += 1
            assert _keeps_limits(clock, state, points, [v])[0] and _keeps_plan(state, np.array([v]), X, target, line)
            keep = _keeps_limits(clock, state, points, grid, sigma=1.0) & _keeps_plan(state, grid, X, target, line)
            assert not keep.any() or v >= grid[keep].max() - 1e-6
    assert kept > 30


def test_a_bound_that_dips_for_a_knot_does_not_hold_a_clock_far_below_it():
    """A fabric nearly at rest whose ``q''`` flips between knots makes the speed-and-acceleration bound ``X`` dip for
    a knot and come back (1 → 0.43 → 1 within 0.2 ms of ``τ``). A braking line at the least slope of ``X`` ahead
    (−5700) held the clock at ``σ_min²`` under a bound of ~1 for 9 s of a robust_near_turned run; braking checked at
    the window's knots lets it ramp, and the chosen ``v`` is the largest that keeps every knot."""
    clock = TimeScaling(np.array([2.0, 1.5, 2.5]), np.array([15.0, 7.5, 20.0]), jerk=np.array([7500, 3750, 1e4]))
    f = np.linspace(0.0, 1.0, 5)
    points = (f, np.full((5, 3), 0.04), np.full((5, 3), 0.7), np.full((5, 3), 50.0))
    state = (4e-4, 0.0, 1e-3)
    s = np.array([0.0, 1e-4, 2e-4, 3e-3, 6e-3, 1.2e-2])
    line = (s, np.array([1.0, 0.43, 1.0, 1.0, 1.0, 1.0]), 4e4)
    v, level = clock.slope(*state, points, (1.0, 1.0, 1e-3), 50.0, line)
    assert v > 0.0 and level == 0
    grid = np.arange(-1e6, 1e6, 100.0)
    keep = _keeps_limits(clock, state, points, grid, sigma=1.0) & _keeps_plan(state, grid, 1.0, 50.0, line)
    assert _keeps_plan(state, np.array([v]), 1.0, 50.0, line)[0] and v >= grid[keep].max() - 1e-6


def test_a_floor_that_rose_above_a_falling_clock_does_not_throw_it():
    """Where the plan's bound ``X`` dipped below ``σ_min²`` and rises again, the clock ends a step under the new
    floor, still falling (``u < 0``); the step then ends between ½x and X, ``u`` of the order it had. Demanding
    ``x ≥ σ_min²`` at once asked ``v ~ u²/0``: ``x`` thrown from 3.9e-4 to 1 in one step against a fabric at
    4.7e3 rad/s² (robust_tune ``v003:left_low->right_low`` with the bearing pull at 25: 87.8 > 12.5 rad/s²)."""
    acc = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
    clock = TimeScaling(np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]), acc,
                        jerk=np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 1e4, 1e4]))  # fmt: skip
    rng = np.random.default_rng(3)
    for trial in range(50):
        f = np.linspace(0.0, 1.0, 5)
        qd = np.tile(rng.normal(scale=1.0, size=7), (5, 1))
        qdd = np.outer(1.0 + f, rng.normal(scale=3e3, size=7))
        qddd = np.tile(rng.normal(scale=1e9, size=7), (5, 1))
        x = clock.sigma_min**2 * (1 - rng.uniform(1e-3, 0.1))  # under the floor σ_min² …
        u, h = -rng.uniform(0.5, 5.0), rng.uniform(5e-6, 2e-5)  # … and falling
        X = clock.sigma_min**2 * rng.uniform(1.0, 2.0)  # the bound back above it
        if trial == 0:
            x, u, h, X = 3.9e-4, -1.891, 8.93e-6, 6.7e-4
        v, _ = clock.slope(x, u, h, (f, qd, qdd, qddd), (X, 1.0, h), 0.0, (np.zeros(1), np.array([X]), 1e6))
        end_x, end_u = x + u * h + 0.5 * v * h * h, u + v * h
        assert 0.5 * x <= end_x <= X and abs(end_u) <= 10.0, (trial, v, end_x, end_u)  # was x → 1, u → 2e5


def test_braking_reference_keeps_the_rated_jerk_at_every_millisecond():
    """A path at 3 rad/s (fabric time) into strong braking (issue 13's viability case) with a rated jerk of
    100 rad/s³: the second-order clock switched from full acceleration to full braking between two steps
    (``½ Δu q'`` of ~2·0.9·a in one sample); the third-order clock ramps, so every 1 ms difference of the reference
    acceleration is within the rated jerk, the acceleration and speed within theirs, on the unscaled path."""

    def accel(q, qd):
        s = 0.5 * (1.0 + np.tanh((q[0] - 2.0) / 0.05))
        return np.array([(1.0 - s) * 10.0 * (3.0 - qd[0]) - s * 20.0 * qd[0]])

    clock = TimeScaling(np.array([2.0]), np.array([2.0]), jerk=np.array([100.0]))
    ref = Reference(accel, np.zeros(1), dt=0.005, control=ErrorControl(max_dt=0.005), scaling=clock)
    free = Reference(accel, np.zeros(1), dt=0.005, control=ErrorControl(max_dt=0.005))
    t = np.arange(0.0, 20.0, 0.001)
    q, qd, a, _ = ref.at(t)
    assert q[-1, 0] > 2.15  # through the braking region
    jerk = np.abs(np.diff(a[:, 0])) / 0.001
    assert jerk.max() <= 100.0, jerk.max()
    assert np.abs(a).max() <= 2.0 and np.abs(qd).max() <= 2.0
    assert ref.relaxed[2:] == [0, 0]  # the limits kept on every step
    n = min(ref.n, free.n)
    np.testing.assert_array_equal(ref.Q[:n], free.Q[:n])


def test_a_tight_start_ramps_the_clock_within_the_rated_accelerations(monkeypatch):
    """A start of the robust family whose spheres sit near the walls: at rest the fabric's ``q''`` is large and
    ``q' = 0``, so a braking line whose slope is taken at the current knot alone at the full jerk share
    (``V = c j/(|q'|σ)``, unbounded) lets ``u`` climb while ``q'`` is small, and ``u`` cannot come down at the rated
    jerk once ``½ u q'`` grows (a reference acceleration 1.12× its rating within 10 ms, a step that keeps no
    limit); with ``V`` taken where ``q'`` is largest in the window, at the jerk the plan leaves, every 1 ms sample
    of the first 0.3 s keeps the rated acceleration share and jerk."""
    scene = load_scene_api(ROOT / "scenes/franka_cubbies.yaml")
    problem = scene.problem("v013:front_bottom_inner_right->right_high@dx=-0.0727,dy=0.0115,dth=0.0195", "robust")
    times, q0 = np.arange(0.0, 0.3, 0.001), np.array(scene.start(problem))
    ctl = scene.controller(problem)
    rated = ctl.integration.rated
    ref = ctl.reference(q0)
    _, _, a, _ = ref.at(times)
    assert np.all(np.abs(a) <= 0.9 * rated.acceleration * (1 + 1e-6))
    assert np.all(np.abs(np.diff(a, axis=0)) / 0.001 <= rated.jerk)
    assert ref.relaxed[2:] == [0, 0]
    # the braking slope at the current knot only, at the full share c j (as first ported): it overshoots
    windows = reference.braking_window
    share = 0.9 / (0.9 - 0.6)
    monkeypatch.setattr(reference, "braking_window",
                        lambda tau, X, V, i, n, w, lim: windows(tau, X, V, i, i + 1, 0.0, share * lim))
    ref = ctl.reference(q0)
    _, _, a, _ = ref.at(times)
    assert np.max(np.abs(a) / rated.acceleration) > 1.02 and ref.relaxed[3] > 0


def test_smooth_gates_make_the_fabric_continuous_in_the_velocity():
    """``q̈(q, q̇)`` on a circle of velocities ``q̇(θ) = ½(cos θ a + sin θ b)`` at a start in a cubby, where every
    wall pair's and joint's ``ẏ`` changes sign: with the step gates ``[ẏ < 0]`` the largest change between
    neighbouring samples stays at a jump (≈ 9 rad/s²) however fine the sampling; with the C¹ gates
    (``gate_band``) it shrinks with the spacing (a quarter at 4× the samples: Lipschitz)."""
    smooth = ["overrides.walls.gate_band=0.1", "overrides.self.gate_band=0.1", "overrides.joint_limits.gate_band=0.1"]
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=7), rng.normal(size=7)
    ratio = {}
    for name, sets in (("step", ["overrides.walls.gate_band=0", "overrides.self.gate_band=0",
                                 "overrides.joint_limits.gate_band=0"]), ("smooth", smooth)):  # fmt: skip
        scene = load_scene_api(ROOT / "scenes/franka_cubbies.yaml", sets=sets)
        problem = scene.problem("front_top_left->right_low", "validation")
        fabric, q = scene.controller(problem).fabric, np.array(scene.start(problem))
        jumps = []
        for n in (400, 1600):
            theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
            acc = np.array([fabric.accel(q, 0.5 * (np.cos(t) * a + np.sin(t) * b)) for t in theta])
            jumps.append(float(np.abs(np.diff(acc, axis=0)).max()))
        ratio[name] = jumps[1] / jumps[0]
    assert ratio["step"] > 0.9 and ratio["smooth"] < 0.35, ratio


def test_jerk_is_judged_by_default_for_a_robot_that_rates_it():
    cfg, _ = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    assert cfg.success.jerk_limit is True
    assert RunSettings(duration=1.0).jerk_limit is True
