"""Layer 3 collision avoidance (Sec. IX-A3): every collision sphere against every obstacle of the problem's
world, ``G_b = k_b/y²``, ``ψ₁ = α_b/y^p`` on the surface distance ``y``, as one bank of 1-D terms per map:
boxes by the vectorised sphere-box map (``maps/boxes.py``), spheres, cylinders, capsules and meshes by coal
(``maps/shapes.py``; equal to the box map on boxes, ``tests/test_shapes.py``).

Both continue below ``y₀`` as their quadratic Taylor polynomials (``shapes.continued_power``), so a sphere inside
the margin or overlapping a wall (``y ≤ 0``, normal: the spheres are conservative) sees a finite, C², monotone
barrier. With ``escape_k > 0`` a forcing term on the same distances, metric ``c min(y, 0)²`` and potential
``ψ = ½ k min(y, 0)²`` (both zero outside the margin, C¹ at its edge), pushes a sphere that *starts* inside the
margin out of it with the acceleration ``k |y|``: the gated barrier only stops approach, so without it the links'
real geometry (up to 1.5 cm outside their spheres) can turn into a wall the spheres already overlap. An approach
never reaches ``y₀`` from outside: along the HD2 geometry ``ÿ = −ẏ² ψ₁'(y)`` the approach
speed obeys ``|ẏ(y)| = |ẏ(y_s)| exp(−(ψ₁(y) − ψ₁(y_s)))``, and ``ψ₁(y₀) ≫ 1``."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.shapes import SpheresToShapes
from fabricctl.terms import shapes
from fabricctl.terms.base import EscapeParams, Placement, TermType, register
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
    margin: float = Field(0.02, ge=0, le=1, description="added to each sphere radius (m)")
    radius_scale: float = Field(
        1.0, ge=0, le=1, description="share of each sphere's radius subtracted: 1 its surface, 0 its centre (a point)"
    )
    metric_gate: bool = False
    policy_gate: bool = False
    escape_metric: float = Field(
        1e6, gt=0, le=1e9, description="escape metric c min(y, 0)² (1/m²): its priority deep inside the margin"
    )
    points: list[str] | None = Field(None, description="collision points; all if omitted")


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
        boxes = ctx.boxes()
        if boxes:
            R = np.array([b.rotation() for b in boxes])
            half = np.array([0.5 * b.size for b in boxes])
            maps.append(
                (
                    "distances",
                    SpheresToBoxes(
                        ctx.kinematics(), names, radii, np.array([b.center for b in boxes]), R, half, p.margin
                    ),
                )
            )
            for i in range(len(boxes)):
                ctx.on_box_pose(i, maps[-1][1].place_box(i))
        if ctx.solids():
            shape_map = SpheresToShapes(ctx.kinematics(), names, radii, ctx.solids(), p.margin)
            maps.append(("shapes", shape_map))
            for i in range(len(ctx.solids())):
                ctx.on_solid_pose(i, lambda c, R, v, a, i=i, m=shape_map: m.set_pose(i, c, R, v, a))
        placements = []
        for suffix, m in maps:
            space = ctx.add_space(f"{term}/{suffix}", "root", m)
            t = SeparableTerm(
                term,
                layer,
                *barrier(p.k_b, p.alpha_b, p.power, p.y0),
                role,
                form,
                p.metric_gate,
                p.policy_gate,
            )
            placements.append(Placement(space, t))
            if p.escape_k > 0.0:
                escape = SeparableTerm(term, layer, *shapes.escape(p.escape_k, p.escape_metric), "forcing", form)
                placements.append(Placement(space, escape))
        return placements
