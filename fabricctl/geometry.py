"""Scene primitives shared by task maps, the compiler and the MuJoCo builder."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Circle:
    """A circle (planar scenes) or sphere obstacle."""

    center: np.ndarray
    radius: float
    name: str = ""


@dataclass(frozen=True)
class Box:
    """A box with full extents ``size``, rotated by ``yaw`` about z, or by the unit quaternion ``quat``
    (``wxyz``) when given."""

    center: np.ndarray
    size: np.ndarray
    yaw: float = 0.0
    name: str = ""
    quat: tuple[float, float, float, float] | None = None
    moving: bool = False
    """Declared with a ``motion`` (its barriers are those of a moving obstacle, ``terms/collision.py``)."""

    def rotation(self) -> np.ndarray:
        if self.quat is not None:
            return quat_matrix(self.quat)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def quaternion(self) -> tuple[float, float, float, float]:
        """The orientation as a unit quaternion ``wxyz``."""
        if self.quat is not None:
            return self.quat
        return (float(np.cos(self.yaw / 2)), 0.0, 0.0, float(np.sin(self.yaw / 2)))


@dataclass(frozen=True, eq=False)
class Solid:
    """A ``sphere``, ``cylinder``, ``capsule`` (axis: local z, ``length`` the cylinder's height / the capsule's
    segment) or ``mesh`` (``vertices`` in the local frame, already scaled, triangles ``faces``; ``convex``: treat
    it as its convex hull) at ``center`` rotated by the unit quaternion ``quat`` (``wxyz``)."""

    kind: str
    center: np.ndarray
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    convex: bool = False
    name: str = ""
    moving: bool = False
    """Declared with a ``motion`` (its barriers are those of a moving obstacle, ``terms/collision.py``)."""

    def rotation(self) -> np.ndarray:
        return quat_matrix(self.quat)


def quat_matrix(q) -> np.ndarray:
    """Rotation matrix of the quaternion ``q = (w, x, y, z)`` (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_angle_deg(R_goal: np.ndarray, R: np.ndarray) -> float:
    """The angle (deg) of the rotation ``R_goalᵀ R`` taking orientation ``R_goal`` to ``R``."""
    c = (np.trace(R_goal.T @ R) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def rpy_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """The quaternion ``wxyz`` of ``R = R_z(yaw) R_y(pitch) R_x(roll)`` (URDF's convention)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (
        float(cr * cp * cy + sr * sp * sy),
        float(sr * cp * cy - cr * sp * sy),
        float(cr * sp * cy + sr * cp * sy),
        float(cr * cp * sy - sr * sp * cy),
    )


def load_mesh(path, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(V, 3)`` (scaled) and triangles ``(T, 3)`` of an STL or OBJ file (coal's loader: coincident
    vertices of one object or solid are one vertex, objects of an OBJ file stay apart)."""
    import coal

    m = coal.MeshLoader().load(str(path), np.full(3, float(scale)))
    if m.num_tris == 0:
        raise ValueError(f"{path}: no triangles")
    tri = m.tri_indices
    F = np.array([[t[0], t[1], t[2]] for t in (tri(i) for i in range(m.num_tris))], dtype=np.int64)
    return np.asarray(m.vertices(), dtype=float), F
