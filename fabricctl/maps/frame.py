"""Positions of a robot frame and of points fixed in it, from one shared kinematics pass per step (Pinocchio)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from fabricctl.fabric.tree import TaskMap


@dataclass
class FramePoint(TaskMap):
    """``x = p_frame(q)`` with ``J`` the frame's linear Jacobian and ``J̇q̇`` its classical acceleration at
    ``q̈ = 0``; reads the kinematics updated by the tree's ``prepare`` step."""

    kinematics: Any
    frame: str
    dim: int = 3
    plan_role = "point"

    def point(self) -> tuple[str, tuple[float, float, float]]:
        """``(frame, offset in it)`` of the point, for the plan's frame batch."""
        return self.frame, (0.0, 0.0, 0.0)

    def __call__(self, q, qd):
        return self.kinematics.point(self.frame)


@dataclass
class FrameOffsetPoint(TaskMap):
    """A point fixed in a robot frame, ``x = p_f(q) + R_f(q) o``: with the frame's world Jacobians ``J_v, J_ω``,
    ``r = R_f o`` and ``ω = J_ω q̇``: ``J = J_v − [r]_× J_ω`` and ``J̇q̇ = a_f + α × r + ω × (ω × r)`` (``a_f``, ``α``
    the frame's classical linear and angular accelerations at ``q̈ = 0``); reads the tree's kinematics pass."""

    kinematics: Any
    frame: str
    offset: np.ndarray
    dim: int = 3
    plan_role = "point"

    def __post_init__(self):
        self._id = self.kinematics.frame_id(self.frame)

    def point(self) -> tuple[str, tuple[float, float, float]]:
        """``(frame, offset in it)`` of the point, for the plan's frame batch."""
        return self.frame, (float(self.offset[0]), float(self.offset[1]), float(self.offset[2]))

    def __call__(self, q, qd):
        model, data = self.kinematics.model, self.kinematics.data
        R = data.oMf[self._id].rotation
        r = R @ self.offset
        J6 = pin.getFrameJacobian(model, data, self._id, pin.LOCAL_WORLD_ALIGNED)
        a = pin.getFrameClassicalAcceleration(model, data, self._id, pin.LOCAL_WORLD_ALIGNED)
        Jw = J6[3:]
        w = Jw @ qd
        J = J6[:3] - np.cross(r, Jw, axis=0)
        Jdqd = a.linear + np.cross(a.angular, r) + np.cross(w, np.cross(w, r))
        return data.oMf[self._id].translation + r, J, Jdqd
