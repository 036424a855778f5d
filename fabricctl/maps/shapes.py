"""Distances of robot collision spheres to obstacles of any shape through coal, as one map ``q → y ∈ R^{K·S}``.

For sphere ``k`` (centre ``p_k(q)``, radius ``r_k``) and shape ``s``, coal's ``distance`` gives the signed
distance ``d`` (negative inside a primitive or a convex shape; the unsigned distance to the surface of a BVH mesh)
and the unit normal ``n`` from the shape to the sphere, the gradient of ``d`` in ``p``: ``y = d − margin``,
``J = nᵀ J_p``. The curvature term is ``J̇q̇ = nᵀ J̇_p q̇ + ṗᵀ (∂n/∂p) ṗ``; ``(∂n/∂p) ṗ`` is a central difference
of coal's normal along ``ṗ`` (steps of ``h = 1e-6 m``; zero on a face, ``(I − n nᵀ)ṗ/‖p − w‖`` at a vertex).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np

from fabricctl.fabric.tree import TaskMap
from fabricctl.geometry import Box, Solid

_H = 1e-6  # step of the normal's central difference (m)


def coal_geometry(shape: Box | Solid) -> tuple[Any, coal.Transform3s]:
    """The coal collision geometry of a box or solid and its placement."""
    if isinstance(shape, Box):
        geom = coal.Box(*np.asarray(shape.size, dtype=float))
    elif shape.kind == "sphere":
        geom = coal.Sphere(shape.radius)
    elif shape.kind == "cylinder":
        geom = coal.Cylinder(shape.radius, shape.length)
    elif shape.kind == "capsule":
        geom = coal.Capsule(shape.radius, shape.length)
    elif shape.kind == "mesh":
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(shape.faces), len(shape.vertices))
        bvh.addVertices(np.asarray(shape.vertices, dtype=float))
        bvh.addTriangles(np.asarray(shape.faces, dtype=np.int64))
        bvh.endModel()
        if shape.convex:
            bvh.buildConvexHull(True, "Qt")
            geom = bvh.convex
        else:
            geom = bvh
    else:
        raise ValueError(f"unknown shape kind {shape.kind!r}")
    T = coal.Transform3s()
    T.setTranslation(np.asarray(shape.center, dtype=float))
    T.setRotation(shape.rotation())
    return geom, T


@dataclass
class SpheresToShapes(TaskMap):
    kinematics: Any
    frames: list[str]
    radii: np.ndarray
    shapes: list[Box | Solid]
    margin: float = 0.0
    _coal: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        self.dim = len(self.frames) * len(self.shapes)
        self._ids = [self.kinematics.frame_id(f) for f in self.frames]
        self._coal = [coal_geometry(s) for s in self.shapes]
        self._spheres = [coal.Sphere(float(r)) for r in self.radii]
        self._T = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()

    def _pair(self, geom, T, sphere, p: np.ndarray) -> tuple[float, np.ndarray]:
        self._T.setTranslation(p)
        res = self._res
        res.clear()
        d = coal.distance(geom, T, sphere, self._T, self._req, res)
        return d, np.array(res.normal)

    def pairs(self, P: np.ndarray, V: np.ndarray, C: np.ndarray):
        """``(y, ẏ, J̇q̇, n)`` of every pair for sphere centres ``P``, velocities ``V`` and curvature terms ``C``
        (each ``(K, 3)``): ``y, ẏ, J̇q̇`` as ``(S, K)``, the normals ``(3, S, K)`` (the layout of ``_BoxBlock``)."""
        S, K = len(self._coal), len(self._spheres)
        y = np.empty((S, K))
        n = np.empty((3, S, K))
        curv = np.zeros((S, K))
        speed = np.sqrt((V * V).sum(axis=1))
        for s, (geom, T) in enumerate(self._coal):
            for k, sphere in enumerate(self._spheres):
                p = P[k]
                d, nk = self._pair(geom, T, sphere, p)
                y[s, k] = d
                n[:, s, k] = nk
                if speed[k] > 0.0:
                    step = (_H / speed[k]) * V[k]
                    dn = self._pair(geom, T, sphere, p + step)[1] - self._pair(geom, T, sphere, p - step)[1]
                    curv[s, k] = float(dn @ V[k]) * speed[k] / (2.0 * _H)
        y -= self.margin
        xd = np.einsum("isk,ki->sk", n, V)
        Jd = np.einsum("isk,ki->sk", n, C) + curv
        return y, xd, Jd, n

    def __call__(self, q, qd):
        pts = [self.kinematics.point(i) for i in self._ids]
        P = np.array([p[0] for p in pts])
        Jp = np.array([p[1] for p in pts])  # (K, 3, n)
        C = np.array([p[2] for p in pts])
        y, _, Jd, n = self.pairs(P, Jp @ qd, C)
        J = np.einsum("isk,kin->ksn", n, Jp).reshape(self.dim, -1)
        return y.T.reshape(-1), J, Jd.T.reshape(-1)
