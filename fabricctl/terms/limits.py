"""Joint-limit avoidance (Sec. VIII): two 1-D maps per joint, ``x = q_j − q̲_j`` and ``x = q̄_j − q_j``;
metric ``G_l = s(ẋ) λ/x`` (velocity-gated), potential Eq. 12; the ``λ/x`` and ``α₁/x²`` singularities continue
below ``y0`` as quadratic Taylor polynomials, so a start inside the margin (``x ≤ 0``) is an ordinary state. With
``escape_k > 0`` a forcing term on the same distances, metric ``c min(x, 0)²`` and potential ``ψ = ½ k min(x, 0)²``
(zero outside the margin), moves a joint that starts inside the margin out of it: the gated barrier only stops
approach, so a start at the limit itself (public benchmark starts are) crept over it under the other forces. It
holds a sustained force ``F`` only up to ``k·margin``; with ``escape_pole = δ`` the potential is
``½ k z²/(1 − z/(margin + δ))`` (``z = max(−x, 0)``, ``shapes.InsideMargin``), unbounded ``δ`` beyond the limit,
so any force is held short of it (at rest the geometry is silent and only the potentials balance)."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from fabricctl.maps.basic import CoordinateLimit
from fabricctl.terms.base import EscapeParams, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import InversePower, LimitBarrier, escape


class JointLimitParams(EscapeParams):
    lam: float = Field(0.25, gt=0, le=1000, description="metric gain λ of λ/x")
    a1: float = Field(0.4, ge=0, le=10000, description="α₁ of Eq. 12 (1/x² barrier)")
    a2: float = Field(0.2, ge=0, le=10000, description="α₂ of Eq. 12 (softplus gain)")
    a3: float = Field(20.0, ge=0, le=10000, description="α₃ of Eq. 12 (softplus rate)")
    a4: float = Field(0.0, ge=-10000, le=10000, description="α₄ of Eq. 12 (softplus offset)")
    margin: float = Field(0.0, ge=0, le=1, description="limits tightened by this margin (rad)")
    y0: float = Field(
        0.005, gt=0, description="continuation point (rad): below it λ/x and α₁/x² continue as quadratic Taylor "
        "polynomials (finite inside the margin and beyond the limit)"
    )
    metric_gate: bool = True
    policy_gate: bool = True
    gate_band: float = Field(
        0.0, ge=0, le=1, description="C¹ gate of the metric on the joint's share of the motion q̇ⱼ/‖q̇‖: full from "
        "−band; 0: the step s(q̇) = [ẋ < 0] (terms/separable.py)"
    )
    escape_metric: float = Field(
        1e4, gt=0, le=1e9, description="escape metric c min(x, 0)² (1/rad²): its priority deep inside the margin"
    )
    escape_pole: float | None = Field(
        None, gt=0, le=1, description="the escape potential's pole this far (rad) beyond the joint limit: "
        "ψ = ½ k z²/(1 − z/(margin + pole)) holds any force short of it (a start on the limit stays finite); "
        "omitted: ψ = ½ k z², which a sustained force larger than k·margin pushes through the limit"
    )


@register
class JointLimits(TermType):
    name = "joint_limits"
    Params = JointLimitParams

    def place(self, p, ctx, term, layer, role, form):
        lower, upper = ctx.joint_limits()
        out = []
        for j in range(ctx.nq):
            for side, limit, sign in (("lower", lower[j] + p.margin, 1.0), ("upper", upper[j] - p.margin, -1.0)):
                m = CoordinateLimit(j, limit, sign, ctx.nq)
                space = ctx.add_space(f"limit/{j}/{side}", "root", m)
                t = FabricTerm(
                    term,
                    layer,
                    InversePower(p.lam, 1.0, p.y0),
                    LimitBarrier(p.a1, p.a2, p.a3, p.a4, p.y0),
                    role,
                    form,
                    metric_gate=p.metric_gate,
                    policy_gate=p.policy_gate,
                    potential_origin=np.ones(1),
                    gate_band=p.gate_band,
                    gate_speeds=m.gate_speeds,
                )
                out.append(Placement(space, t))
                if p.escape_k > 0.0:  # its own space: the plan batches it as one more bank of coordinate limits
                    esc = ctx.add_space(f"limit_escape/{j}/{side}", "root", CoordinateLimit(j, limit, sign, ctx.nq))
                    pole = 0.0 if p.escape_pole is None else p.margin + p.escape_pole
                    shape = escape(p.escape_k, p.escape_metric, pole)
                    out.append(Placement(esc, FabricTerm(term, layer, *shape, "forcing", form)))
        return out
