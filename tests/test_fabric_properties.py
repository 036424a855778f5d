"""The theory's properties, checked numerically for every shipped term type (DESIGN.md)."""

from __future__ import annotations

import numpy as np
import pytest

from fabricctl.compile import CompileContext, PointSystem
from fabricctl.fabric import BasicDamping, EnergizedGeometry, Spec, TransformTree, bending_term, energization, rk4
from fabricctl.fabric.execution import resolve
from fabricctl.maps.basic import CoordinateLimit, Offset, SphereDistance
from fabricctl.terms import REGISTRY
from tests.helpers import check_map, euler_lagrange

RNG = np.random.default_rng(7)


class LimitedPoint(PointSystem):
    """A point in R^n whose coordinates have limits (so joint-limit terms can be placed on it)."""

    def __init__(self, n, lower, upper):
        super().__init__(n)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)

    def joint_limits(self):
        return self.lower, self.upper


# (type, params, role) for every registered term type, in both fabric forms where meaningful
CASES = {
    "attraction_rbf": ("attraction", {}, "forcing"),
    "attraction_tanh": ("attraction", {"metric": "tanh", "r0": 0.5, "alpha_m": 3.0}, "forcing"),
    "circle_gated": ("circle_repulsion", {"metric_gate": True}, "geometry"),
    "circle_plain": ("circle_repulsion", {"metric_gate": False}, "geometry"),
    "joint_limits": ("joint_limits", {"a1": 0.1}, "geometry"),
    "default_configuration": ("default_configuration", {"configuration": [0.2, -0.3]}, "geometry"),
}


ROBOT_TYPES = {"box_collision", "cubby_extraction", "cubby_attraction", "waypoint_attraction"}  # test_franka.py
ROBOT_TYPES |= {"orientation_attraction"}  # test_worlds.py (FrameOffsetPoint Jacobians, `check` of generic.yaml)
ROBOT_TYPES |= {"self_collision"}  # test_self_collision.py
ROBOT_TYPES |= {"goal_bearing"}  # test_goal_bearing.py
ROBOT_TYPES |= {"approach_waypoint"}  # test_approach.py (a pose goal in R³)
ROBOT_TYPES |= {"planned_path"}  # test_planner.py


def test_every_registered_type_is_covered():
    assert {c[0] for c in CASES.values()} | ROBOT_TYPES == set(REGISTRY)


def build(case: str, form: str = "geometric", role: str | None = None) -> tuple[TransformTree, list]:
    kind, params, default_role = CASES[case]
    tree = TransformTree(2)
    ctx = CompileContext(tree, LimitedPoint(2, [-3, -3], [3, 3]), np.array([-2.0, 0.5]), [(np.zeros(2), 0.6)])
    t = REGISTRY[kind]()
    placements = t.place(t.Params.model_validate(params), ctx, case, "test", role or default_role, form)
    for p in placements:
        tree.add_term(p.space, p.term)
    return tree, placements


def random_state():
    # outside the circle of radius 0.6 and inside the limits
    while True:
        q = RNG.uniform(-2.5, 2.5, 2)
        if np.linalg.norm(q) > 0.9:
            return q, RNG.normal(size=2)


@pytest.mark.parametrize("case", list(CASES))
def test_geometry_is_hd2_and_metric_hd0(case):
    tree, placements = build(case, role="geometry")
    for _ in range(20):
        q, qd = random_state()
        for p in placements:
            node = tree.node(p.space)
            tree.forward(q, qd)
            x, xd = node.x, node.xd
            for lam in (0.3, 2.0, 7.5):
                a = p.term.evaluate(x, xd).geometry
                b = p.term.evaluate(x, lam * xd).geometry
                np.testing.assert_allclose(b.M, a.M, rtol=1e-12, atol=1e-12)  # HD0 metric
                np.testing.assert_allclose(b.f, lam**2 * a.f, rtol=1e-9, atol=1e-9)  # HD2 policy (f = −Mπ)
        # the root geometry π₀ (pulled back through the tree) is HD2 too
        ch1 = tree.evaluate(q, qd)
        ch2 = tree.evaluate(q, 3.0 * qd)
        np.testing.assert_allclose(resolve(ch2, 3 * qd).pi0, 9.0 * resolve(ch1, qd).pi0, rtol=1e-8, atol=1e-9)


@pytest.mark.parametrize("case", list(CASES))
def test_metric_is_positive_semidefinite(case):
    tree, _ = build(case)
    for _ in range(20):
        q, qd = random_state()
        M = tree.evaluate(q, qd).energy.M
        assert np.all(np.linalg.eigvalsh(0.5 * (M + M.T)) >= -1e-12)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("form", ["geometric", "lagrangian"])
def test_energized_unforced_geometry_conserves_energy(case, form):
    tree, _ = build(case, form=form, role="geometry")
    law = EnergizedGeometry()

    def accel(q, qd):
        ch = tree.evaluate(q, qd)
        return law.accel(ch, qd, 1.0)

    def energy(q, qd):
        tree.forward(q, qd)
        return sum(t.energy_value(n.x, n.xd) for n in tree.nodes() for t in n.terms)

    q, qd = np.array([1.4, 0.9]), np.array([-0.6, -0.5])
    e0 = energy(q, qd)
    assert e0 > 0
    for _ in range(400):
        q, qd = rk4(accel, q, qd, 2e-3)
    assert energy(q, qd) == pytest.approx(e0, rel=1e-5)


@pytest.mark.parametrize("case", list(CASES))
def test_bending_term_does_zero_work_and_matches_energization(case):
    tree, _ = build(case, role="geometry")
    for _ in range(10):
        q, qd = random_state()
        ch = tree.evaluate(q, qd)
        r = resolve(ch, qd)
        if qd @ ch.energy.M @ qd < 1e-9:
            continue
        f_f = bending_term(r.pi0, qd, ch.energy)
        assert abs(qd @ f_f) < 1e-8 * (1 + np.linalg.norm(f_f) * np.linalg.norm(qd))
        # Eq. 2: Me (π + α ẋ) + fe + f_f = 0 where the metric is full rank
        if np.linalg.matrix_rank(ch.energy.M) == 2:
            resid = ch.energy.M @ (r.pi0 + r.alpha_le * qd) + ch.energy.f + f_f
            np.testing.assert_allclose(resid, 0, atol=1e-8 * (1 + np.abs(ch.energy.f).max()))


def test_energization_sign_conserves_energy_and_paper_sign_does_not():
    """α = −ẋᵀ(Me a + fe)/(ẋᵀ Me ẋ) makes dLe/dt = 0; the bracket of the paper's Eq. 1 doubles the rate."""
    tree, _ = build("circle_plain")
    q, qd = np.array([1.2, 0.4]), np.array([-0.7, 0.1])
    ch = tree.evaluate(q, qd)
    a = resolve(ch, qd).pi0
    alpha = energization(a, qd, ch.energy)
    rate = lambda acc: qd @ (ch.energy.M @ acc + ch.energy.f)  # noqa: E731  dLe/dt
    assert abs(rate(a + alpha * qd)) < 1e-10
    assert abs(rate(a - alpha * qd)) > 1e-3


@pytest.mark.parametrize("form", ["geometric", "lagrangian"])
def test_total_energy_decreases_under_damping(form):
    tree = TransformTree(2)
    ctx = CompileContext(tree, PointSystem(2), np.array([-2.0, 0.3]), [(np.zeros(2), 0.6)])
    for kind, role in (("circle_repulsion", "geometry"), ("attraction", "forcing")):
        t = REGISTRY[kind]()
        params = t.Params.model_validate({"metric_gate": False} if kind == "circle_repulsion" else {})
        for p in t.place(params, ctx, kind, "test", role, form):
            tree.add_term(p.space, p.term)
    law = BasicDamping(beta=1.5)

    def accel(q, qd):
        return law.accel(tree.evaluate(q, qd), qd, 1.0)

    q, qd = np.array([2.0, 0.2]), np.zeros(2)
    values = [tree.lyapunov(q, qd)]
    for _ in range(1500):
        q, qd = rk4(accel, q, qd, 1e-2)
        values.append(tree.lyapunov(q, qd))
    steps = np.diff(values)
    assert np.all(steps <= 1e-7 * abs(values[0]))
    assert values[-1] < 0.05 * values[0]


@pytest.mark.parametrize("case", list(CASES))
def test_pullback_equals_euler_lagrange_of_pulled_energy(case):
    """(JᵀMeJ, Jᵀ(fe + Me J̇q̇)) equals the Euler–Lagrange equation of L(q, q̇) = Σ Le(φ(q), J q̇), computed
    directly in root coordinates by finite differences."""
    tree, _ = build(case)

    def L(q, qd):
        tree.forward(q, qd)
        return sum(t.energy_value(n.x, n.xd) for n in tree.nodes() for t in n.terms)

    for _ in range(5):
        q, qd = random_state()
        ch = tree.evaluate(q, qd)
        M, f = euler_lagrange(L, q, qd)
        scale = 1 + np.abs(ch.energy.M).max()
        np.testing.assert_allclose(ch.energy.M, M, atol=1e-4 * scale)
        np.testing.assert_allclose(ch.energy.f, f, atol=1e-4 * (1 + np.abs(f).max()))


def test_two_level_tree_equals_single_composed_map():
    """Pulling a spec through two maps equals pulling it through their composition."""
    inner, outer = Offset(np.array([0.3, -0.2])), SphereDistance(np.array([0.1, 0.4]), 0.7)
    q, qd = np.array([1.3, 0.2]), np.array([0.4, -0.9])
    x, J1, c1 = inner(q, qd)
    y, J2, c2 = outer(x, J1 @ qd)
    spec = Spec(np.array([[2.5]]), np.array([0.7]))
    two = spec.pull(J2, c2).pull(J1, c1)
    # composed map φ(q) = outer(inner(q)): J = J2 J1, J̇q̇ = J2 c1 + c2
    one = spec.pull(J2 @ J1, J2 @ c1 + c2)
    np.testing.assert_allclose(two.M, one.M)
    np.testing.assert_allclose(two.f, one.f)


@pytest.mark.parametrize(
    "task_map",
    [Offset(np.array([0.5, -1.0])), CoordinateLimit(1, -2.0, 1.0, 2), CoordinateLimit(0, 2.0, -1.0, 2),
     SphereDistance(np.array([0.2, -0.1]), 0.8)],
    ids=["offset", "lower_limit", "upper_limit", "circle"],
)
def test_map_jacobians_match_finite_differences(task_map):
    for _ in range(10):
        check_map(task_map, RNG.uniform(1.0, 2.0, 2) * RNG.choice([-1, 1], 2), RNG.normal(size=2))
