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


def _triangles(shape: Box | Solid) -> np.ndarray | None:
    """The world-frame triangles ``(T, 3, 3)`` of a non-convex mesh (coal's BVH), else ``None``."""
    if not isinstance(shape, Solid) or shape.kind != "mesh" or shape.convex:
        return None
    V = np.asarray(shape.vertices, dtype=float) @ shape.rotation().T + np.asarray(shape.center, dtype=float)
    return V[np.asarray(shape.faces)]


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
        self._I = coal.Transform3s()
        self._triangles = [_triangles(s) for s in self.shapes]
        self._one: dict[tuple[int, int], Any] = {}

    def _triangle(self, s: int, t: int):
        """Triangle ``t`` of mesh ``s`` as a one-triangle BVH in world coordinates (cached)."""
        key = (s, t)
        if key not in self._one:
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(1, 3)
            bvh.addVertices(self._triangles[s][t])
            bvh.addTriangles(np.array([[0, 1, 2]], dtype=np.int64))
            bvh.endModel()
            self._one[key] = bvh
        return self._one[key]

    def pairs(self, P: np.ndarray, V: np.ndarray, C: np.ndarray):
        """``(y, ẏ, J̇q̇, n)`` of every pair for sphere centres ``P``, velocities ``V`` and curvature terms ``C``
        (each ``(K, 3)``): ``y, ẏ, J̇q̇`` as ``(S, K)``, the normals ``(3, S, K)`` (the layout of ``_BoxBlock``).
        On a BVH mesh the normal's difference quotient uses the closest triangle alone (the same for ``±h``)."""
        S, K = len(self._coal), len(self._spheres)
        y = np.empty((S, K))
        N, Np, Nm = np.empty((S, K, 3)), np.zeros((S, K, 3)), np.zeros((S, K, 3))
        speed = np.sqrt((V * V).sum(axis=1))
        moving = (speed > 0.0).tolist()
        step = (_H / np.where(speed > 0.0, speed, 1.0))[:, None] * V
        P, Pp, Pm = list(P), list(P + step), list(P - step)
        T2, req, res, distance = self._T, self._req, self._res, coal.distance
        for s, (geom, T) in enumerate(self._coal):
            mesh = self._triangles[s]
            for k, sphere in enumerate(self._spheres):
                T2.setTranslation(P[k])
                res.clear()
                y[s, k] = distance(geom, T, sphere, T2, req, res)
                N[s, k] = res.normal
                if not moving[k]:
                    continue
                g, Tg = (geom, T) if mesh is None else (self._triangle(s, res.b1), self._I)
                for Pk, out in ((Pp[k], Np), (Pm[k], Nm)):
                    T2.setTranslation(Pk)
                    res.clear()
                    distance(g, Tg, sphere, T2, req, res)
                    out[s, k] = res.normal
        y -= self.margin
        n = N.transpose(2, 0, 1)
        xd = np.einsum("isk,ki->sk", n, V)
        curv = np.einsum("ski,ki->sk", Np - Nm, V) * (speed / (2.0 * _H))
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
