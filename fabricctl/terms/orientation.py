"""Orientation attraction for pose goals: points ``o_i = a e_i`` fixed in the goal frame (``i`` in ``axes``) are
each attracted to their goal positions ``p* + R* o_i``, ``x_i = p_f + R_f o_i − (p* + R* o_i)``, with the
attraction's metric (RBF, Eq. 14) and potential (Eq. 15). With the frame's origin attracted to ``p*`` (the
objective), the points' common minimum is the goal pose; each is an ordinary attraction term, so HD2 and energy
conservation hold as for ``attraction``. A forcing term by default; no term for a goal without an orientation.

With ``potential: chord`` (Eq. 15 on ``x_i``) a rotation ``θ`` of the frame from its goal about an axis normal to
``o_i`` is resisted with the torque ``k a tanh(·) cos(θ/2)``, which vanishes as ``θ → 180°``: a hand rolled 140° off
its goal gets a third of the arc potential's torque, and loses to the barriers. ``potential: arc`` puts Eq. 15 on the
arc length instead (``shapes.ArcNorm`` with chord ``2a``): torque ``k a tanh(α_ψ aθ)``, constant in ``θ`` up to
``2 asin(0.995) ≈ 168°``."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from fabricctl.maps.basic import Offset
from fabricctl.maps.frame import FrameOffsetPoint
from fabricctl.terms.attraction import GoalShapeParams
from fabricctl.terms.base import Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import ArcNorm, RadialBasis, SmoothNorm

_AXES = {"x": 0, "y": 1, "z": 2}


class OrientationAttractionParams(GoalShapeParams):
    frame: str | None = Field(None, description="robot frame to orient; the pose target's frame if omitted")
    distance: float = Field(0.1, gt=0, le=10, description="distance a of the attracted points from the origin (m)")
    potential: Literal["chord", "arc"] = Field(
        "chord", description="Eq. 15 on the chord x_i, or on the arc length aθ of the rotation (constant torque)"
    )
    axes: list[Literal["x", "y", "z"]] = Field(
        ["x", "y", "z"], min_length=1, max_length=3, description="the frame axes carrying a point"
    )


@register
class OrientationAttraction(TermType):
    name = "orientation_attraction"
    Params = OrientationAttractionParams
    role = "forcing"

    def place(self, p, ctx, term, layer, role, form):
        frame = p.frame or ctx.goal_frame()
        R_goal = ctx.goal_rotation()
        if R_goal is None:
            return []
        kin = ctx.kinematics()
        placements = []
        for axis in dict.fromkeys(p.axes):
            offset = p.distance * np.eye(3)[_AXES[axis]]
            point = ctx.add_space(f"{term}/{axis}", "root", FrameOffsetPoint(kin, frame, offset))
            goal = Offset(ctx.goal() + R_goal @ offset)
            space = ctx.add_space(f"{point}/goal", point, goal)
            ctx.on_goal(lambda p, R, goal=goal, o=offset: goal.place(p + R @ o), goal)
            metric = RadialBasis(p.m_high, p.m_low, p.alpha_m)
            psi = ArcNorm(p.k, p.alpha_psi, 2.0 * p.distance) if p.potential == "arc" else SmoothNorm(p.k, p.alpha_psi)
            t = FabricTerm(term, layer, metric, psi, role, form)
            placements.append(Placement(space, t))
        return placements
