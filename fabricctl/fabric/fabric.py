"""A compiled forced geometric fabric: a transform tree, an execution law and the objective's space."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabricctl.fabric.execution import ExecutionLaw
from fabricctl.fabric.tree import TransformTree


@dataclass
class Fabric:
    """``q̈ = law(channels(q, q̇), q̇, ‖x_goal‖)`` where ``x_goal`` is the state of the objective's space."""

    tree: TransformTree
    law: ExecutionLaw
    goal_space: str

    def accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        ch = self.tree.evaluate(q, qd)
        return self.law.accel(ch, qd, self.goal_distance())

    def goal_distance(self) -> float:
        """``‖x‖`` of the objective's space at the last forward pass."""
        return float(np.linalg.norm(self.tree.node(self.goal_space).x))
