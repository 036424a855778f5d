"""A compiled forced geometric fabric: a transform tree, an execution law and the objective's space."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fabricctl.fabric.execution import ExecutionLaw
from fabricctl.fabric.tree import TransformTree

if TYPE_CHECKING:
    from fabricctl.fabric.plan import Plan


@dataclass
class Fabric:
    """``q̈ = law(channels(q, q̇), q̇, ‖x_goal‖)`` where ``x_goal`` is the state of the objective's space.

    With a ``plan`` (``compile_fabric(..., fast=True)``) :meth:`accel` runs the flat evaluation plan; the
    tree stays the model and the reference (:meth:`reference_accel`)."""

    tree: TransformTree
    law: ExecutionLaw
    goal_space: str
    plan: Plan | None = None

    def accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        if self.plan is not None:
            return self.plan.accel(q, qd)
        return self.reference_accel(q, qd)

    def reference_accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``q̈`` by the transform tree's forward and backward passes."""
        ch = self.tree.evaluate(q, qd)
        return self.law.accel(ch, qd, float(np.linalg.norm(self.tree.node(self.goal_space).x)))

    def goal_distance(self) -> float:
        """``‖x‖`` of the objective's space at the last evaluation."""
        if self.plan is not None:
            return self.plan.goal_distance()
        return float(np.linalg.norm(self.tree.node(self.goal_space).x))
