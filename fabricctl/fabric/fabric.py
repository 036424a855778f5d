"""A compiled forced geometric fabric: a transform tree, an execution law and the objective's space."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np

from fabricctl.fabric.execution import ExecutionLaw
from fabricctl.fabric.inputs import Inputs
from fabricctl.fabric.tree import TransformTree

if TYPE_CHECKING:
    from fabricctl.fabric.plan import Plan


@dataclass
class Fabric:
    """``q̈ = law(channels(q, q̇), q̇, ‖x_goal‖)`` where ``x_goal`` is the state of the objective's space.

    With a ``plan`` (``compile_fabric(..., fast=True)``) :meth:`accel` runs the flat evaluation plan; the
    tree stays the model and the reference (:meth:`reference_accel`). The goal and the obstacles' poses are
    runtime inputs (:meth:`set_goal`, :meth:`set_obstacle_pose`): both paths read them at the next evaluation."""

    tree: TransformTree
    law: ExecutionLaw
    goal_space: str
    plan: Plan | None = None
    inputs: Inputs = field(default_factory=lambda: Inputs(np.zeros(0)))
    start_notes: list[str] = field(default_factory=list)
    """What the terms noted at the last :meth:`begin` (a planned path's size and planning time)."""

    def set_goal(self, position: np.ndarray, rotation: np.ndarray | None = None) -> None:
        """Move the goal to ``position`` (of the goal frame), with ``rotation`` (its axes as columns; ``None``
        keeps the current one) for a fabric compiled with a pose goal. Afterwards the fabric equals one
        compiled with that goal (the terms of a cubby behaviour keep their target cubby)."""
        self.inputs.set_goal(position, rotation)
        if self.plan is not None:
            self.plan.refresh_goal()

    def begin(self, q0: np.ndarray) -> list[str]:
        """A run starts from ``q₀``: the terms that prepare something from the start do so (``Inputs.on_start``);
        their notes (also kept in :attr:`start_notes`)."""
        notes = [writer(np.array(q0, dtype=float)) for writer in self.inputs.start_writers]
        self.start_notes = [n for n in notes if n]
        return self.start_notes

    def set_obstacle_pose(
        self,
        index: int,
        center: np.ndarray,
        rotation: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Move obstacle ``index`` — of the boxes, then the other solids, then the circles, in the order
        ``compile_fabric`` received them — to ``center`` with ``rotation`` (``None``: unchanged), its centre
        moving at ``velocity`` with ``acceleration`` (``None``: zero). The barriers then see the relative
        motion, ``ẏ = J q̇ + ∂d/∂t`` (``fabric/inputs.py``)."""
        self.inputs.set_pose(index, center, rotation, velocity, acceleration)
        if self.plan is not None:
            self.plan.refresh_world()

    def place_obstacle(self, index: int, center: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> None:
        """Write a predicted pose of obstacle ``index`` (its rotation kept) without counting it as an update of
        the world (:attr:`Inputs.version`): the rated-limit clock's look-ahead."""
        self.inputs.place(index, center, self.inputs.rotations[index], velocity, acceleration)
        if self.plan is not None:
            self.plan.refresh_world()

    def obstacle_pose(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """The current ``(centre, rotation)`` of obstacle ``index``."""
        return self.inputs.centers[index].copy(), self.inputs.rotations[index].copy()

    def accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        if self.plan is not None:
            return self.plan.accel(q, qd)
        return self.reference_accel(q, qd)

    def reference_accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``q̈`` by the transform tree's forward and backward passes."""
        ch = self.tree.evaluate(q, qd)
        return self.law.accel(ch, qd, float(np.linalg.norm(cast(np.ndarray, self.tree.node(self.goal_space).x))))

    def goal_distance(self) -> float:
        """``‖x‖`` of the objective's space at the last evaluation."""
        if self.plan is not None:
            return self.plan.goal_distance()
        return float(np.linalg.norm(cast(np.ndarray, self.tree.node(self.goal_space).x)))
