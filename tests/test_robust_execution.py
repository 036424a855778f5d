"""Robust execution (issue 12): barriers defined on every state, error-controlled integration, honest starts,
and a stress family of scenes that ships with the project."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fabricctl.compile import CompileContext, PointSystem
from fabricctl.config.errors import ConfigError
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.sweep import NUMERICAL, reason_kind
from fabricctl.fabric import EnergizedGeometry, TransformTree, kernels, rk4
from fabricctl.fabric.integrators import ErrorControl
from fabricctl.terms import REGISTRY
from fabricctl.terms.shapes import InsideMargin, InversePower, LimitBarrier, continued_power

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "franka_cubbies.yaml"
BEHAVIOR = ROOT / "behaviors" / "franka" / "cubbies.yaml"

P = {name: REGISTRY[name].Params() for name in ("box_collision", "joint_limits", "circle_repulsion")}
# (shape, deepest state it must be defined at): the shipped barriers' shapes with their terms' continuation points
BARRIERS = {
    "wall metric k_b/y²": (InversePower(0.005, 2.0, P["box_collision"].y0), -0.08),
    "wall potential α_b/y⁸": (InversePower(1e-15, 8.0, P["box_collision"].y0), -0.08),
    "limit metric λ/x": (InversePower(0.1, 1.0, P["joint_limits"].y0), -0.3),
    "limit potential Eq. 12": (LimitBarrier(0.01, 0.5, 20.0, 0.2, P["joint_limits"].y0), -0.3),
    "circle potential α_b/x⁸": (InversePower(0.5, 8.0, P["circle_repulsion"].y0), -1.0),
}


def _value_and_slope(shape, x):
    f, df = shape.elementwise(np.array([x]))
    return float(f[0]), float(df[0])


@pytest.mark.parametrize("name", list(BARRIERS))
def test_barrier_continuation_is_c1_monotone_and_finite(name):
    shape, deepest = BARRIERS[name]
    y0 = shape.y0
    # C¹ at the joint: value and slope agree from both sides
    (fl, dl), (fr, dr) = _value_and_slope(shape, y0 * (1 - 1e-9)), _value_and_slope(shape, y0 * (1 + 1e-9))
    assert fl == pytest.approx(fr, rel=1e-6)
    assert dl == pytest.approx(dr, rel=1e-6)
    # the slope returned is the derivative of the value, on both sides of the joint and far inside
    for x in (deepest, 0.0, 0.5 * y0, 2.0 * y0):
        h = 1e-7 * max(abs(x), y0)
        fd = (_value_and_slope(shape, x + h)[0] - _value_and_slope(shape, x - h)[0]) / (2 * h)
        assert _value_and_slope(shape, x)[1] == pytest.approx(fd, rel=1e-5)
    # finite, positive and strictly decreasing from the deepest state to well outside the joint
    xs = np.linspace(deepest, 4.0 * y0, 2001)
    f, df = shape.elementwise(xs)
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(df))
    assert np.all(f > 0) and np.all(df < 0) and np.all(np.diff(f) < 0)


def test_kernel_continuation_equals_the_shapes():
    for c, p, y0 in ((0.005, 2.0, 0.005), (1e-15, 8.0, 0.005), (0.1, 1.0, 0.005)):
        for x in np.linspace(-0.1, 0.02, 97):
            ref = continued_power(c, p, y0, np.array([x]))
            assert kernels.continued_power(c, p, y0, x) == pytest.approx((ref[0][0], ref[1][0]), rel=1e-12)


def test_escape_with_a_pole_is_finite_c1_and_unbounded_towards_its_pole():
    """``½ k z²/(1 − z/d)``: zero outside the margin, ``≈ ½ k z²`` just inside, steeper than any constant force
    near ``z = d``, continued linearly (finite, C¹) from ``0.99 d``; the kernel evaluates the same shape."""
    c, d = 500.0, 0.025
    shape = InsideMargin(c, 2.0, d)
    assert _value_and_slope(shape, 0.01) == (0.0, -0.0)
    f, df = _value_and_slope(shape, -1e-4)
    assert f == pytest.approx(c * 1e-8, rel=2e-2) and df == pytest.approx(-2 * c * 1e-4, rel=2e-2)
    zc = 0.99 * d
    for x in (-0.3 * d, -0.9 * d, -0.98 * d, -zc, -1.5 * d):
        h = 1e-9
        fd = (_value_and_slope(shape, x + h)[0] - _value_and_slope(shape, x - h)[0]) / (2 * h)
        assert _value_and_slope(shape, x)[1] == pytest.approx(fd, rel=1e-5)
    (fl, dl), (fr, dr) = _value_and_slope(shape, -zc * (1 + 1e-12)), _value_and_slope(shape, -zc * (1 - 1e-12))
    assert fl == pytest.approx(fr, rel=1e-9) and dl == pytest.approx(dr, rel=1e-9)
    assert -_value_and_slope(shape, -zc)[1] > 1e3 * 2 * c * d  # far above the pole-free ½kz²'s slope at d
    for x in np.linspace(-2 * d, 0.01, 301):
        ref = shape.elementwise(np.array([x]))
        row = shape.compiled().params
        assert kernels._shape1(kernels.INSIDE_MARGIN, *row, x) == pytest.approx((ref[0][0], ref[1][0]), rel=1e-12)


def test_escape_with_a_hold_is_the_escape_shifted_out_of_the_margin():
    """``escape_hold = h``: the shape of ``y − h``, zero from ``y = h`` on (its reach, where the broad phase may
    cull); the kernel evaluates the same shape."""
    h = 0.01
    for pole in (0.0, 0.02):
        held, plain = InsideMargin(500.0, 2.0, pole, h), InsideMargin(500.0, 2.0, pole)
        assert held.reach == h and plain.reach == 0.0
        xs = np.linspace(-0.05, 0.03, 161)
        for a, b in zip(held.elementwise(xs), plain.elementwise(xs - h), strict=True):
            np.testing.assert_array_equal(a, b)
        assert _value_and_slope(held, h) == (0.0, -0.0) and _value_and_slope(held, 0.5 * h)[1] < 0.0
        c = held.compiled()
        assert c.kind == kernels.HELD_MARGIN and plain.compiled().kind == kernels.INSIDE_MARGIN
        for x in xs:
            ref = held.elementwise(np.array([x]))
            assert kernels._shape1(c.kind, *c.params, x) == pytest.approx((ref[0][0], ref[1][0]), rel=1e-12)


def _pressed_on_a_wall(sets: list[str], seconds: float = 6.0) -> tuple[float, float]:
    """The Panda's tool attracted to a goal 20 cm behind a wall (``generic.yaml``), integrated by ``rk43`` from
    rest (a start 1.2 cm inside the margin, which the escape leaves in the first second): the smallest sphere–wall
    distance (margin-relative) after that second and the stiffness ``max −Re λ(∂q̈/∂q̇)`` at the end (by central
    differences)."""
    from fabricctl import Controller

    wall = {"type": "box", "size": [0.04, 0.8, 0.8], "center": [0.55, 0.0, 0.4]}
    ctl = Controller.from_files(ROOT / "behaviors" / "franka" / "generic.yaml", ROOT / "behaviors" / "robots" /
                                "panda.yaml", [0.75, 0.0, 0.35], obstacles=[wall], sets=sets)  # fmt: skip
    a, ec = ctl.fabric.accel, ErrorControl()
    node = next(n for n in ctl.fabric.tree.nodes() if n.name.endswith("/distances"))
    q, qd = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]), np.zeros(7)
    a0, h, closest = a(q, qd), ec.max_dt, np.inf
    for k in range(int(seconds / 0.25)):
        knots, a0, h, _ = ec.advance(a, q, qd, a0, 0.25, h)
        for _, qk, qdk, _ in knots if k >= 4 else ():
            ctl.fabric.tree.forward(qk, qdk)
            closest = min(closest, float(node.x.min()))
        q, qd = knots[-1][1], knots[-1][2]
    np.testing.assert_allclose(a(q, qd), ctl.fabric.reference_accel(q, qd), rtol=1e-9, atol=1e-9)  # plan = tree
    cols = [(a(q, qd + e) - a(q, qd - e)) / 2e-6 for e in 1e-6 * np.eye(7)]
    return closest, float(-np.linalg.eigvals(np.array(cols).T).real.min())


def test_a_sphere_pressed_on_a_wall_is_held_where_the_largest_step_is_stable():
    """Issue 22's stiff stalls: a sustained force presses a sphere on a wall; the gated barrier only slows it, so
    it creeps into the band below ``y0`` where the geometry's stiffness ``2|ẏ ψ₁'|`` needs steps far below
    ``max_dt``. The generic behaviour's hold (``escape_hold`` 1 cm) keeps it out of that band at a stiffness RK4's
    ``max_dt`` keeps stable (``|h λ| ≤ 2.78``); without the hold it creeps in and the stiffness passes that."""
    stable = 2.78 / ErrorControl().max_dt
    closest, stiffness = _pressed_on_a_wall([])
    assert closest > 0.005 and stiffness < stable, (closest, stiffness)
    closest, stiffness = _pressed_on_a_wall(["overrides.walls.escape_hold=0", "overrides.walls.continuation=quadratic"])
    assert closest < 0.0055 and stiffness > stable, (closest, stiffness)


def test_a_goal_beyond_the_joint_limits_never_pushes_a_joint_through_them():
    """Every joint starts 15 mrad from a lower limit (inside the 20 mrad margin) and the goal lies where every
    joint is 0.4 rad lower: the goal force (k = 30) exceeds what the pole-free escape holds at the limit
    (k·margin = 20), which pushed every joint 21 mrad through its limit; the shipped pole holds them all."""
    import pinocchio as pin

    from fabricctl.config.load import load_robot_file
    from fabricctl.controller import Controller

    robot = load_robot_file(ROOT / "behaviors" / "robots" / "panda.yaml")
    q0 = np.array(robot.description.default_configuration)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q0 - 0.4)
    goal = data.oMf[robot.frame_id("tcp")].translation.copy()
    lower = q0 - 0.015
    ctl = Controller.from_files(ROOT / "behaviors" / "franka" / "generic.yaml", robot, goal=goal,
                                joint_limits=(lower, robot.upper))  # fmt: skip
    q = ctl.reference(q0).at(np.arange(0.0, 6.0, 0.01))[0]  # without the pole the first joint crossed at 2.8 s
    assert np.all(q >= lower), (q - lower).min(axis=0)
    assert np.any((q - lower).min(axis=0) < 0.02)  # the goal did push joints into the margin


def _stiff_barrier_fabric():
    """A 2-D point moving fast past a circle under its plain barrier geometry and a constant-metric attraction
    geometry (a full-rank energy), energized (no forcing)."""
    tree = TransformTree(2)
    ctx = CompileContext(tree, PointSystem(2), np.array([-2.0, 0.0]), [(np.zeros(2), 0.5)])
    terms = {
        "circle_repulsion": {"metric_gate": False, "policy_gate": False, "k_b": 0.2, "alpha_b": 0.05},
        "attraction": {"m_high": 1.0, "m_low": 1.0, "k": 0.5},
    }
    for kind, params in terms.items():
        t = REGISTRY[kind]()
        for pl in t.place(t.Params.model_validate(params), ctx, kind, "test", "geometry", "geometric"):
            tree.add_term(pl.space, pl.term)
    law = EnergizedGeometry()

    def accel(q, qd):
        return law.accel(tree.evaluate(q, qd), qd, 1.0)

    def energy(q, qd):
        tree.forward(q, qd)
        return sum(term.energy_value(n.x, n.xd) for n in tree.nodes() for term in n.terms)

    return accel, energy


def test_adaptive_steps_keep_energy_where_fixed_rk4_at_the_same_mean_step_does_not():
    accel, energy = _stiff_barrier_fabric()
    q0, qd0 = np.array([1.5, 0.1]), np.array([-8.0, 0.0])  # grazes the circle at 8 m/s
    e0, duration = energy(q0, qd0), 1.0
    control = ErrorControl(atol=1e-6, rtol=1e-6, max_dt=0.02)
    knots, _, _, rejected = control.advance(accel, q0, qd0, accel(q0, qd0), duration, 0.02)
    q, qd = knots[-1][1], knots[-1][2]
    assert rejected > 0  # the stiff passage was met
    assert abs(energy(q, qd) - e0) < 1e-4 * e0
    n = len(knots) - 1  # fixed RK4 at the adaptive run's mean step
    q, qd = q0.copy(), qd0.copy()
    with np.errstate(all="ignore"):
        for _ in range(n):
            q, qd = rk4(accel, q, qd, duration / n)
        drift = abs(energy(q, qd) - e0) / e0 if np.all(np.isfinite(qd)) else np.inf
    assert drift > 1e-2


def test_family_split_is_seeded_and_draws_different_worlds():
    cfg, src = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    a = resolve_split(cfg, "stress", list(rt.cubbies), src)
    b = resolve_split(cfg, "stress", list(rt.cubbies), src)
    assert [p.id for p in a] == [p.id for p in b] and len(a) >= 500
    assert len({p.id for p in a}) == len(a)
    worlds = {p.world for p in a}
    assert len(worlds) == cfg.splits["stress"].family.variants
    sizes = [json.loads(w)["size"] for w in worlds]
    lo, hi = cfg.splits["stress"].family.size
    assert lo <= min(sizes) < max(sizes) <= hi
    assert any(len(json.loads(w)["sets"]) < len(cfg.cubbies.sets) for w in worlds)  # side columns dropped
    sample = resolve_split(cfg, "stress_sample", list(rt.cubbies), src)
    assert {p.world for p in sample} <= worlds  # the sample's shelves are the family's first ones


def test_a_family_can_run_another_splits_pairs_on_every_drawn_shelf():
    """``pairs: train``: the training pairs on each variant, nothing else; an unknown split is a located error."""
    cfg, src = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    train = {(p.start_cubby, p.goal_cubby) for p in resolve_split(cfg, "train", list(rt.cubbies), src)}
    family = resolve_split(cfg, "train_shelves", list(rt.cubbies), src)
    variants = cfg.splits["train_shelves"].family.variants
    assert len(family) == variants * len(train)  # every set kept: every training pair on every shelf
    assert {(p.start_cubby, p.goal_cubby) for p in family} == train
    assert len({p.world for p in family}) == variants
    bad = cfg.model_copy(deep=True)
    bad.splits["train_shelves"].family.pairs = "trian"
    with pytest.raises(ConfigError, match="pairs.*trian") as err:
        resolve_split(bad, "train_shelves", list(rt.cubbies), src)
    assert "train" in str(err.value)  # the hint names the split meant


def _walls_margin_start(extra: float):
    """A cubby start and the wall margin that puts its closest sphere ``extra`` inside it."""
    cfg, _ = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    problem = rt.cubby_problem("front_top_left", "right_low")
    gap = rt._clearance_map()(np.array(problem.start))
    return rt, problem, gap + extra


def test_start_5mm_inside_a_wall_margin_runs_without_divergence():
    rt, problem, margin = _walls_margin_start(0.005)
    behavior = load_behavior(BEHAVIOR, [f"overrides.walls.margin={margin}"])
    result = rt.run_problem(behavior.config, problem)
    assert any("inside the margin" in n and "0.0050 m" in n for n in result.notes), result.notes
    assert not result.reason.startswith(("diverged", "stiff")), result.reason
    assert result.success, result.reason


def test_start_inside_the_joint_limit_margin_is_reported_and_runs():
    cfg, _ = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    problem = rt.cubby_problem("front_top_left", "right_low")
    q = np.array(problem.start)
    q[6] = rt.system.robot.upper[6] - 0.009  # the wrist 9 mrad from its limit, 11 mrad inside the 0.02 rad margin
    problem = problem.model_copy(update={"start": q.tolist()})
    result = rt.run_problem(load_behavior(BEHAVIOR).config, problem)
    assert any("joint 7 upper limit 0.0110 rad inside the margin" in n for n in result.notes), result.notes
    assert not result.reason.startswith(("diverged", "stiff")), result.reason
    assert result.success, result.reason


def test_stress_sample_sweeps_with_no_divergence(tmp_path):
    """The CI sample of the stress family (3 drawn shelves, tight starts) through `fabricctl sweep`."""
    out = tmp_path / "stress"
    proc = subprocess.run(
        [sys.executable, "-m", "fabricctl", "sweep", str(SCENE), "--split", "stress_sample", "--workers", "2",
         "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "results.json").read_text())
    assert doc["n"] == 6 and doc["divergences"] == 0, doc["failures"]
    assert not set(doc["failures"]) & set(NUMERICAL)
    assert sum(r["success"] for r in doc["problems"]) >= 5, [r["reason"] for r in doc["problems"]]
    assert reason_kind("stiff at t=1.000s: step below min_dt=1e-08 s") == "stiff"


def test_rk43_is_fixed_step_rk4_where_no_step_is_rejected():
    accel, _ = _stiff_barrier_fabric()
    q, qd = np.array([2.0, 1.5]), np.array([-0.2, 0.1])  # far from the circle: smooth
    control = ErrorControl(max_dt=0.01)
    a0, h = accel(q, qd), 0.01
    qr, qdr = q.copy(), qd.copy()
    for _ in range(20):
        knots, a0, h, rejected = control.advance(accel, q, qd, a0, 0.01, h)
        assert rejected == 0 and len(knots) == 2
        q, qd = knots[-1][1], knots[-1][2]
        qr, qdr = rk4(accel, qr, qdr, 0.01)
    assert np.array_equal(q, qr) and np.array_equal(qd, qdr)
