"""Default configuration (Sec. VIII): ``x = q − q₀``, metric ``λ_dc I``, potential Eq. 15."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from fabricctl.maps.basic import Offset
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import Constant, SmoothNorm


class DefaultConfigurationParams(Params):
    configuration: list[float] = Field(description="the nominal configuration q₀ (rad)")
    lambda_dc: float = Field(0.1, gt=0, le=1000, description="metric gain λ_dc")
    k: float = Field(1.0, gt=0, le=10000, description="gradient strength of ψ₁ (Eq. 15)")
    alpha_psi: float = Field(1.0, gt=0, le=1000, description="transition rate of ∇ψ₁ (Eq. 15)")
    region_center: list[float] | None = Field(None, description="goal region this posture serves (m)")
    region_radius: float = Field(0.3, gt=0, le=100, description="λ_dc is scaled by exp(−(‖goal − centre‖/radius)²)")


@register
class DefaultConfiguration(TermType):
    name = "default_configuration"
    Params = DefaultConfigurationParams

    def place(self, p, ctx, term, layer, role, form):
        if len(p.configuration) != ctx.nq:
            raise ValueError(f"configuration has {len(p.configuration)} values, the system has {ctx.nq} joints")
        space = ctx.add_space(f"default/{term}", "root", Offset(p.configuration))
        center = None if p.region_center is None else np.asarray(p.region_center, dtype=float)
        t = FabricTerm(term, layer, _metric(p, ctx.goal(), center), SmoothNorm(p.k, p.alpha_psi), role, form)
        if center is not None:

            def follow(goal, R, t=t):
                t.metric = _metric(p, goal, center)

            ctx.on_goal(follow, t)
        return [Placement(space, t)]


def _metric(p: DefaultConfigurationParams, goal: np.ndarray, center: np.ndarray | None) -> Constant:
    """``λ_dc``, scaled by ``exp(−(‖goal − centre‖/radius)²)`` for a posture serving a goal region (``centre``)."""
    weight = 1.0
    if center is not None:
        x = goal - center
        d = np.sqrt(x.dot(x))  # np.linalg.norm's value, without its overhead
        weight = float(np.exp(-((d / p.region_radius) ** 2)))
    return Constant(p.lambda_dc * weight)
