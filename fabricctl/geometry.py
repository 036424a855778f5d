"""Scene primitives shared by task maps, the compiler and the MuJoCo builder."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Circle:
    """A circle (planar scenes) or sphere obstacle."""

    center: np.ndarray
    radius: float


@dataclass(frozen=True)
class Box:
    """A box with full extents ``size``, rotated by ``yaw`` about z."""

    center: np.ndarray
    size: np.ndarray
    yaw: float = 0.0
    name: str = ""

    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
