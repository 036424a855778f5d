"""Distances of robot collision spheres to obstacles of any shape, as one map ``q → y ∈ R^{K·S}``: spheres,
capsules and cylinders by their exact compiled distances (``maps/primitives.py``), meshes (and boxes given as
shapes) through coal.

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
from fabricctl.maps import primitives

_H = 1e-6  # step of the normal's central difference (m)


def coal_geometry(shape: Box | Solid) -> tuple[Any, coal.Transform3s]:
    """The coal collision geometry of a box or solid (in its own frame) and its placement."""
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


def _triangles(shape: Box | Solid, center: np.ndarray, R: np.ndarray) -> np.ndarray | None:
    """The world-frame triangles ``(T, 3, 3)`` of a non-convex mesh (coal's BVH) placed at ``(center, R)``,
    else ``None``."""
    if not isinstance(shape, Solid) or shape.kind != "mesh" or shape.convex:
        return None
    V = np.asarray(shape.vertices, dtype=float) @ R.T + center
    return V[np.asarray(shape.faces)]


def _bounding_ball(shape: Box | Solid) -> tuple[np.ndarray, float]:
    """A ball ``(centre in the shape's frame, radius)`` holding a box or a mesh (slack added)."""
    if isinstance(shape, Box):
        return np.zeros(3), 0.5 * float(np.linalg.norm(shape.size)) + primitives.SLACK
    V = np.asarray(shape.vertices, dtype=float)
    c = 0.5 * (V.min(axis=0) + V.max(axis=0))
    return c, float(np.sqrt(((V - c) ** 2).sum(axis=1)).max()) + primitives.SLACK


@dataclass
class SpheresToShapes(TaskMap):
    """Collision spheres ``frames`` (radii ``radii``) × obstacles ``shapes``, ``y = δ − r_k − margin``; the
    obstacles' poses and translational motion are parameters (:meth:`set_pose`): a shape moving at ``v`` with
    ``a`` gives ``∂y/∂t = −nᵀv`` and the curvature term of the relative motion (``fabric/inputs.py``)."""

    kinematics: Any
    frames: list[str]
    radii: np.ndarray
    shapes: list[Box | Solid]
    margin: float = 0.0
    _coal: list = field(default_factory=list, repr=False)
    plan_role = "shapes"

    def __post_init__(self):
        self.dim = len(self.frames) * len(self.shapes)
        self._ids = [self.kinematics.frame_id(f) for f in self.frames]
        self.off = np.asarray(self.radii, dtype=float) + self.margin
        S = len(self.shapes)
        self.centers = np.array([np.asarray(s.center, dtype=float) for s in self.shapes]).reshape(S, 3)
        self.rotations = np.array([s.rotation() for s in self.shapes]).reshape(S, 3, 3)
        self.velocities, self.accelerations = np.zeros((S, 3)), np.zeros((S, 3))
        self._rate = np.zeros(self.dim)
        # primitives: compiled exact distances (maps/primitives.py); the rest through coal
        self.prim = [i for i, s in enumerate(self.shapes) if primitives.is_primitive(s)]
        self.other = [i for i, s in enumerate(self.shapes) if not primitives.is_primitive(s)]
        enc = [primitives.encode(self.shapes[i]) for i in self.prim]
        self.kinds = np.array([e[0] for e in enc], dtype=np.int64)
        self.dims = np.array([e[1:3] for e in enc], dtype=float).reshape(-1, 2)
        self.rho = np.array([e[3] for e in enc], dtype=float)
        self.prim_centers = np.ascontiguousarray(self.centers[self.prim])
        self.prim_rotations = np.ascontiguousarray(self.rotations[self.prim])
        self.prim_velocities = np.zeros((len(self.prim), 3))
        self.prim_accelerations = np.zeros((len(self.prim), 3))
        self._coal = [coal_geometry(self.shapes[i]) for i in self.other]
        balls = [_bounding_ball(self.shapes[i]) for i in self.other]
        self._ball_local = [c for c, _ in balls]
        self.ball_radius = np.array([r for _, r in balls], dtype=float)
        self.ball_centers = np.zeros((len(self.other), 3))
        self._triangles: list = [None] * len(self.other)
        for j in range(len(self.other)):
            self._place_other(j)
        self._spheres = [coal.Sphere(float(r)) for r in self.radii]
        self._T = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        self._I = coal.Transform3s()
        self._one: dict[tuple[int, int], Any] = {}

    def _place_other(self, j: int) -> None:
        i = self.other[j]
        c, R = self.centers[i], self.rotations[i]
        T = self._coal[j][1]
        T.setTranslation(c)
        T.setRotation(R)
        self.ball_centers[j] = c + R @ self._ball_local[j]
        self._triangles[j] = _triangles(self.shapes[i], c, R)

    def set_pose(self, index: int, center: np.ndarray, rotation: np.ndarray, velocity: np.ndarray,
                 acceleration: np.ndarray) -> None:  # fmt: skip
        """Place obstacle ``shapes[index]`` at ``center`` with ``rotation`` (world axes of its frame, columns),
        translating at ``velocity`` with ``acceleration``."""
        self.centers[index] = center
        self.rotations[index] = rotation
        self.velocities[index] = velocity
        self.accelerations[index] = acceleration
        if index in self.prim:
            r = self.prim.index(index)
            self.prim_centers[r] = center
            self.prim_rotations[r] = rotation
            self.prim_velocities[r] = velocity
            self.prim_accelerations[r] = acceleration
        else:
            j = self.other.index(index)
            self._place_other(j)
            self._one = {key: v for key, v in self._one.items() if key[0] != j}

    def _triangle(self, s: int, t: int):
        """Triangle ``t`` of mesh ``other[s]`` as a one-triangle BVH in world coordinates (cached)."""
        key = (s, t)
        if key not in self._one:
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(1, 3)
            bvh.addVertices(self._triangles[s][t])
            bvh.addTriangles(np.array([[0, 1, 2]], dtype=np.int64))
            bvh.endModel()
            self._one[key] = bvh
        return self._one[key]

    def pairs(self, P: np.ndarray, V: np.ndarray, C: np.ndarray, rest: bool = False):
        """``(y, ẏ, J̇q̇, n)`` of every pair for sphere centres ``P``, velocities ``V`` and curvature terms ``C``
        (each ``(K, 3)``): ``y, ẏ, J̇q̇`` as ``(S, K)``, the normals ``(3, S, K)`` (the layout of ``_BoxBlock``).
        With ``rest`` also the curvature term ``c_r`` ``(S, K)`` of the same state with every obstacle at rest
        (``SpheresToMovingShapes``: ``J̇q̇ − c_r`` is the obstacle's share)."""
        S, K = len(self.shapes), len(self._spheres)
        y, xd, Jd, n = np.empty((S, K)), np.empty((S, K)), np.empty((S, K)), np.empty((3, S, K))
        Jr = np.empty((S, K)) if rest else None
        P, V, C = (np.ascontiguousarray(a, dtype=float) for a in (P, V, C))
        if self.prim:
            Sp = len(self.prim)
            yp, xp, jp, np_ = np.empty((Sp, K)), np.empty((Sp, K)), np.empty((Sp, K)), np.empty((3, Sp, K))
            from fabricctl.fabric.kernels import prim_pairs  # numba: the term library loads without it

            shape = (self.kinds, self.prim_centers, self.prim_rotations, self.dims)
            prim_pairs(P, V, C, *shape, self.prim_velocities, self.prim_accelerations, self.off, yp, xp, jp, np_)
            y[self.prim], xd[self.prim], Jd[self.prim], n[:, self.prim] = yp, xp, jp, np_
            if rest:
                zero = np.zeros((Sp, 3))
                prim_pairs(P, V, C, *shape, zero, zero, self.off, yp, xp, jp, np_)
                Jr[self.prim] = jp
        if self.other:
            everything = list(range(len(self.other)))
            out = self.coal_pairs(P, V, C, everything, rest=True) if rest else self.coal_pairs(P, V, C, everything)
            y[self.other], xd[self.other], Jd[self.other], n[:, self.other] = out[:4]
            if rest:
                Jr[self.other] = out[4]
        return (y, xd, Jd, n, Jr) if rest else (y, xd, Jd, n)

    def coal_pairs(self, P: np.ndarray, V: np.ndarray, C: np.ndarray, shapes: list[int], active=None,
                   rest: bool = False):  # fmt: skip
        """:meth:`pairs` through coal for ``other[s]``, ``s`` in ``shapes`` (only the pairs ``active[s, k]`` if
        given; the others get ``y = 1``, ``ẏ = 1``, ``n = 0``, ``J̇q̇ = 0``: receding, for a gated bank exactly
        zero). ``(∂n/∂p)ṗ`` is a central
        difference of coal's normal along ``ṗ`` (steps of ``h = 1e-6 m``; zero on a face, ``(I − n nᵀ)ṗ/‖p − w‖``
        at a vertex); on a BVH mesh it uses the closest triangle alone (the same for ``±h``). With ``rest`` also
        the curvature term of the obstacles at rest (the difference along the robot's own ``ṗ``, ``J̇_p q̇``)."""
        S, K = len(shapes), len(self._spheres)
        y = np.empty((S, K))
        N, Np, Nm = np.empty((S, K, 3)), np.zeros((S, K, 3)), np.zeros((S, K, 3))
        rows = [self.other[s] for s in shapes]
        W = V[None] - self.velocities[rows][:, None]  # relative to each shape
        # the relative motion, then (rest) the robot's own: the same operations with zero obstacle motion
        motions = [W] if not rest else [W, V[None] - np.zeros((S, 1, 3))]
        speeds = [np.sqrt((w * w).sum(axis=2)) for w in motions]  # (S, K)
        steps = [(_H / np.where(sp > 0.0, sp, 1.0))[..., None] * w for sp, w in zip(speeds, motions, strict=True)]
        diffs = [(Np, Nm)] + ([(np.zeros((S, K, 3)), np.zeros((S, K, 3)))] if rest else [])
        T2, req, res, distance = self._T, self._req, self._res, coal.distance
        skipped = []
        for r, s in enumerate(shapes):
            geom, T = self._coal[s]
            P_ = list(P)
            along = [(list(P + st[r]), list(P - st[r]), (sp[r] > 0.0).tolist(), d)
                     for st, sp, d in zip(steps, speeds, diffs, strict=True)]  # fmt: skip
            mesh = self._triangles[s]
            on = None if active is None else active[r].tolist()
            for k, sphere in enumerate(self._spheres):
                if on is not None and not on[k]:
                    skipped.append((r, k))
                    y[r, k] = 1.0 + self.margin
                    N[r, k] = 0.0
                    continue
                T2.setTranslation(P_[k])
                res.clear()
                y[r, k] = distance(geom, T, sphere, T2, req, res)
                N[r, k] = res.normal
                b1 = res.b1
                for Pp, Pm, moving, (Dp, Dm) in along:
                    if not moving[k]:
                        continue
                    g, Tg = (geom, T) if mesh is None else (self._triangle(s, b1), self._I)
                    for Pk, out in ((Pp[k], Dp), (Pm[k], Dm)):
                        T2.setTranslation(Pk)
                        res.clear()
                        distance(g, Tg, sphere, T2, req, res)
                        out[r, k] = res.normal
        y -= self.margin
        n = N.transpose(2, 0, 1)
        xd = np.einsum("isk,ski->sk", n, W)
        A = C[None] - self.accelerations[rows][:, None]
        curv = [np.einsum("ski,ski->sk", Dp - Dm, w) * (sp / (2.0 * _H))
                for (Dp, Dm), w, sp in zip(diffs, motions, speeds, strict=True)]  # fmt: skip
        Jd = np.einsum("isk,ski->sk", n, A) + curv[0]
        for r, k in skipped:
            xd[r, k] = 1.0
        if not rest:
            return y, xd, Jd, n
        Jr = np.einsum("isk,ski->sk", n, C[None] - np.zeros((S, 1, 3))) + curv[1]
        return y, xd, Jd, n, Jr

    def __call__(self, q, qd):
        pts = [self.kinematics.point(i) for i in self._ids]
        P = np.array([p[0] for p in pts])
        Jp = np.array([p[1] for p in pts])  # (K, 3, n)
        C = np.array([p[2] for p in pts])
        V = Jp @ qd
        y, _, Jd, n = self.pairs(P, V, C)
        W = V[None] - self.velocities[:, None]  # (S, K, 3): relative to each shape
        self._speeds = np.sqrt((W * W).sum(axis=2)).T.reshape(-1)
        J = np.einsum("isk,kin->ksn", n, Jp).reshape(self.dim, -1)
        self._rate = -np.einsum("isk,si->ks", n, self.velocities).reshape(-1)
        return y.T.reshape(-1), J, Jd.T.reshape(-1)

    def time_rate(self) -> np.ndarray | None:
        return self._rate


class SpheresToMovingShapes(SpheresToShapes):
    """:class:`SpheresToShapes` of moving obstacles, also splitting the curvature term of the relative motion
    into the robot's share and the obstacle's: ``J̇q̇ = c_r + c_o`` with ``c_r`` the term of the same state with
    the obstacles at rest (HD2 in ``q̇``) and ``c_o`` (:attr:`obstacle_curvature`) the rest (``−nᵀa`` and what
    ``κ(ṗ − v) − κ(ṗ)`` adds: zero at ``v = a = 0``). The flat plan's ``_MovingShapeBlock`` evaluates it with the
    same maths (``pairs(…, rest=True)``: the primitives' ``c_r`` by ``kernels.moving_prim_block``, the coal shapes'
    by :meth:`coal_pairs`) and the term of ``terms/moving_barrier.py`` (its compiled row)."""

    plan_role = "moving_shapes"

    def __call__(self, q, qd):
        pts = [self.kinematics.point(i) for i in self._ids]
        P = np.array([p[0] for p in pts])
        Jp = np.array([p[1] for p in pts])
        C = np.array([p[2] for p in pts])
        y, _, Jd, n, Jr = self.pairs(P, Jp @ qd, C, rest=True)
        J = np.einsum("isk,kin->ksn", n, Jp).reshape(self.dim, -1)
        self._rate = -np.einsum("isk,si->ks", n, self.velocities).reshape(-1)
        self.obstacle_curvature = (Jd - Jr).T.reshape(-1)
        return y.T.reshape(-1), J, Jd.T.reshape(-1)
