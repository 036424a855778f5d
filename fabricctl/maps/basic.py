"""Maps on Euclidean coordinates: offsets, 1-D coordinate limits and distances to spheres/circles."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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

    def place(self, limit: float) -> None:
        """Move the limit (a runtime input, e.g. a target that follows the goal)."""
        self.limit = float(limit)

    def __call__(self, y, yd):
        self._speeds = np.array([float(np.sqrt(yd @ yd))])
        J = np.zeros((1, self.n))
        J[0, self.index] = self.sign
        return np.array([self.sign * (y[self.index] - self.limit)]), J, np.zeros(1)


@dataclass
class SphereDistance(TaskMap):
    """Normalised distance to a circle/sphere ``x = ‖y − c‖/r − 1`` (App. A, Sec. VIII).

    ``J = nᵀ/r`` with ``n = (y − c)/‖y − c‖`` and ``J̇ẏ = (‖ẏ‖² − (n·ẏ)²)/(r ‖y − c‖)``; a sphere moving at
    ``v`` with ``a``: ``∂x/∂t = −n·v/r`` and the curvature term of the relative motion, ``ẏ → ẏ − v``, minus ``n·a/r``.
    """

    center: np.ndarray
    radius: float
    dim: int = 1
    plan_role = "sphere_distance"

    def __post_init__(self):
        self.center = np.array(self.center, dtype=float)
        self.velocity = np.zeros_like(self.center)
        self.acceleration = np.zeros_like(self.center)
        self._rate = np.zeros(1)

    def place(self, center: np.ndarray, rotation: np.ndarray | None = None, velocity: np.ndarray | None = None,
              acceleration: np.ndarray | None = None) -> None:  # fmt: skip
        """Move the sphere's centre (and set its velocity and acceleration; ``None``: zero), in place."""
        self.center[:] = center
        self.velocity[:] = 0.0 if velocity is None else velocity
        self.acceleration[:] = 0.0 if acceleration is None else acceleration

    def time_rate(self) -> np.ndarray | None:
        return self._rate

    def __call__(self, y, yd):
        d = y - self.center
        dist = float(np.sqrt(d @ d))
        n = d / dist
        rel = yd - self.velocity
        ndot = float(n @ rel)
        self._rate = np.array([-float(n @ self.velocity) / self.radius])
        self._speeds = np.array([float(np.sqrt(rel @ rel)) / self.radius])
        return (
            np.array([dist / self.radius - 1.0]),
            (n / self.radius)[None, :],
            np.array([(rel @ rel - ndot * ndot) / (self.radius * dist) - float(n @ self.acceleration) / self.radius]),
        )
