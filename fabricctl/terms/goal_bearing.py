"""Bearing guidance (layer 1): turn the base joint toward the goal's side of the robot, around the front.

``x = q_j − θ*`` on joint ``j`` (a joint revolving about its own z axis at the base: the Panda's joint 1), with
``θ* = atan2(g_y, g_x) + offset`` the bearing of the goal ``g`` in that joint's frame at ``q = 0``, kept
``margin`` inside the joint's limits; metric ``λ`` (constant), potential a dead band (``shapes.Deadband``):
``ψ' ≈ ±k`` where ``|x| > w``, ``|ψ'| < k e^{−α(w − |x|)}`` within ``w``. A forcing term: the objective pulls
the tool along a straight line, and for a goal on the far side of the robot that line runs through or over the
robot's own column, where the joint limits and the self-collision barrier hold the arm (issue 21: left↔right
crossings under moved bases stalled with the arm leaning over its own head, joints 2 and 6 at their limits);
this pull turns the base joint around the front first. Within ``w`` of the bearing (``w`` wider than the
arm's offset between the bearing of a goal and the base joint's angle in the goal's configurations) it is flat,
so the rest points the objective has there stay where they are. (A geometry term on this 1-D space would only
bend the base joint's own motion, ``ẍ = −ẋ² ψ'``, and the stalled crossings barely turn it.) ``θ*`` is a
runtime input: it follows the goal (``Fabric.set_goal``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from pydantic import Field

from fabricctl.maps.basic import CoordinateLimit
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import Deadband, Level


class GoalBearingParams(Params):
    joint: int = Field(0, ge=0, description="index of the base joint (revolving about its own z axis)")
    lam: float = Field(1.0, gt=0, le=1000, description="metric gain λ")
    k: float = Field(10.0, gt=0, le=10000, description="pull beyond the dead band (rad/s² at unit metric)")
    alpha: float = Field(10.0, gt=0, le=1000, description="sharpness of the dead band's edges (1/rad)")
    width: float = Field(1.0, ge=0, le=3.15, description="half-width w of the dead band around the bearing (rad)")
    offset: float = Field(0.0, ge=-3.15, le=3.15, description="added to the goal's bearing (rad)")
    margin: float = Field(0.2, ge=0, le=1, description="θ* kept this far inside the joint's limits (rad)")


@register
class GoalBearing(TermType):
    name = "goal_bearing"
    Params = GoalBearingParams
    role = "forcing"

    def place(self, p, ctx, term, layer, role, form):
        if p.joint >= ctx.nq:
            raise ValueError(f"joint {p.joint} out of range: the system has {ctx.nq} joints")
        bearing = _bearing_of(ctx.kinematics().model, p.joint)
        lower, upper = ctx.joint_limits()
        lo, hi = lower[p.joint] + p.margin, upper[p.joint] - p.margin

        def target(goal: np.ndarray) -> float:
            return float(min(max(bearing(goal) + p.offset, lo), hi))  # np.clip's value, without its overhead

        coordinate = CoordinateLimit(p.joint, target(ctx.goal()), 1.0, ctx.nq)
        ctx.on_goal(lambda goal, R: coordinate.place(target(goal)), coordinate)
        space = ctx.add_space(f"bearing/{term}", "root", coordinate)
        return [Placement(space, FabricTerm(term, layer, Level(p.lam), Deadband(p.k, p.alpha, p.width), role, form))]


def _bearing_of(model: pin.Model, joint: int):
    """``g ↦ atan2(g'_y, g'_x)`` with ``g' = R_jᵀ (g − p_j)``, the goal in joint ``joint``'s frame at ``q = 0``."""
    jid = next(i for i in range(1, model.njoints) if model.idx_qs[i] == joint)
    if model.joints[jid].shortname() != "JointModelRZ":
        raise ValueError(f"goal_bearing needs a joint revolving about its z axis; joint {joint} is "
                         f"{model.joints[jid].shortname()}")
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    placement = data.oMi[jid]
    p, R = placement.translation.copy(), placement.rotation.copy()

    def bearing(goal: np.ndarray) -> float:
        g = R.T @ (np.asarray(goal, dtype=float) - p)
        return float(np.arctan2(g[1], g[0]))

    return bearing
