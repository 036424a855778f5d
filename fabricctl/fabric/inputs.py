"""The runtime inputs of a compiled fabric: the goal and the obstacles' poses.

The goal and the world are parameters the maps and terms read at every evaluation, not constants folded into
the fabric: at compile time each term that reads them registers a writer here (an attractor's origin
``x₀ = p* + R* o``, a posture's goal-region weight, an obstacle's centre and rotation in a distance map), and
an update runs those writers, then lets the flat plan copy the changed parameters into its kernels' arrays
(in place: no new tree, no recompilation).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

GoalWriter = Callable[[np.ndarray, np.ndarray | None], None]
"""``(p*, R*)`` → writes the parameters that depend on the goal (``R*`` ``None`` for a position goal)."""
PoseWriter = Callable[[np.ndarray, np.ndarray], None]
"""``(centre, rotation)`` → writes one obstacle's pose into one map."""


@dataclass
class Inputs:
    """The goal ``(position, rotation)`` and the world's obstacles (index ``i``: the boxes, then the other
    solids, then the circles/spheres, in the order the compiler received them), with their writers."""

    position: np.ndarray
    rotation: np.ndarray | None = None
    centers: list[np.ndarray] = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    goal_writers: list[GoalWriter] = field(default_factory=list)
    pose_writers: dict[int, list[PoseWriter]] = field(default_factory=dict)

    def on_goal(self, writer: GoalWriter) -> None:
        self.goal_writers.append(writer)

    def on_pose(self, index: int, writer: PoseWriter) -> None:
        self.pose_writers.setdefault(index, []).append(writer)

    def add_obstacle(self, center: np.ndarray, rotation: np.ndarray) -> int:
        """Registers an obstacle's pose; returns its index."""
        self.centers.append(np.array(center, dtype=float))
        self.rotations.append(np.array(rotation, dtype=float))
        return len(self.centers) - 1

    def set_goal(self, position: np.ndarray, rotation: np.ndarray | None) -> None:
        p = np.array(position, dtype=float).reshape(-1)
        if p.shape != self.position.shape or not math.isfinite(float(p.sum())):
            raise ValueError(f"goal position must be {self.position.shape[0]} finite values, got {position!r}")
        R = self.rotation
        if rotation is not None:
            if self.rotation is None:
                raise ValueError("this fabric was compiled for a position goal: it has no orientation to set")
            R = _rotation(rotation)
        self.position, self.rotation = p, R
        for w in self.goal_writers:
            w(p, R)

    def set_pose(self, index: int, center: np.ndarray, rotation: np.ndarray | None) -> None:
        if not 0 <= index < len(self.centers):
            raise IndexError(f"obstacle index {index} out of range: the fabric has {len(self.centers)} obstacles")
        c = np.array(center, dtype=float).reshape(-1)
        if c.shape != self.centers[index].shape or not math.isfinite(float(c.sum())):
            raise ValueError(f"obstacle centre must be {self.centers[index].shape[0]} finite values, got {center!r}")
        R = self.rotations[index] if rotation is None else _rotation(rotation)
        self.centers[index], self.rotations[index] = c, R
        for w in self.pose_writers.get(index, []):
            w(c, R)


_EYE = np.eye(3)


def _rotation(R) -> np.ndarray:
    R = np.array(R, dtype=float)
    if R.shape != (3, 3) or not float(np.abs(R.T @ R - _EYE).max()) <= 1e-6:  # NaN fails too
        raise ValueError("a rotation must be a 3×3 orthonormal matrix (the frame's axes as columns)")
    return R
