"""Distances between pairs of the robot's own collision spheres, as one map ``q → y ∈ R^P`` (self-collision).

For pair ``(a, b)`` with centres ``p_a(q), p_b(q)`` and radii ``r_a, r_b``: ``d = p_a − p_b``,
``y = ‖d‖ − r_a − r_b − margin``. With ``n̂ = d/‖d‖`` and ``ḋ = v_a − v_b``: ``J = n̂ᵀ(J_a − J_b)`` and, since
``ÿ = n̂ᵀd̈ + ṅ̂ᵀḋ`` with ``ṅ̂ = (I − n̂n̂ᵀ)ḋ/‖d‖``,
``J̇q̇ = n̂ᵀ(C_a − C_b) + (‖ḋ‖² − (n̂ᵀḋ)²)/‖d‖`` (``C = J̇q̇`` of a sphere centre). All pairs are evaluated as arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fabricctl.fabric.tree import TaskMap


@dataclass
class SpherePairs(TaskMap):
    kinematics: Any
    frames: list[str]  # the spheres the pairs use, each once
    radii: np.ndarray  # (K,) of ``frames``
    ia: np.ndarray  # (P,) index into ``frames`` of each pair's first sphere
    ib: np.ndarray  # (P,) ... and of its second
    margin: float = 0.0
    plan_role = "sphere_pairs"

    def __post_init__(self):
        self.ia = np.asarray(self.ia, dtype=np.int64)
        self.ib = np.asarray(self.ib, dtype=np.int64)
        self.dim = len(self.ia)
        self.offset = np.asarray(self.radii, dtype=float)[self.ia] + np.asarray(self.radii, dtype=float)[self.ib]
        self.offset = self.offset + self.margin
        self._ids = [self.kinematics.frame_id(f) for f in self.frames]

    @classmethod
    def of(cls, kinematics: Any, radii: dict[str, float], pairs: list[tuple[str, str]], margin: float) -> SpherePairs:
        """The map of ``pairs`` (sphere names) with the spheres' ``radii`` by name."""
        frames: list[str] = []
        for a, b in pairs:
            for nm in (a, b):
                if nm not in frames:
                    frames.append(nm)
        ia = [frames.index(a) for a, _ in pairs]
        ib = [frames.index(b) for _, b in pairs]
        return cls(kinematics, frames, np.array([radii[f] for f in frames], dtype=float), ia, ib, margin)

    def __call__(self, q, qd):
        pts = [self.kinematics.point(i) for i in self._ids]
        P = np.array([p[0] for p in pts])  # (K, 3)
        Jp = np.array([p[1] for p in pts])  # (K, 3, n)
        Cp = np.array([p[2] for p in pts])  # (K, 3)
        V = Jp @ qd
        d = P[self.ia] - P[self.ib]  # (P, 3)
        dist = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
        n = d / dist[:, None]
        dd = V[self.ia] - V[self.ib]
        self._speeds = np.sqrt(np.einsum("pi,pi->p", dd, dd))
        nd = np.einsum("pi,pi->p", n, dd)
        y = dist - self.offset
        J = np.einsum("pi,pin->pn", n, Jp[self.ia] - Jp[self.ib])
        Jdqd = np.einsum("pi,pi->p", n, Cp[self.ia] - Cp[self.ib]) + (np.einsum("pi,pi->p", dd, dd) - nd * nd) / dist
        return y, J, Jdqd
