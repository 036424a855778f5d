"""The runtime inputs of a compiled fabric: the goal and the obstacles' poses.

The goal and the world are parameters the maps and terms read at every evaluation, not constants folded into
the fabric: at compile time each term that reads them registers a writer here (an attractor's origin
``x₀ = p* + R* o``, a posture's goal-region weight, an obstacle's centre and rotation in a distance map), and
an update runs those writers, then lets the flat plan copy the changed parameters into its kernels' arrays
(in place: no new tree, no recompilation). A goal writer names the maps and terms it changes
(:meth:`Inputs.on_goal`): the plan rewrites their rows and no others, so a goal update costs in proportion to what
follows the goal, not to the fabric (``tests/test_inputs.py``: afterwards every kernel array equals a fresh
compile's).

A moving obstacle also has a velocity ``v`` and an acceleration ``a`` (of its centre; it translates, its rotation
is a pose input without a rate): a barrier on the distance ``y = d(φ(q), t)`` is then a time-varying map with
``ẏ = J q̇ + ∂d/∂t`` and ``ÿ = J q̈ + J̇q̇ + 2 ∂J/∂t q̇ + ∂²d/∂t²``. For a translating obstacle ``d(x, t) = d₀(x − c(t))``,
so every term is the static one of the relative motion: ``ẏ = nᵀ(ṗ − v)`` and the map's curvature term
``nᵀ(J̇_p q̇ − a) + κ(ṗ − v)`` (``κ`` the static curvature term of a velocity). :attr:`Inputs.version` counts the
updates, so a plan made before one (the rated-limit clock's look-ahead) knows it is stale.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

GoalWriter = Callable[[np.ndarray, np.ndarray | None], None]
"""``(p*, R*)`` → writes the parameters that depend on the goal (``R*`` ``None`` for a position goal)."""
PoseWriter = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
"""``(centre, rotation, velocity, acceleration)`` → writes one obstacle's pose and motion into one map."""
StartWriter = Callable[[np.ndarray], str | None]
"""``q₀`` → prepares what a term computes once from the start of a run (a planned path); a note for the run."""


@dataclass
class Inputs:
    """The goal ``(position, rotation)`` and the world's obstacles (index ``i``: the boxes, then the other
    solids, then the circles/spheres, in the order the compiler received them), with their writers."""

    position: np.ndarray
    rotation: np.ndarray | None = None
    centers: list[np.ndarray] = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    velocities: list[np.ndarray] = field(default_factory=list)
    accelerations: list[np.ndarray] = field(default_factory=list)
    version: int = 0
    """Incremented by every :meth:`set_goal` and :meth:`set_pose`."""
    goal_writers: list[GoalWriter] = field(default_factory=list)
    goal_changes: list[object] = field(default_factory=list)
    """The maps and terms the goal writers change (their declarations: :meth:`on_goal`)."""
    pose_writers: dict[int, list[PoseWriter]] = field(default_factory=dict)
    start_writers: list[StartWriter] = field(default_factory=list)

    def on_goal(self, writer: GoalWriter, *changes: object) -> None:
        """``writer(p*, R*)`` runs at every goal update; ``changes`` are the maps and terms whose parameters it
        rewrites (an ``Offset``'s origin, a ``CoordinateLimit``'s limit, a term's metric or potential, replaced or
        changed in place). The flat plan re-reads exactly those (``Plan.refresh_goal``), and refuses to compile a
        declared one it would not re-read (``tests/test_inputs.py`` checks nothing else changes)."""
        self.goal_writers.append(writer)
        self.goal_changes.extend(changes)

    def on_pose(self, index: int, writer: PoseWriter) -> None:
        self.pose_writers.setdefault(index, []).append(writer)

    def on_start(self, writer: StartWriter) -> None:
        """``writer(q₀)`` runs when a reference starts from ``q₀`` (``Fabric.begin``)."""
        self.start_writers.append(writer)

    def add_obstacle(self, center: np.ndarray, rotation: np.ndarray) -> int:
        """Registers an obstacle's pose; returns its index."""
        self.centers.append(np.array(center, dtype=float))
        self.rotations.append(np.array(rotation, dtype=float))
        self.velocities.append(np.zeros_like(self.centers[-1]))
        self.accelerations.append(np.zeros_like(self.centers[-1]))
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
        self.version += 1
        for w in self.goal_writers:
            w(p, R)

    def set_pose(self, index: int, center: np.ndarray, rotation: np.ndarray | None,
                 velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:  # fmt: skip
        """Obstacle ``index`` at ``center`` (``rotation``: ``None`` keeps it), moving at ``velocity`` with
        ``acceleration`` (``None``: zero, an obstacle at rest)."""
        if not 0 <= index < len(self.centers):
            raise IndexError(f"obstacle index {index} out of range: the fabric has {len(self.centers)} obstacles")
        c, v, a = (self._vector(index, x, what) for x, what in
                   ((center, "centre"), (velocity, "velocity"), (acceleration, "acceleration")))  # fmt: skip
        R = self.rotations[index] if rotation is None else _rotation(rotation)
        self.version += 1
        self.place(index, c, R, v, a)

    def place(self, index: int, c: np.ndarray, R: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
        """Write a checked pose and motion (:meth:`set_pose`; the look-ahead's predicted poses do not count as an
        update)."""
        self.centers[index], self.rotations[index] = c, R
        self.velocities[index], self.accelerations[index] = v, a
        for w in self.pose_writers.get(index, []):
            w(c, R, v, a)

    def _vector(self, index: int, x, what: str) -> np.ndarray:
        n = self.centers[index].shape[0]
        if x is None:
            return np.zeros(n)
        arr = np.array(x, dtype=float).reshape(-1)
        if arr.shape != (n,) or not math.isfinite(float(arr.sum())):
            raise ValueError(f"obstacle {what} must be {n} finite values, got {x!r}")
        return arr

    def moving(self) -> list[int]:
        """The obstacles with a non-zero velocity or acceleration."""
        return [i for i, (v, a) in enumerate(zip(self.velocities, self.accelerations, strict=True))
                if v.any() or a.any()]  # fmt: skip


_EYE = np.eye(3)


def _rotation(R) -> np.ndarray:
    R = np.array(R, dtype=float)
    if R.shape != (3, 3) or not float(np.abs(R.T @ R - _EYE).max()) <= 1e-6:  # NaN fails too
        raise ValueError("a rotation must be a 3×3 orthonormal matrix (the frame's axes as columns)")
    return R
