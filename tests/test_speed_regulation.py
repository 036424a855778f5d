"""Speed regulation extensions and the geodesics of attraction geometries (why the cubby attractors use k 15)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fabricctl.compile import CompileContext, PointSystem
from fabricctl.fabric import EnergizedGeometry, TransformTree, rk4
from fabricctl.fabric.execution import SpeedControl
from fabricctl.terms import REGISTRY

LAW = dict(v_d=1.0, alpha_eta=20.0, alpha_shift=2.0, B=8.0, B_low=0.5, alpha_beta=20.0, r=0.08, k_boost=1.0)


def regulation(law: SpeedControl, speed: float, distance: float, speed_ratio: float = 0.0) -> float:
    """``α_reg`` with the energization coefficients set to zero, at tool speed ``speed``."""
    return law.regulation(0.0, 0.0, 0.0, 0.5 * speed**2, distance, speed_ratio)


def test_zero_brake_horizon_is_eq8_and_a_horizon_brakes_earlier_in_proportion_to_speed():
    eq8, ahead = SpeedControl(**LAW), SpeedControl(**LAW, brake_horizon=0.125)
    for d in (0.05, 0.2, 0.5):
        assert regulation(ahead, 0.0, d) == pytest.approx(regulation(eq8, 0.0, d))  # at rest: Eq. 8
    # moving at 2 m/s, τ = 0.125 s: damping is half on at r + 0.25 m instead of r
    s_half = regulation(ahead, 2.0, LAW["r"] + 0.25)
    eq8_half = regulation(eq8, 2.0, LAW["r"])
    assert s_half == pytest.approx(eq8_half, abs=1e-9)
    assert regulation(ahead, 2.0, 0.3) < regulation(eq8, 2.0, 0.3) - 0.5 * LAW["B"]


def test_boost_is_off_once_a_joint_reaches_its_rated_speed():
    limited = SpeedControl(**LAW, joint_speed_limits=(2.0, 1.0))
    no_boost = SpeedControl(**{**LAW, "k_boost": 0.0})
    far = 1.0
    assert limited.speed_ratio(np.array([1.0, -0.5])) == pytest.approx(0.5)
    assert regulation(limited, 0.2, far, limited.speed_ratio(np.array([1.0, 0.2]))) > regulation(no_boost, 0.2, far) + 1
    for qd in ([0.1, 1.0], [-2.0, 0.0], [3.0, -2.0]):  # the second joint, the first, both at or above their limits
        ratio = limited.speed_ratio(np.array(qd))
        assert regulation(limited, 0.2, far, ratio) == pytest.approx(regulation(no_boost, 0.2, far))


def geodesic_radii(k: float, start_radius: float, length: float) -> np.ndarray:
    """Distances to the attractor along the energized geometry ``ẍ = −‖ẋ‖² ∇ψ₁`` (Eq. 15, constant metric) of a
    point starting at ``start_radius`` with unit speed tangential to the attractor."""
    tree = TransformTree(2)
    ctx = CompileContext(tree, PointSystem(2), np.zeros(2), [])
    term = REGISTRY["attraction"]()
    params = term.Params.model_validate({"m_high": 1.0, "m_low": 1.0, "k": k, "alpha_psi": 50.0})
    for p in term.place(params, ctx, "attractor", "test", "geometry", "geometric"):
        tree.add_term(p.space, p.term)
    law = EnergizedGeometry()

    def accel(q, qd):
        return law.accel(tree.evaluate(q, qd), qd, 1.0)

    q, qd, dt = np.array([start_radius, 0.0]), np.array([0.0, 1.0]), 2e-3
    radii = []
    for _ in range(int(length / dt)):
        q, qd = rk4(accel, q, qd, dt)
        radii.append(float(np.linalg.norm(q)))
    return np.array(radii)


@pytest.mark.parametrize("k", [2.0, 5.0])
def test_attraction_geodesics_orbit_at_radius_one_over_k(k):
    """The heading θ to the attractor obeys dθ/ds = sin θ (1/r − k): a circle of radius 1/k is a geodesic, and from
    inside it the path turns away, so an attraction geometry alone never brings a point closer than 1/k."""
    one_turn = 2.0 * math.pi / k
    orbit = geodesic_radii(k, 1.0 / k, 1.2 * one_turn)
    assert np.max(np.abs(orbit * k - 1.0)) < 0.01
    inside = geodesic_radii(k, 0.5 / k, 1.2 * one_turn)
    assert inside.min() > 0.99 * 0.5 / k and inside.max() > 0.9 / k
    outside = geodesic_radii(k, 2.0 / k, 2.0 * one_turn)
    assert outside.min() < 1.5 / k
