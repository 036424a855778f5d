"""Maps on Euclidean coordinates: offsets, 1-D coordinate limits and distances to spheres/circles."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from fabricctl.fabric.kernels import JIT, accumulate_leaf, pull_sphere
from fabricctl.fabric.tree import TaskMap


@dataclass
class Offset(TaskMap):
    """``x = y − y₀``: ``J = I``, ``J̇ẏ = 0``. ``y₀`` (the map's own array) is a parameter: :meth:`place`."""

    origin: np.ndarray
    plan_role = "offset"

    def __post_init__(self):
        self.origin = np.array(self.origin, dtype=float)
        self.dim = self.origin.shape[0]

    def place(self, origin: np.ndarray) -> None:
        """``y₀ ← origin``, in place (the plan and the goal distance read this array)."""
        self.origin[:] = origin

    def __call__(self, y, yd):
        return y - self.origin, np.eye(self.dim), np.zeros(self.dim)


@dataclass
class CoordinateLimit(TaskMap):
    """Distance of coordinate ``i`` to a limit: ``x = ±(y_i − limit)`` with ``sign = +1`` for a lower limit
    (``x = y_i − y̲``) and ``−1`` for an upper one (``x = ȳ − y_i``). ``J = ±e_iᵀ``, ``J̇ẏ = 0``."""

    index: int
    limit: float
    sign: float
    n: int
    dim: int = 1
    plan_role = "limit"

    def __call__(self, y, yd):
        J = np.zeros((1, self.n))
        J[0, self.index] = self.sign
        return np.array([self.sign * (y[self.index] - self.limit)]), J, np.zeros(1)


@dataclass
class SphereDistance(TaskMap):
    """Normalised distance to a circle/sphere ``x = ‖y − c‖/r − 1`` (App. A, Sec. VIII).

    ``J = nᵀ/r`` with ``n = (y − c)/‖y − c‖`` and ``J̇ẏ = (‖ẏ‖² − (n·ẏ)²)/(r ‖y − c‖)``.
    """

    center: np.ndarray
    radius: float
    dim: int = 1
    plan_role = "sphere_distance"

    def __post_init__(self):
        self.center = np.array(self.center, dtype=float)

    def place(self, center: np.ndarray, rotation: np.ndarray | None = None) -> None:
        """Move the sphere's centre, in place."""
        self.center[:] = center

    def __call__(self, y, yd):
        d = y - self.center
        dist = float(np.sqrt(d @ d))
        n = d / dist
        ndot = float(n @ yd)
        return (
            np.array([dist / self.radius - 1.0]),
            (n / self.radius)[None, :],
            np.array([(yd @ yd - ndot * ndot) / (self.radius * dist)]),
        )


@njit(**JIT)
def sphere_distance_block(x, xd, J, C, k, frame, centers, radii, terms, M, f):
    """Every :class:`SphereDistance` of one base (state ``x, ẋ``; a frame point ``k`` of a batch with ``J``,
    ``C = J̇q̇`` if ``frame``, else the root, ``J = I``) with the 1-D bank ``terms``: per sphere ``y = ‖x − c‖/r − 1``,
    gradient ``n/r``, ``ẏ = n·ẋ/r``, ``J̇q̇ = n·C/r + (‖ẋ‖² − (n·ẋ)²)/(r ‖x − c‖)``, summed in the base and
    pulled back once."""
    d = x.shape[0]
    A = np.zeros((2, d, d))
    H = np.zeros((3, d))
    g = np.zeros(d)
    xx = 0.0
    for i in range(d):
        xx += xd[i] * xd[i]
    for j in range(centers.shape[0]):
        dd = 0.0
        for i in range(d):
            dd += (x[i] - centers[j, i]) ** 2
        dist = math.sqrt(dd)
        r = radii[j]
        nx = 0.0
        nc = 0.0
        for i in range(d):
            ni = (x[i] - centers[j, i]) / dist
            nx += ni * xd[i]
            nc += ni * C[i]
            g[i] = ni / r
        Jd = nc / r + (xx - nx * nx) / (r * dist)
        accumulate_leaf(terms, dist / r - 1.0, nx / r, Jd, g, A, H)
    if frame:
        AJ = np.zeros((3, J.shape[2]))
        pull_sphere(J, k, terms, A, H, AJ, M, f)
        return
    for ch in range(2):
        for a in range(d):
            for b in range(d):
                M[ch, a, b] += A[ch, a, b]
    for c in range(3):
        for a in range(d):
            f[c, a] += H[c, a]
