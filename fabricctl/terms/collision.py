"""Layer 3 collision avoidance (Sec. IX-A3): every collision sphere against every obstacle of the problem's
world, ``G_b = k_b/y²``, ``ψ₁ = α_b/y^p`` on the surface distance ``y``, as one bank of 1-D terms per map:
boxes by the vectorised sphere-box map (``maps/boxes.py``), spheres, cylinders, capsules and meshes by coal
(``maps/shapes.py``; equal to the box map on boxes, ``tests/test_shapes.py``).

Both continue below ``y₀`` as their quadratic Taylor polynomials (``shapes.continued_power``), so a sphere inside
the margin or overlapping a wall (``y ≤ 0``, normal: the spheres are conservative) sees a finite, C², monotone
barrier. With ``escape_k > 0`` a forcing term on the same distances, metric ``c min(y, 0)²`` and potential
``ψ = ½ k min(y, 0)²`` (both zero outside the margin, C¹ at its edge), pushes a sphere that *starts* inside the
margin out of it with the acceleration ``k |y|``: the gated barrier only stops approach, so without it the links'
real geometry (up to 1.5 cm outside their spheres) can turn into a wall the spheres already overlap; with
``escape_hold = h`` it acts on ``min(y − h, 0)`` instead, holding at rest a sphere a sustained force presses on a wall
short of the steep band below ``y₀``, where the gated geometry's stiffness ``∂ÿ/∂ẏ = 2|ẏ ψ₁'|`` only grows as it
creeps (``continuation: linear`` bounds ``|ψ₁'|`` there). An approach
never reaches ``y₀`` from outside: along the HD2 geometry ``ÿ = −ẏ² ψ₁'(y)`` the approach
speed obeys ``|ẏ(y)| = |ẏ(y_s)| exp(−(ψ₁(y) − ψ₁(y_s)))``, and ``ψ₁(y₀) ≫ 1``.

A moving obstacle (declared with a ``motion``) gets its own map (``…/moving``, ``SpheresToMovingShapes``) and the
term of ``terms/moving_barrier.py``: the static barrier of the obstacle frozen where it is now for the robot's own
approach (a geometry, HD2 in ``q̇``) and a damper of the relative approach (a force), with ``ψ₁`` and ``G_b``
continued linearly below ``y_c = (p α_b / c)^(1/(p+1))`` so ``|ψ₁'| ≤ c`` (``moving_curvature``) and every demand
is bounded. Constants chosen a priori, on no split: ``c = 400`` (a passive arm met at 0.5 m/s, the family's top
speed, is asked at most 100 m/s² of its spheres; ``y_c ≈ 1.4 cm`` for the cubby behaviour's ``α_b = 10⁻¹⁵``,
``p = 8``), ``β_max = 40 /s`` and ``R = 8 cm`` (the fastest relative approach, 1.7 + 0.5 m/s, damped within about
5.5 cm), ``v_g = 5 cm/s``, ``D = 3 cm`` (the spheres' 1.5 cm to spare plus the 1.5 cm margin)."""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
from pydantic import Field

from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.shapes import SpheresToMovingShapes, SpheresToShapes
from fabricctl.terms import shapes
from fabricctl.terms.base import EscapeParams, Placement, TermType, register
from fabricctl.terms.moving_barrier import MovingBarrier
from fabricctl.terms.separable import SeparableTerm
from fabricctl.terms.shapes import barrier


class BoxCollisionParams(EscapeParams):
    k_b: float = Field(0.05, gt=0, le=10000, description="barrier gain of the metric k_b/y²")
    alpha_b: float = Field(1e-8, gt=0, le=10000, description="barrier gain of ψ₁ = α_b/y^power")
    power: float = Field(8.0, gt=0, le=20)
    y0: float = Field(
        0.005,
        gt=0,
        description="continuation point (m): below it k_b/y² and α_b/y^power continue as their quadratic Taylor "
        "polynomials, finite and outward-pushing on every state (y ≤ 0: a sphere overlapping a wall)",
    )
    continuation: Literal["quadratic", "linear"] = Field(
        "quadratic",
        description="below y0, ψ₁ continues as its quadratic Taylor polynomial (C², its slope growing as y falls) or "
        "its linear one (C¹, |ψ₁'| ≤ p α_b/y0^(p+1): the geometry's stiffness ∂ÿ/∂ẏ = 2|ẏ ψ₁'| bounded)",
    )
    margin: float = Field(0.02, ge=0, le=1, description="added to each sphere radius (m)")
    radius_scale: float = Field(
        1.0, ge=0, le=1, description="share of each sphere's radius subtracted: 1 its surface, 0 its centre (a point)"
    )
    metric_gate: bool = False
    policy_gate: bool = False
    gate_band: float = Field(
        0.0, ge=0, le=1, description="C¹ gate of the barrier geometry's metric on the approach cosine ẏ/v (v the "
        "sphere's relative speed): full from ẏ/v = −band, zero while receding; 0: the step s(ẏ) = [ẏ < 0]"
    )
    escape_metric: float = Field(
        1e6, gt=0, le=1e9, description="escape metric c min(y, 0)² (1/m²): its priority deep inside the margin"
    )
    escape_hold: float = Field(
        0.0, ge=0, le=0.1, description="the escape starts this far (m) outside the margin: ψ = ½ k min(y − h, 0)² "
        "holds a sphere a sustained force presses on at rest, where the gated barrier alone lets it creep"
    )
    points: list[str] | None = Field(None, description="collision points; all if omitted")
    moving_curvature: float = Field(
        400.0,
        gt=0,
        le=1e12,
        description="a moving obstacle's barrier: the bound c (1/m) on the slope |ψ₁'| of its potential (and the "
        "metric's continuation point y_c where |ψ₁'(y_c)| = c), so its geometry's demand is |ÿ| ≤ c ṙ²",
    )
    moving_damping: float = Field(
        40.0, gt=0, le=1e4, description="a moving obstacle's approach damper: its gain β_max (1/s), ÿ = −β ẏ"
    )
    moving_reach: float = Field(0.08, gt=0, le=1, description="a moving obstacle's approach damper: its reach R (m)")
    moving_gate_speed: float = Field(
        0.05, gt=0, le=10, description="a moving obstacle's barrier: its metric's C¹ gate is full from ẏ = −v_g (m/s)"
    )
    moving_depth: float = Field(
        0.03, gt=0, le=1, description="a moving obstacle's barrier fades out between y = 0 and y = −depth (m)"
    )


@register
class BoxCollision(TermType):
    name = "box_collision"
    Params = BoxCollisionParams

    def place(self, p, ctx, term, layer, role, form):
        points = {c.name: c.radius for c in ctx.collision_spheres()}
        names = p.points if p.points is not None else list(points)
        unknown = [n for n in names if n not in points]
        if unknown:
            raise ValueError(f"unknown collision points {unknown}; known: {', '.join(points)}")
        radii = p.radius_scale * np.array([points[n] for n in names])
        maps = []
        boxes = [(i, b) for i, b in enumerate(ctx.boxes()) if not b.moving]
        if boxes:
            R = np.array([b.rotation() for _, b in boxes])
            half = np.array([0.5 * b.size for _, b in boxes])
            centers = np.array([b.center for _, b in boxes])
            m = SpheresToBoxes(ctx.kinematics(), names, radii, centers, R, half, p.margin)
            maps.append(("distances", m, False))
            for j, (i, _) in enumerate(boxes):
                ctx.on_box_pose(i, m.place_box(j))
        solids = [(ctx.on_solid_pose, i, s) for i, s in enumerate(ctx.solids()) if not s.moving]
        moving = [(ctx.on_box_pose, i, b) for i, b in enumerate(ctx.boxes()) if b.moving]
        moving += [(ctx.on_solid_pose, i, s) for i, s in enumerate(ctx.solids()) if s.moving]
        for suffix, group, bounded in (("shapes", solids, False), ("moving", moving, True)):
            if group:
                kind = SpheresToMovingShapes if bounded else SpheresToShapes
                m = kind(ctx.kinematics(), names, radii, [s for *_, s in group], p.margin)
                maps.append((suffix, m, bounded))
                for j, (on_pose, i, _) in enumerate(group):
                    on_pose(i, lambda c, R, v, a, j=j, m=m: m.set_pose(j, c, R, v, a))
        placements = []
        for suffix, m, bounded in maps:
            space = ctx.add_space(f"{term}/{suffix}", "root", m)
            if bounded:
                y_c = moving_y0(p.alpha_b, p.power, p.moving_curvature)
                metric, potential = barrier(p.k_b, p.alpha_b, p.power, y_c, linear=True)
                t = MovingBarrier(term, layer, metric, potential, m, p.moving_damping, p.moving_reach,
                                  p.moving_depth, p.moving_gate_speed)  # fmt: skip
                placements.append(Placement(space, t))
                continue
            metric, potential = barrier(p.k_b, p.alpha_b, p.power, p.y0)
            if p.continuation == "linear":  # ψ₁'s slope bounded below y0; the metric keeps its quadratic
                potential = replace(potential, linear=True)
            t = SeparableTerm(term, layer, metric, potential, role, form, p.metric_gate, p.policy_gate,
                              gate_band=p.gate_band, gate_speeds=m.gate_speeds)  # fmt: skip
            placements.append(Placement(space, t))
            if p.escape_k > 0.0:
                shape = shapes.escape(p.escape_k, p.escape_metric, hold=p.escape_hold)
                escape = SeparableTerm(term, layer, *shape, "forcing", form)
                placements.append(Placement(space, escape))
        return placements


def moving_y0(alpha_b: float, power: float, curvature: float) -> float:
    """``y_c = (p α_b / c)^(1/(p+1))``: where the barrier's slope ``|ψ₁'| = p α_b / y^(p+1)`` reaches ``c``."""
    return (power * alpha_b / curvature) ** (1.0 / (power + 1.0))
