"""The compiled exact sphere–primitive distances (maps/primitives.py) against coal: distances and normals to
1e-9, the curvature term ``J̇q̇`` to coal's central difference of its normal; the broad phase never skips a
pair with a nonzero contribution."""

from __future__ import annotations

import coal
import numpy as np
import pytest

from fabricctl.fabric import kernels
from fabricctl.geometry import Solid
from fabricctl.maps import primitives
from fabricctl.maps.shapes import SpheresToShapes

RNG = np.random.default_rng(8)


class Fixed:
    def frame_id(self, name):
        return 0


def _quat():
    q = RNG.normal(size=4)
    return tuple(float(v) for v in q / np.linalg.norm(q))


SHAPES = [
    Solid("sphere", np.array([0.1, -0.2, 0.3]), _quat(), 0.07),
    Solid("capsule", np.array([0.0, 0.1, 0.2]), _quat(), 0.04, 0.3),
    Solid("cylinder", np.array([-0.1, 0.0, 0.25]), _quat(), 0.06, 0.25),
]


def _coal_reference(shape, radius, P, V):
    """``(y, n, vᵀ(∂n/∂p)v)`` by coal: signed distance, normal and the normal's central difference."""
    geom = {"sphere": lambda: coal.Sphere(shape.radius), "capsule": lambda: coal.Capsule(shape.radius, shape.length),
            "cylinder": lambda: coal.Cylinder(shape.radius, shape.length)}[shape.kind]()
    T = coal.Transform3s()
    T.setTranslation(shape.center)
    T.setRotation(shape.rotation())
    sphere, T2 = coal.Sphere(radius), coal.Transform3s()
    req, res = coal.DistanceRequest(), coal.DistanceResult()

    def at(p):
        T2.setTranslation(p)
        res.clear()
        d = coal.distance(geom, T, sphere, T2, req, res)
        return d, np.array(res.normal)

    d, n = at(P)
    h = 1e-6
    s = np.linalg.norm(V)
    curv = float((at(P + h * V / s)[1] - at(P - h * V / s)[1]) @ V) * s / (2 * h)
    return d, n, curv


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.kind)
def test_primitive_distances_equal_coal(shape):
    radius = 0.03
    m = SpheresToShapes(Fixed(), ["p"], np.array([radius]), [shape], 0.0)
    checked = inside = 0
    for _ in range(300):
        P = np.asarray(shape.center) + RNG.normal(size=3) * 0.15
        V = RNG.normal(size=3)
        C = RNG.normal(size=3)
        y, xd, Jd, n = m.pairs(P[None], V[None], C[None])
        d, nc, curv = _coal_reference(shape, radius, P, V)
        if abs(d) < 1e-4:
            continue  # at the surface coal's normal is ill-defined
        if d + radius < 0.0 and shape.kind == "cylinder":
            continue  # coal's EPA inside a cylinder may report the deeper of side and face (not the minimum)
        inside += int(d + radius < 0.0)
        np.testing.assert_allclose(y[0, 0], d, rtol=0, atol=1e-9)
        np.testing.assert_allclose(n[:, 0, 0], nc, rtol=0, atol=1e-7)
        np.testing.assert_allclose(xd[0, 0], nc @ V, rtol=0, atol=1e-7)
        np.testing.assert_allclose(Jd[0, 0], nc @ C + curv, rtol=1e-4, atol=1e-4)
        checked += 1
    assert checked > 200 and (inside > 5 or shape.kind == "cylinder")


def test_broad_phase_keeps_every_approaching_pair():
    """Whenever ``receding`` says a pair recedes from the shape's ball, the exact ``ẏ`` is not negative; the
    distance bound holds; ``vanishes`` only where every term's condition does."""
    culled = 0
    for shape in SHAPES:
        kind, a, h, rho = primitives.encode(shape)
        m = SpheresToShapes(Fixed(), ["p"], np.array([0.02]), [shape], 0.0)
        for _ in range(2000):
            P = np.asarray(shape.center) + RNG.normal(size=3) * 0.3
            V = RNG.normal(size=3)
            c = np.asarray(shape.center, dtype=float)
            y, yd = (a[0, 0] for a in m.pairs(P[None], V[None], np.zeros((1, 3)))[:2])
            if kernels.prim_receding(*P, *V, c, rho):
                culled += 1
                assert yd >= 0.0
            assert y >= np.linalg.norm(P - c) - rho - 0.02
            # a gated term (reach inf) and a term of reach 0: vanishes only where both do
            gated, reach = np.array([True, False]), np.array([np.inf, 0.0])
            if kernels.prim_vanishes(*P, *V, c, rho, 0.02, gated, reach):
                assert yd >= 0.0 and y >= 0.0
    assert culled > 1000


def test_cylinder_inside_is_the_nearer_of_side_and_face():
    shape = SHAPES[2]
    m = SpheresToShapes(Fixed(), ["p"], np.array([0.0]), [shape], 0.0)
    R, c = shape.rotation(), np.asarray(shape.center)
    for rho, z in ((0.035, 0.123), (0.012, 0.08), (0.05, 0.0), (0.0, -0.1)):
        P = c + R @ np.array([rho, 0.0, z])
        y = m.pairs(P[None], np.zeros((1, 3)), np.zeros((1, 3)))[0][0, 0]
        assert y == pytest.approx(-min(shape.radius - rho, 0.5 * shape.length - abs(z)), abs=1e-12)
