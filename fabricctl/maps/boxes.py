"""Distances of many robot collision spheres to many boxes, as one map ``q → y ∈ R^{K·B}`` (Sec. IX-A3).

For sphere ``k`` (centre ``p_k(q)``, radius ``r_k``) and box ``b`` (centre ``c_b``, rotation ``R_b``, half
extents ``h_b``): ``u = R_bᵀ(p − c_b)``, the closest box point ``w = clip(u, −h, h)``,
``y = ‖u − w‖ − r_k − margin``. With ``n = R_b (u − w)/‖u − w‖``: ``J = nᵀ J_p`` (the distance gradient of a
convex set is exact), and ``J̇q̇ = nᵀ J̇_p q̇ + (ṗ_uᵀ (I − n nᵀ) m∘ṗ_u)/‖u − w‖`` where ``m`` marks the clamped
coordinates (the closest point slides along the free ones). All pairs are evaluated as arrays.

A box moving at ``v_b`` with acceleration ``a_b`` (it translates) makes the map time-varying: ``∂y/∂t = −nᵀv_b``
and the curvature term is the static one of the relative motion, ``ṗ → ṗ − v_b``, ``J̇_p q̇ → J̇_p q̇ − a_b``
(``fabric/inputs.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fabricctl.fabric.tree import TaskMap


@dataclass
class SpheresToBoxes(TaskMap):
    kinematics: Any
    frames: list[str]
    radii: np.ndarray
    centers: np.ndarray  # (B, 3)
    rotations: np.ndarray  # (B, 3, 3)
    half: np.ndarray  # (B, 3)
    margin: float = 0.0
    plan_role = "boxes"

    def __post_init__(self):
        self.dim = len(self.frames) * len(self.centers)
        self._ids = [self.kinematics.frame_id(f) for f in self.frames]
        self.centers = np.array(self.centers, dtype=float)
        self.rotations = np.array(self.rotations, dtype=float)
        self.velocities = np.zeros_like(self.centers)
        self.accelerations = np.zeros_like(self.centers)
        self._rate = None

    def place_box(self, b: int):
        """A writer ``(centre, rotation, velocity, acceleration)`` of box ``b``'s pose and motion (in place: the
        plan's kernel reads these arrays)."""

        def place(center: np.ndarray, rotation: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> None:
            self.centers[b] = center
            self.rotations[b] = rotation
            self.velocities[b] = velocity
            self.accelerations[b] = acceleration

        return place

    def time_rate(self) -> np.ndarray | None:
        return self._rate

    def __call__(self, q, qd):
        pts = [self.kinematics.point(i) for i in self._ids]
        P = np.array([p[0] for p in pts])  # (K, 3)
        Jp = np.array([p[1] for p in pts])  # (K, 3, n)
        Cp = np.array([p[2] for p in pts])  # (K, 3)
        V = Jp @ qd  # (K, 3)
        R = self.rotations
        u = np.einsum("kbi,bij->kbj", P[:, None, :] - self.centers[None], R)  # R_bᵀ (p − c)
        w = np.clip(u, -self.half[None], self.half[None])
        d = u - w
        dist = np.maximum(np.linalg.norm(d, axis=2), 1e-12)  # (K, B)
        n_loc = d / dist[..., None]
        n = np.einsum("bij,kbj->kbi", R, n_loc)  # world normals (K, B, 3)
        y = (dist - self.radii[:, None] - self.margin).reshape(-1)
        J = np.einsum("kbi,kin->kbn", n, Jp).reshape(self.dim, -1)
        Vr = V[:, None, :] - self.velocities[None]
        self._speeds = np.sqrt((Vr * Vr).sum(axis=2)).reshape(-1)
        v_loc = np.einsum("kbi,bij->kbj", Vr, R)  # the relative velocity in the box's frame
        clamped = (np.abs(u) >= self.half[None]).astype(float)
        mv = clamped * v_loc
        curv = (
            np.einsum("kbi,kbi->kb", v_loc, mv)
            - np.einsum("kbi,kbi->kb", n_loc, v_loc) * np.einsum("kbi,kbi->kb", n_loc, mv)
        ) / dist
        self._rate = -np.einsum("kbi,bi->kb", n, self.velocities).reshape(-1)
        Jdqd = (np.einsum("kbi,kbi->kb", n, Cp[:, None, :] - self.accelerations[None]) + curv).reshape(-1)
        return y, J, Jdqd
