"""Circular-object repulsion (App. A-B, Sec. VIII): ``x = ‖p − c‖/r − 1`` for every collision point and
every circular obstacle; metric ``G_b = k_b/x²`` (optionally velocity-gated, ``G_b(x, ẋ)``), potential
``ψ₁ = α_b/x^p``, geometry ``π = −s(ẋ) ẋ² ∂ψ₁``; both shapes continue below ``x₀ = y0`` as their quadratic
Taylor polynomials (finite inside the circle, ``x ≤ 0``)."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from fabricctl.maps.basic import SphereDistance
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import barrier


class CircleRepulsionParams(Params):
    k_b: float = Field(20.0, gt=0, le=10000, description="barrier gain of the metric k_b/x²")
    alpha_b: float = Field(0.5, gt=0, le=10000, description="barrier gain of ψ₁ = α_b/x^power")
    power: float = Field(8.0, gt=0, le=20, description="exponent of ψ₁")
    y0: float = Field(
        0.1, gt=0, description="continuation point (radii): below it both shapes are quadratic Taylor polynomials"
    )
    metric_gate: bool = Field(True, description="G_b(x, ẋ): metric only while approaching (ẋ < 0)")
    policy_gate: bool = Field(True, description="geometry only while approaching (ẋ < 0)")
    points: list[str] | None = Field(None, description="collision points (frames); all if omitted")


@register
class CircleRepulsion(TermType):
    name = "circle_repulsion"
    Params = CircleRepulsionParams

    def place(self, p, ctx, term, layer, role, form):
        out = []
        points = p.points if p.points is not None else ctx.collision_points()
        for point in points:
            ps = ctx.point_space(point)
            for j, (center, radius) in enumerate(ctx.circles()):
                m = SphereDistance(center, radius)
                space = ctx.add_space(f"{ps}/circle{j}", ps, m)
                ctx.on_circle_pose(j, lambda c, R, v, a, m=m: m.place(c, R, v, a))
                t = FabricTerm(
                    term,
                    layer,
                    *barrier(p.k_b, p.alpha_b, p.power, p.y0),
                    role,
                    form,
                    metric_gate=p.metric_gate,
                    policy_gate=p.policy_gate,
                    potential_origin=np.ones(1),
                )
                out.append(Placement(space, t))
        return out
