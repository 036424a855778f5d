"""Layer 2 cubby heuristics (Sec. IX-A2) on the end-effector position ``x ∈ R³``.

Front-plane distance ``y₁`` and centre-line distance ``y₂`` of a cubby; switches ``step(y₁ < d_f)`` and
``s(y₂) = ½(tanh(±α_m (y₂ − r)) + 1)``. With a switch band ``b > 0`` each ``step(z < z₀)`` is the C¹ ramp
``S((z₀ − z)/b)``, ``S(t) = 3t² − 2t³`` on ``[0, 1]`` (0 below, 1 above): the same support, on fully from ``b``
inside it, so the metric and the fabric's acceleration are continuous where the tool crosses a switch (a step
there jumps ``q''`` and the reference jerk with it); ``b = 0`` is the paper's step.

- ``cubby_extraction``: for every cubby, ``G_w = step(y₁ᶜ < d_f) · step(y₂ᶜ < inside) ·
  ((m̄ − m̲) s⁺(y₂ᵗ) + m̲) I`` (Eq. 13; ``t`` the target cubby), potential Eq. 12 on ``y₁ᶜ``: out of any cubby
  unless aligned with the target's centre line.
- ``cubby_attraction``: attraction to the target with ``G = step(y₁ᵗ < d_f) ((m̄ − m̲) s⁻(y₂ᵗ) + m̲) I``:
  priority only in the cylinder aligned with the target cubby, potential Eq. 15. With ``behind = b > 0`` the
  attracted point is ``x = p_f − b R_f e_z`` on the tool axis behind the frame (the wrist) and its target
  ``x* + b n``: both minima hold at once exactly when the tool is at the target pointing into the cubby
  (``R_f e_z = −n``), so the term turns the tool onto the cubby's axis without moving the common minimum.
- ``waypoint_attraction``: attraction to ``x_w = x_f + d_w n`` with the RBF metric (Eq. 14) switched off
  within the target's column, ``(1 − s⁻(y₂ᵗ))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from fabricctl.fabric import codes
from fabricctl.fabric.codes import Compiled
from fabricctl.maps.basic import Offset
from fabricctl.maps.cubbies import Cubby
from fabricctl.maps.frame import FrameOffsetPoint
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import LimitBarrier, RadialBasis, Shape, SmoothNorm, smoothstep


def ramp(z: float, z0: float, band: float) -> tuple[float, float]:
    """``(S, dS/dz)`` of the C¹ switch ``step(z < z₀)`` smoothed over ``band`` (module docstring)."""
    if z >= z0:
        return 0.0, 0.0
    if band <= 0.0 or z <= z0 - band:
        return 1.0, 0.0
    t = (z0 - z) / band
    return smoothstep(t), -6.0 * t * (1.0 - t) / band


def _switch(y: float, alpha: float, r: float, sign: float) -> tuple[float, float]:
    t = math.tanh(sign * alpha * (y - r))
    return 0.5 * (t + 1.0), 0.5 * sign * alpha * (1.0 - t * t)


@dataclass(frozen=True)
class ExtractionMetric(Shape):
    """Eq. 13 for cubby ``here`` with the target cubby's centre-line switch; ``x`` is an absolute position
    (the map is the identity offset from the world origin)."""

    here: Cubby
    target: Cubby
    m_high: float
    m_low: float
    alpha_m: float
    r: float
    front_range: float
    column_scale: float = 0.75
    band: float = 0.0
    """Width (m) of the C¹ ramps of ``step(y₁ < d_f)`` and ``step(y_c < column)``; 0: steps."""

    @property
    def column(self) -> float:
        """The metric is on within ``column_scale · size`` of this cubby's centre line."""
        return self.column_scale * self.here.size

    def __call__(self, x):
        y1, n1 = self.here.front_distance(x)
        yc, gc = self.here.axis_distance(x)
        if y1 >= self.front_range or yc >= self.column:
            return 0.0, np.zeros(3)
        w1, dw1 = ramp(y1, self.front_range, self.band)
        wc, dwc = ramp(yc, self.column, self.band)
        y2, g2 = self.target.axis_distance(x)
        s, ds = _switch(y2, self.alpha_m, self.r, +1.0)
        m, dm = (self.m_high - self.m_low) * s + self.m_low, (self.m_high - self.m_low) * ds * g2
        w = w1 * wc
        return w * m, w * dm + m * (dw1 * wc * n1 + w1 * dwc * gc)

    only_3d = True

    def compiled(self):
        h, t = self.here, self.target
        mp = [*h.front, *h.normal, self.column, self.front_range, *t.front, *t.normal]
        mp += [self.m_high - self.m_low, self.m_low, +1.0 * self.alpha_m, self.r, self.band]
        return Compiled("metric", codes.M_EXTRACTION, mp)


@dataclass(frozen=True)
class FrontPlanePotential(Shape):
    """Eq. 12 on the signed front-plane distance ``y₁`` of a cubby, shifted by ``d_f`` so it is positive
    wherever the extraction metric is on: ``ψ(y₁ + offset)``."""

    cubby: Cubby
    barrier: LimitBarrier
    offset: float

    def __call__(self, x):
        y1, g = self.cubby.front_distance(x)
        psi, dpsi = self.barrier.elementwise(np.array([y1 + self.offset]))
        return float(psi[0]), float(dpsi[0]) * g

    only_3d = True

    def compiled(self):
        b = self.barrier
        pp = [*self.cubby.front, *self.cubby.normal, self.offset, b.a1, b.a2, b.a3, b.a4, b.y0]
        return Compiled("potential", codes.P_FRONTPLANE, pp)


@dataclass(frozen=True)
class ColumnMetric(Shape):
    """``G = step(y₁ < d_f)((m̄ − m̲) s⁻(y₂) + m̲)`` (on in the target's cylinder; the step a C¹ ramp of width
    ``band``), or with ``base`` given, ``base(x − x₀)·(1 − s⁻(y₂))`` (off in the target's column)."""

    target: Cubby
    alpha_m: float
    r: float
    m_high: float = 0.0
    m_low: float = 0.0
    front_range: float = 0.1
    base: Shape | None = None
    origin: np.ndarray | None = None
    band: float = 0.0

    only_3d = True

    def compiled(self):
        """Compiled with its goal origin, alone or on a radial-basis ``base``."""
        if self.origin is None or not (self.base is None or type(self.base) is RadialBasis):
            return None
        t = self.target
        mp = [*self.origin, *t.front, *t.normal, self.alpha_m, self.r]
        if self.base is None:
            return Compiled("metric", codes.M_COLUMN, [*mp, self.m_high, self.m_low, self.front_range, self.band])
        b = self.base
        return Compiled("metric", codes.M_COLUMN_RBF, [*mp, b.m_high, b.m_low, b.alpha_m])

    def __call__(self, xo):
        x = xo + self.origin
        y2, g2 = self.target.axis_distance(x)
        s, ds = _switch(y2, self.alpha_m, self.r, -1.0)
        if self.base is not None:
            b, db = self.base(xo)
            return b * (1.0 - s), db * (1.0 - s) - b * ds * g2
        y1, n1 = self.target.front_distance(x)
        if y1 >= self.front_range:
            return 0.0, np.zeros(3)
        w, dw = ramp(y1, self.front_range, self.band)
        m = (self.m_high - self.m_low) * s + self.m_low
        return w * m, w * (self.m_high - self.m_low) * ds * g2 + m * dw * n1


class ExtractionParams(Params):
    m_high: float = Field(2.0, ge=0, le=1000, description="m̄ of Eq. 13")
    m_low: float = Field(0.0, ge=0, le=1000, description="m̲ of Eq. 13")
    alpha_m: float = Field(20.0, gt=0, le=1000, description="rate of the centre-line switch")
    r: float = Field(0.15, gt=0, le=10, description="centre-line switch radius (m)")
    front_range: float = Field(0.1, gt=0, le=10, description="metric on while y₁ < front_range (m)")
    column_scale: float = Field(
        0.75, gt=0, description="metric on within column_scale × size of the cubby's centre line"
    )
    switch_band: float = Field(
        0.0, ge=0, le=0.1, description="width (m) of the C¹ ramps that replace the steps at front_range and the "
        "column's edge (the metric on fully this far inside them); 0: the paper's steps"
    )
    a1: float = Field(0.0, ge=0, le=10000)
    a2: float = Field(1.0, ge=0, le=10000)
    a3: float = Field(10.0, ge=0, le=10000)
    a4: float = Field(0.0, ge=-10000, le=10000)
    y0: float = Field(0.005, gt=0, description="continuation point (m) of Eq. 12's α₁/s² below which it is quadratic")
    frame: str | None = None


@register
class CubbyExtraction(TermType):
    name = "cubby_extraction"
    Params = ExtractionParams

    def place(self, p, ctx, term, layer, role, form):
        target = ctx.goal_cubby()
        point = ctx.point_space(p.frame)
        space = ctx.add_space(f"{point}/world", point, Offset(np.zeros(3)))
        barrier = LimitBarrier(p.a1, p.a2, p.a3, p.a4, p.y0)
        return [
            Placement(
                space,
                FabricTerm(
                    f"{term}:{c.name}",
                    layer,
                    ExtractionMetric(
                        c, target, p.m_high, p.m_low, p.alpha_m, p.r, p.front_range, p.column_scale, p.switch_band
                    ),
                    FrontPlanePotential(c, barrier, p.front_range + c.size),
                    role,
                    form,
                ),
            )
            for c in ctx.cubbies()
        ]


class CubbyAttractionParams(Params):
    m_high: float = Field(2.0, ge=0, le=1000)
    m_low: float = Field(0.0, ge=0, le=1000)
    alpha_m: float = Field(20.0, gt=0, le=1000)
    r: float = Field(0.1, gt=0, le=10, description="radius of the cylinder aligned with the target cubby (m)")
    front_range: float = Field(0.1, gt=0, le=10)
    k: float = Field(2.0, gt=0, le=10000)
    alpha_psi: float = Field(10.0, gt=0, le=1000)
    switch_band: float = Field(
        0.0, ge=0, le=0.1, description="width (m) of the C¹ ramp that replaces the step at front_range; 0: a step"
    )
    behind: float = Field(
        0.0, ge=0, le=1, description="attract the point this far behind the frame on its z axis to as far in front "
        "of the target along the cubby's normal (m): the tool turned onto the cubby's axis; 0: the frame's origin"
    )
    frame: str | None = None


@register
class CubbyAttraction(TermType):
    name = "cubby_attraction"
    Params = CubbyAttractionParams

    def place(self, p, ctx, term, layer, role, form):
        target = ctx.goal_cubby()
        ahead = p.behind * target.normal
        if p.behind > 0.0:
            kin = ctx.kinematics()  # a robot's: raises for a point system
            tool = FrameOffsetPoint(kin, p.frame or ctx.system.default_frame, np.array([0.0, 0.0, -p.behind]))
            point = ctx.add_space(f"{term}/point", "root", tool)
        else:
            point = ctx.point_space(p.frame)
        offset = Offset(ctx.goal() + ahead)
        space = ctx.add_space(f"{point}/{term}", point, offset)
        metric = ColumnMetric(
            target, p.alpha_m, p.r, p.m_high, p.m_low, p.front_range, origin=np.array(ctx.goal() + ahead),
            band=p.switch_band,
        )

        def follow(goal, R):  # the target cubby stays the compiled one
            offset.place(goal + ahead)
            metric.origin[:] = goal + ahead

        t = FabricTerm(term, layer, metric, SmoothNorm(p.k, p.alpha_psi), role, form)
        ctx.on_goal(follow, offset, t)
        return [Placement(space, t)]


class WaypointParams(Params):
    ahead: float = Field(0.15, gt=0, le=10, description="way point distance in front of the opening (m)")
    m_high: float = Field(2.0, gt=0, le=1000)
    m_low: float = Field(0.2, gt=0, le=1000)
    alpha_m: float = Field(2.0, gt=0, le=1000)
    switch_alpha: float = Field(20.0, gt=0, le=1000, description="rate of the column switch")
    r: float = Field(0.1, gt=0, le=10, description="column radius where the term switches off (m)")
    k: float = Field(2.0, gt=0, le=10000)
    alpha_psi: float = Field(10.0, gt=0, le=1000)
    frame: str | None = None


@register
class WaypointAttraction(TermType):
    name = "waypoint_attraction"
    Params = WaypointParams

    def place(self, p, ctx, term, layer, role, form):
        target = ctx.goal_cubby()
        w = target.waypoint(p.ahead)
        point = ctx.point_space(p.frame)
        space = ctx.add_space(f"{point}/{term}", point, Offset(w))
        metric = ColumnMetric(target, p.switch_alpha, p.r, base=RadialBasis(p.m_high, p.m_low, p.alpha_m), origin=w)
        return [Placement(space, FabricTerm(term, layer, metric, SmoothNorm(p.k, p.alpha_psi), role, form))]
