"""Position of a robot frame, from one shared kinematics pass per step (Pinocchio)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from fabricctl.fabric.tree import TaskMap


@dataclass
class FramePoint(TaskMap):
    """``x = p_frame(q)`` with ``J`` the frame's linear Jacobian and ``J̇q̇`` its classical acceleration at
    ``q̈ = 0``; reads the kinematics updated by the tree's ``prepare`` step."""

    kinematics: Any
    frame: str
    dim: int = 3

    def __call__(self, q, qd):
        return self.kinematics.point(self.frame)
