"""Cubby shelves (paper Sec. IX): sets of 0.3 m cubbies built from box walls, named cubbies with a target
point at each centre, and the maps of an end-effector position relative to a cubby.

A set's frame has its origin at the centre of the opening, ``x`` along the outward normal ``n`` (towards the
robot) and ``z`` up; cubbies extend to ``−size`` along ``x``. Columns are named left→right and rows top→bottom
as seen by a robot facing the opening.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabricctl.geometry import Box

_COLS = {
    1: [""],
    2: ["left", "right"],
    3: ["left", "middle", "right"],
    4: ["left", "inner_left", "inner_right", "right"],
}


@dataclass(frozen=True)
class Cubby:
    name: str
    center: np.ndarray  # centre of the cubby volume
    front: np.ndarray  # centre of the opening, on the front plane
    normal: np.ndarray  # unit outward normal of the opening
    size: float
    depth: float  # depth of the target point behind the front plane

    @property
    def target(self) -> np.ndarray:
        """The target point: on the centre line, ``depth`` behind the opening."""
        return self.front - self.depth * self.normal

    def waypoint(self, ahead: float) -> np.ndarray:
        return self.front + ahead * self.normal

    def front_distance(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """``y₁ = (x − x_f)·n``: signed distance to the front plane (negative inside), and its gradient."""
        return float((x - self.front) @ self.normal), self.normal

    def axis_distance(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """``y₂ = ‖x − x_c‖``, ``x_c`` the closest point on the centre line through the opening along ``n``."""
        d = x - self.front
        r = d - (d @ self.normal) * self.normal
        y = float(np.sqrt(r @ r))
        return y, (r / y if y > 1e-12 else np.zeros(3))


@dataclass(frozen=True)
class CubbySet:
    name: str
    rows: int
    cols: int
    opening: np.ndarray
    yaw: float  # yaw of the outward normal
    row_names: tuple[str, ...]
    size: float
    wall: float
    depth: float
    posts: bool = False
    """Two vertical posts (4 cm square) from the floor to the set's top, 3 cm in front of the opening, 2 cm
    outside the sides."""

    def frame(self) -> np.ndarray:
        n = np.array([np.cos(self.yaw), np.sin(self.yaw), 0.0])
        z = np.array([0.0, 0.0, 1.0])
        return np.stack([n, np.cross(z, n), z], axis=1)  # columns: x (normal), y (robot's right), z

    def cubbies(self) -> list[Cubby]:
        R, s = self.frame(), self.size
        out = []
        for i, row in enumerate(self.row_names):
            z = (self.rows - 1) / 2 * s - i * s
            for j, col in enumerate(_COLS[self.cols]):
                y = -(self.cols - 1) / 2 * s + j * s
                front = self.opening + R @ np.array([0.0, y, z])
                name = "_".join(p for p in (self.name, row, col) if p)
                out.append(Cubby(name, front - s / 2 * R[:, 0], front, R[:, 0].copy(), s, self.depth))
        return out

    def walls(self) -> list[Box]:
        R, s, t = self.frame(), self.size, self.wall
        W, H = self.cols * s, self.rows * s
        local = [(np.array([-s - t / 2, 0, 0]), np.array([t, W + 2 * t, H + 2 * t]), "back")]
        local += [
            (np.array([-s / 2, 0, -H / 2 + i * s]), np.array([s, W + 2 * t, t]), f"shelf{i}")
            for i in range(self.rows + 1)
        ]
        local += [
            (np.array([-s / 2, -W / 2 + j * s, 0]), np.array([s, t, H + 2 * t]), f"side{j}")
            for j in range(self.cols + 1)
        ]
        if self.posts:
            top = float(self.opening[2]) + H / 2 + t
            for side, sign in (("left", -1.0), ("right", 1.0)):
                c = np.array([0.03, sign * (W / 2 + t + 0.04), top / 2 - float(self.opening[2])])
                local.append((c, np.array([0.04, 0.04, top]), f"post_{side}"))
        return [Box(self.opening + R @ c, size, self.yaw, f"{self.name}_{tag}") for c, size, tag in local]
