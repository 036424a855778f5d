"""Self-collision avoidance (layer 3): the robot file's ``self_collision_pairs`` of collision spheres on links that
can touch (neither the same nor adjacent links; chosen by ``benchmarks/self_pairs.py``), one bank of 1-D barrier
terms on the pair distances ``y = ‖p_a − p_b‖ − r_a − r_b − margin`` (``maps/sphere_pairs.py``).

The shapes are ``box_collision``'s: ``G_b = k_b/y²``, ``ψ₁ = α_b/y^p``, both continued below ``y₀`` as their quadratic
Taylor polynomials (``shapes.barrier``), so a pair inside its margin sees a finite, C², monotone barrier; with the
velocity gates ``s(ẏ) = [ẏ < 0]`` a pair that is not closing contributes nothing. In geometric form the policy is
``ÿ = −s ẏ² ψ₁'(y)`` (HD2) with the Finsler energy ``Le = s G_b ẏ²`` (``SeparableTerm``)."""

from __future__ import annotations

from pydantic import Field

from fabricctl.maps.sphere_pairs import SpherePairs
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.separable import SeparableTerm
from fabricctl.terms.shapes import barrier


class SelfCollisionParams(Params):
    k_b: float = Field(0.005, gt=0, le=10000, description="barrier gain of the metric k_b/y²")
    alpha_b: float = Field(1e-15, gt=0, le=10000, description="barrier gain of ψ₁ = α_b/y^power")
    power: float = Field(8.0, gt=0, le=20, description="exponent p of the potential α_b/y^p")
    y0: float = Field(
        0.005,
        gt=0,
        le=0.1,
        description="continuation point (m): below it k_b/y² and α_b/y^power continue as their quadratic Taylor "
        "polynomials, finite and outward-pushing on every state (y ≤ 0: two spheres overlapping)",
    )
    margin: float = Field(0.015, ge=0, le=1, description="added to the sum of each pair's radii (m)")
    metric_gate: bool = Field(
        True, description="velocity gate s(ẏ) = [ẏ < 0] on the metric: a pair that is not closing has none"
    )
    policy_gate: bool = Field(
        True, description="the same gate on the policy: a pair that is not closing is not pushed apart"
    )
    gate_band: float = Field(
        0.0, ge=0, le=1, description="C¹ gate of the metric on the approach cosine ẏ/v (v the pair's relative speed): "
        "full from ẏ/v = −band; 0: the step (terms/separable.py)"
    )


@register
class SelfCollision(TermType):
    name = "self_collision"
    Params = SelfCollisionParams

    def place(self, p, ctx, term, layer, role, form):
        pairs = ctx.self_collision_pairs()
        if not pairs:
            return []
        radii = {c.name: c.radius for c in ctx.collision_spheres(fixed=True)}
        m = SpherePairs.of(ctx.kinematics(), radii, pairs, p.margin)
        space = ctx.add_space(f"{term}/pairs", "root", m)
        t = SeparableTerm(term, layer, *barrier(p.k_b, p.alpha_b, p.power, p.y0), role, form, p.metric_gate,
                          p.policy_gate, gate_band=p.gate_band, gate_speeds=m.gate_speeds)  # fmt: skip
        return [Placement(space, t)]
