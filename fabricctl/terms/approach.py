"""Approach along a pose goal's approach axis: the generic counterpart of the cubby way point (``cubby.py``).

The goal pose ``(p*, R*)`` defines the approach line ``{p* + s a}``, ``a = R* e_axis`` the tool axis the hand moves
along into the goal (``panda_hand``: ``z``). The hand origin ``x`` is attracted to the pre-grasp point
``x_w = p* − d a`` with the RBF metric of Eq. 14 switched off within the approach column:

``G(x) = ((m̄ − m̲) exp(−α_m ‖x − x_w‖²) + m̲) (1 − s(y₂)) I``, ``s(y₂) = ½(tanh(−α_s (y₂ − r)) + 1)``,

``y₂ = ‖(I − a aᵀ)(x − p*)‖`` the hand's distance from the approach line, potential ``ψ₁`` of Eq. 15 on
``x − x_w``. Away from the line the hand is drawn to the pre-grasp point; once it is on the line (``y₂ < r``) the
term lets go and the goal attraction pulls it in along ``a``. As a geometry (``π = −‖ẋ‖² ∇ψ₁``) it is HD2 and,
energized, bends paths without changing the energy. It is the cubby way point's compiled form (``M_COLUMN_RBF``)
on a line built from the pose, moved in place when the goal changes. No term for a goal without an orientation.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from fabricctl.maps.basic import Offset
from fabricctl.maps.cubbies import Cubby
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.cubby import ColumnMetric
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import RadialBasis, SmoothNorm

_AXES = {"x": 0, "y": 1, "z": 2}


class ApproachParams(Params):
    axis: Literal["x", "y", "z"] = Field("z", description="the goal frame's approach axis a")
    distance: float = Field(0.15, gt=0, le=10, description="pre-grasp distance d behind the goal along −a (m)")
    m_high: float = Field(2.0, gt=0, le=1000, description="upper mass m̄ of the RBF (Eq. 14)")
    m_low: float = Field(0.5, gt=0, le=1000, description="lower mass m̲ of the RBF (Eq. 14)")
    alpha_m: float = Field(2.0, gt=0, le=1000, description="RBF width α_m (1/m²)")
    switch_alpha: float = Field(
        40.0, gt=0, le=1000, description="rate α_s of the column switch (1/m); α_s r ≥ 3 lets go fully"
    )
    r: float = Field(0.075, gt=0, le=10, description="radius r of the approach column where the term lets go (m)")
    k: float = Field(15.0, gt=0, le=10000, description="gradient strength of ψ₁ (Eq. 15)")
    alpha_psi: float = Field(10.0, gt=0, le=1000, description="transition rate of ∇ψ₁ (Eq. 15)")
    frame: str | None = Field(None, description="robot frame to attract; the pose target's frame if omitted")


def _line(p: np.ndarray, R: np.ndarray, axis: int, d: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Origin ``p*``, outward direction ``−a`` and pre-grasp point ``p* − d a`` of the approach line."""
    n = -np.asarray(R, dtype=float)[:, axis]
    p = np.asarray(p, dtype=float)
    return p.copy(), n, p + d * n


@register
class ApproachWaypoint(TermType):
    name = "approach_waypoint"
    Params = ApproachParams

    def place(self, p, ctx, term, layer, role, form):
        R_goal = ctx.goal_rotation()
        if R_goal is None:
            return []
        axis = _AXES[p.axis]
        front, normal, w = _line(ctx.goal(), R_goal, axis, p.distance)
        line = Cubby(term, front, front, normal, 0.0, 0.0)
        point = ctx.point_space(p.frame or ctx.goal_frame())
        offset = Offset(w)
        space = ctx.add_space(f"{point}/{term}", point, offset)
        metric = ColumnMetric(line, p.switch_alpha, p.r, base=RadialBasis(p.m_high, p.m_low, p.alpha_m), origin=w)

        def follow(goal, R):
            f, n, x_w = _line(goal, R, axis, p.distance)
            line.front[:], line.normal[:], metric.origin[:] = f, n, x_w
            offset.place(x_w)

        ctx.on_goal(follow)
        return [Placement(space, FabricTerm(term, layer, metric, SmoothNorm(p.k, p.alpha_psi), role, form))]
