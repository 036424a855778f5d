"""Point attraction (Eq. 10/11, 14/15): ``x = p − p_target``, metric RBF (Eq. 14) or tanh switch (Sec. IX-B),
potential ``ψ₁`` of Eq. 15. A forcing term by default (the objective)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from fabricctl.maps.basic import Offset
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import RadialBasis, SmoothNorm, TanhSwitch


class GoalShapeParams(Params):
    """The attractor's metric masses and width (Eq. 14) and potential (Eq. 15), shared by every goal term."""

    m_high: float = Field(2.0, gt=0, le=1000, description="upper isotropic mass m̄")
    m_low: float = Field(0.2, gt=0, le=1000, description="lower isotropic mass m̲")
    alpha_m: float = Field(0.75, gt=0, le=1000, description="RBF width (metric tanh: the switch rate)")
    k: float = Field(10.0, gt=0, le=10000, description="gradient strength of ψ₁ (Eq. 15)")
    alpha_psi: float = Field(10.0, gt=0, le=1000, description="transition rate of ∇ψ₁ (Eq. 15)")


class AttractionParams(GoalShapeParams):
    frame: str | None = Field(
        None, description="point to attract (robot frame); the pose target's frame, else the system point, if omitted"
    )
    metric: Literal["rbf", "tanh"] = "rbf"
    r0: float = Field(0.2, gt=0, le=100, description="tanh switch radius (metric: tanh)")


@register
class Attraction(TermType):
    name = "attraction"
    Params = AttractionParams
    role = "forcing"

    def place(self, p, ctx, term, layer, role, form):
        point = ctx.point_space(p.frame or ctx.goal_frame())
        offset = Offset(ctx.goal())
        space = ctx.add_space(f"{point}/{term}", point, offset)
        ctx.on_goal(lambda p, R: offset.place(p), offset)
        metric = (
            RadialBasis(p.m_high, p.m_low, p.alpha_m)
            if p.metric == "rbf"
            else TanhSwitch(p.m_high, p.m_low, p.alpha_m, p.r0)
        )
        return [Placement(space, FabricTerm(term, layer, metric, SmoothNorm(p.k, p.alpha_psi), role, form))]
