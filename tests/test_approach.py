"""The generic pose approach: the approach term (``terms/approach.py``) on a point in R³ with a pose goal (where it
pulls and lets go, HD2, energy conservation of its energized geometry) and the orientation term's arc potential
(``shapes.ArcNorm``); plan = tree and goal updates are covered with ``generic.yaml`` in ``test_plan.py`` and
``test_inputs.py``."""

from __future__ import annotations

import numpy as np
import pytest

from fabricctl.compile import CompileContext, PointSystem
from fabricctl.fabric import EnergizedGeometry, TransformTree, rk4
from fabricctl.fabric.execution import resolve
from fabricctl.geometry import quat_matrix
from fabricctl.terms import REGISTRY
from fabricctl.terms.shapes import ArcNorm, SmoothNorm
from tests.helpers import fd_jacobian

GOAL = np.array([0.5, 0.1, 0.4])
R_GOAL = quat_matrix((0.7071068, 0.0, 0.7071068, 0.0))  # z axis along +x: the hand approaches along +x
PARAMS = {"distance": 0.15, "r": 0.075, "switch_alpha": 40.0, "k": 15.0}


def build(form="geometric", role="forcing", **params):
    tree = TransformTree(3)
    ctx = CompileContext(tree, PointSystem(3), GOAL, target_rotation=R_GOAL)
    t = REGISTRY["approach_waypoint"]()
    placements = t.place(t.Params.model_validate(PARAMS | params), ctx, "approach", "test", role, form)
    for p in placements:
        tree.add_term(p.space, p.term)
    return tree, placements, ctx


def test_pre_grasp_point_is_behind_the_goal_along_its_axis():
    tree, (placement,), _ = build()
    a = R_GOAL[:, 2]
    w = GOAL - 0.15 * a
    # the potential's minimum is the pre-grasp point: x − x_w is the space's coordinate
    tree.forward(w, np.zeros(3))
    np.testing.assert_allclose(tree.node(placement.space).x, 0.0, atol=1e-12)
    assert w[0] < GOAL[0]  # behind the goal, against the approach direction


def test_potential_pulls_off_the_approach_line_and_lets_go_on_it():
    _, (placement,), _ = build()
    psi = placement.term.potential
    a = R_GOAL[:, 2]
    w = GOAL - 0.15 * a
    on_line = [GOAL - s * a for s in (0.02, 0.15, 0.3)]
    off_line = [w + np.array([0.0, 0.2, 0.0]), GOAL + np.array([0.0, 0.1, -0.25])]
    assert all(np.linalg.norm(psi(x - w)[1]) < 0.01 * 15.0 for x in on_line)  # let go: 1 − σ ≈ 0.0025
    for x in off_line:
        force = -psi(x - w)[1]
        assert np.linalg.norm(force) > 0.5 * 15.0 and force @ (w - x) > 0  # drawn to the pre-grasp point
    for x in [*on_line, *off_line, GOAL + np.array([0.03, 0.04, -0.01])]:
        z = x - w
        np.testing.assert_allclose(psi(z)[1], fd_jacobian(lambda y: np.atleast_1d(psi(y)[0]), z)[0], atol=1e-5)


def test_forcing_is_a_gradient_field():
    """``∂(∇Ψ)/∂x`` symmetric: the forcing has a potential (``fabricctl check``'s forcing test)."""
    _, (placement,), _ = build()
    psi = placement.term.potential
    rng = np.random.default_rng(4)
    for _ in range(10):
        z = rng.normal(scale=0.2, size=3)
        H = fd_jacobian(lambda y: psi(y)[1], z)
        np.testing.assert_allclose(H, H.T, atol=1e-4 * (1.0 + np.abs(H).max()))


def test_potential_is_smooth_on_the_approach_line():
    """No cone on the line: ``∇Ψ`` is continuous across it and its Hessian there is bounded by the term's scales
    (``k/r`` and ``k α_s``), so a point the goal holds on its line does not chatter across it (a switch on ``y₂``
    itself jumps the force by ``α_s ψ₁ (1 − t²)`` across the line, and its Hessian grows as ``1/y₂``)."""
    _, (placement,), _ = build(r=0.03)  # α_s r = 1.2: the switch still acts on the line
    psi = placement.term.potential
    a = R_GOAL[:, 2]
    w = GOAL - 0.15 * a
    side = np.array([0.0, 1.0, 0.0])  # normal to the line
    for s in (0.05, 0.1, 0.2):
        x = GOAL - s * a - w
        jump = psi(x + 1e-7 * side)[1] - psi(x - 1e-7 * side)[1]
        assert np.linalg.norm(jump) < 1e-3, jump
        H = fd_jacobian(lambda y: psi(y)[1], x)
        assert np.abs(H).max() < 10.0 * 15.0 * (1.0 / 0.03 + 40.0)


def test_no_term_without_a_goal_orientation():
    tree = TransformTree(3)
    ctx = CompileContext(tree, PointSystem(3), GOAL)
    t = REGISTRY["approach_waypoint"]()
    assert t.place(t.Params.model_validate({}), ctx, "approach", "test", "geometry", "geometric") == []


def _states(rng, n=10):
    return [(GOAL + rng.normal(scale=0.2, size=3), rng.normal(size=3)) for _ in range(n)]


def test_geometry_is_hd2_and_metric_hd0():
    tree, (placement,), _ = build(role="geometry")
    for q, qd in _states(np.random.default_rng(3)):
        tree.forward(q, qd)
        node = tree.node(placement.space)
        a = placement.term.evaluate(node.x, node.xd).geometry
        for lam in (0.3, 2.0, 7.5):
            b = placement.term.evaluate(node.x, lam * node.xd).geometry
            np.testing.assert_allclose(b.M, a.M, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(b.f, lam**2 * a.f, rtol=1e-9, atol=1e-9)
        r1, r3 = resolve(tree.evaluate(q, qd), qd), resolve(tree.evaluate(q, 3.0 * qd), 3.0 * qd)
        np.testing.assert_allclose(r3.pi0, 9.0 * r1.pi0, rtol=1e-8, atol=1e-9)
        M = tree.evaluate(q, qd).energy.M
        assert np.all(np.linalg.eigvalsh(0.5 * (M + M.T)) >= -1e-12)


@pytest.mark.parametrize("form", ["geometric", "lagrangian"])
def test_energized_unforced_geometry_conserves_energy(form):
    tree, _, _ = build(form=form, role="geometry")
    law = EnergizedGeometry()

    def energy(q, qd):
        tree.forward(q, qd)
        return sum(t.energy_value(n.x, n.xd) for n in tree.nodes() for t in n.terms)

    # off the approach line, where the geometry bends the path
    q, qd = GOAL + np.array([-0.1, 0.25, 0.1]), np.array([0.3, -0.5, 0.2])
    e0 = energy(q, qd)
    assert e0 > 0
    for _ in range(1600):  # a small step: the column switch is steep (α_s r = 3)
        q, qd = rk4(lambda q, qd: law.accel(tree.evaluate(q, qd), qd, 1.0), q, qd, 5e-4)
    assert energy(q, qd) == pytest.approx(e0, rel=1e-4)


def test_goal_update_moves_the_line_and_the_pre_grasp_point():
    tree, (placement,), ctx = build()
    R = quat_matrix((0.5, 0.5, 0.5, 0.5))
    goal = np.array([0.3, -0.2, 0.6])
    ctx.inputs.set_goal(goal, R)
    w = goal - 0.15 * R[:, 2]
    tree.forward(w, np.zeros(3))
    np.testing.assert_allclose(tree.node(placement.space).x, 0.0, atol=1e-12)
    assert np.linalg.norm(placement.term.potential(goal - 0.1 * R[:, 2] - w)[1]) < 0.15  # on the new line: let go


def _torque(potential, theta: float, a: float = 0.1) -> float:
    """Torque about z of the potential on a point ``a e_x`` rotated by ``θ`` about z from its goal."""
    r = a * np.array([np.cos(theta), np.sin(theta), 0.0])
    x = r - np.array([a, 0.0, 0.0])  # the point's coordinate: its offset from its goal position
    _, grad = potential(x)
    return float(np.cross(r, -grad)[2])


def test_arc_potential_keeps_the_torque_that_the_chord_potential_loses():
    k, alpha, a = 10.0, 10.0, 0.1
    arc, chord = ArcNorm(k, alpha, 2 * a), SmoothNorm(k, alpha)
    for deg in (60.0, 100.0, 140.0):
        th = np.radians(deg)
        assert -_torque(arc, th) == pytest.approx(k * a * np.tanh(alpha * a * th), rel=1e-9)  # restoring, constant
    th = np.radians(140.0)
    assert -_torque(chord, th) < 0.4 * -_torque(arc, th)  # the chord's k a tanh(·) cos(θ/2): a third


def test_arc_potential_gradient_is_its_derivative():
    arc = ArcNorm(10.0, 10.0, 0.2, 0.9)
    rng = np.random.default_rng(5)
    for r in (0.01, 0.1, 0.17, 0.25, 0.6):  # below and beyond r_c = 0.18 (the linear continuation)
        x = r * rng.normal(size=3) / np.sqrt(3.0)
        np.testing.assert_allclose(arc(x)[1], fd_jacobian(lambda z: np.atleast_1d(arc(z)[0]), x)[0], rtol=1e-5,
                                   atol=1e-6)  # fmt: skip
