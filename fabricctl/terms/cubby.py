"""Layer 2 cubby heuristics (Sec. IX-A2) on the end-effector position ``x ∈ R³``.

Front-plane distance ``y₁`` and centre-line distance ``y₂`` of a cubby; switches ``step(y₁ < d_f)`` and
``s(y₂) = ½(tanh(±α_m (y₂ − r)) + 1)``.

- ``cubby_extraction``: for every cubby, ``G_w = step(y₁ᶜ < d_f) · step(y₂ᶜ < inside) ·
  ((m̄ − m̲) s⁺(y₂ᵗ) + m̲) I`` (Eq. 13; ``t`` the target cubby), potential Eq. 12 on ``y₁ᶜ``: out of any cubby
  unless aligned with the target's centre line.
- ``cubby_attraction``: attraction to the target with ``G = step(y₁ᵗ < d_f) ((m̄ − m̲) s⁻(y₂ᵗ) + m̲) I``:
  priority only in the cylinder aligned with the target cubby, potential Eq. 15.
- ``waypoint_attraction``: attraction to ``x_w = x_f + d_w n`` with the RBF metric (Eq. 14) switched off
  within the target's column, ``(1 − s⁻(y₂ᵗ))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from fabricctl.maps.basic import Offset
from fabricctl.maps.cubbies import Cubby
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import LimitBarrier, RadialBasis, Shape, SmoothNorm, continued_power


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

    @property
    def column(self) -> float:
        """The metric is on within ``column_scale · size`` of this cubby's centre line."""
        return self.column_scale * self.here.size

    def __call__(self, x):
        y1, _ = self.here.front_distance(x)
        yc, _ = self.here.axis_distance(x)
        if y1 >= self.front_range or yc >= self.column:
            return 0.0, np.zeros(3)
        y2, g2 = self.target.axis_distance(x)
        s, ds = _switch(y2, self.alpha_m, self.r, +1.0)
        return (self.m_high - self.m_low) * s + self.m_low, (self.m_high - self.m_low) * ds * g2

    def scalar(self, x):
        f, n = self.here.front, self.here.normal
        d0, d1, d2 = x[0] - float(f[0]), x[1] - float(f[1]), x[2] - float(f[2])
        n0, n1, n2 = float(n[0]), float(n[1]), float(n[2])
        y1 = d0 * n0 + d1 * n1 + d2 * n2
        r0, r1, r2 = d0 - y1 * n0, d1 - y1 * n1, d2 - y1 * n2
        if y1 >= self.front_range or math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) >= self.column:
            return 0.0, [0.0, 0.0, 0.0]
        f, n = self.target.front, self.target.normal
        d0, d1, d2 = x[0] - float(f[0]), x[1] - float(f[1]), x[2] - float(f[2])
        n0, n1, n2 = float(n[0]), float(n[1]), float(n[2])
        dn = d0 * n0 + d1 * n1 + d2 * n2
        r0, r1, r2 = d0 - dn * n0, d1 - dn * n1, d2 - dn * n2
        y2 = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        g0, g1, g2 = (r0 / y2, r1 / y2, r2 / y2) if y2 > 1e-12 else (0.0, 0.0, 0.0)
        s, ds = _switch(y2, self.alpha_m, self.r, +1.0)
        c = (self.m_high - self.m_low) * ds
        return (self.m_high - self.m_low) * s + self.m_low, [c * g0, c * g1, c * g2]

    @classmethod
    def batch_active(cls, shapes):
        """``X (T, 3) → mask`` of the terms whose metric is on (the others are exactly zero)."""
        F = np.array([sh.here.front for sh in shapes])
        N = np.array([sh.here.normal for sh in shapes])
        inside = np.array([sh.column for sh in shapes])
        fr = np.array([sh.front_range for sh in shapes])

        def run(X):
            D = X - F
            y1 = np.einsum("ti,ti->t", D, N)
            on = y1 < fr
            if not on.any():
                return on
            R = D - y1[:, None] * N
            return on & (np.sqrt(np.einsum("ti,ti->t", R, R)) < inside)

        return run

    @classmethod
    def batch(cls, shapes):
        """All cubbies' extraction metrics at once (the evaluation plan): the same maths as ``__call__``."""
        F = np.array([sh.here.front for sh in shapes])
        N = np.array([sh.here.normal for sh in shapes])
        TF = np.array([sh.target.front for sh in shapes])
        TN = np.array([sh.target.normal for sh in shapes])
        inside = np.array([sh.column for sh in shapes])
        fr = np.array([sh.front_range for sh in shapes])
        dm = np.array([sh.m_high - sh.m_low for sh in shapes])
        ml = np.array([sh.m_low for sh in shapes])
        al = np.array([+1.0 * sh.alpha_m for sh in shapes])
        r = np.array([sh.r for sh in shapes])

        def run(X):
            D = X - F
            y1 = np.einsum("ti,ti->t", D, N)
            R = D - y1[:, None] * N
            on = (y1 < fr) & (np.sqrt(np.einsum("ti,ti->t", R, R)) < inside)
            D2 = X - TF
            R2 = D2 - np.einsum("ti,ti->t", D2, TN)[:, None] * TN
            y2 = np.sqrt(np.einsum("ti,ti->t", R2, R2))
            ok = y2 > 1e-12
            g2 = R2 / np.where(ok, y2, 1.0)[:, None] * ok[:, None]
            t = np.tanh(al * (y2 - r))
            g = np.where(on, dm * (0.5 * (t + 1.0)) + ml, 0.0)
            dg = np.where(on, dm * (0.5 * al * (1.0 - t * t)), 0.0)[:, None] * g2
            return g, dg

        return run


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

    def scalar(self, x):
        """Gradient only (value returned as NaN)."""
        f, n = self.cubby.front, self.cubby.normal
        n0, n1, n2 = float(n[0]), float(n[1]), float(n[2])
        y1 = (x[0] - float(f[0])) * n0 + (x[1] - float(f[1])) * n1 + (x[2] - float(f[2])) * n2
        _, dpsi = self.barrier.scalar1(y1 + self.offset)
        return math.nan, [dpsi * n0, dpsi * n1, dpsi * n2]

    @classmethod
    def batch(cls, shapes):
        """Gradients of all cubbies' front-plane potentials at once (values returned as NaN)."""
        F = np.array([sh.cubby.front for sh in shapes])
        N = np.array([sh.cubby.normal for sh in shapes])
        off = np.array([sh.offset for sh in shapes])
        names = ("a1", "a2", "a3", "a4", "y0")
        a1, a2, a3, a4, y0 = (np.array([getattr(sh.barrier, a) for sh in shapes]) for a in names)

        def run(X):
            s = np.einsum("ti,ti->t", X - F, N) + off
            sigmoid = 0.5 * (1.0 + np.tanh(0.5 * (-a3 * (s - a4))))
            dpsi = continued_power(a1, 2.0, y0, s)[1] - a2 * a3 * sigmoid
            return np.full(s.shape, np.nan), dpsi[:, None] * N

        return run


@dataclass(frozen=True)
class ColumnMetric(Shape):
    """``G = step(y₁ < d_f)((m̄ − m̲) s⁻(y₂) + m̲)`` (on in the target's cylinder), or with ``base`` given,
    ``base(x − x₀)·(1 − s⁻(y₂))`` (off in the target's column)."""

    target: Cubby
    alpha_m: float
    r: float
    m_high: float = 0.0
    m_low: float = 0.0
    front_range: float = 0.1
    base: Shape | None = None
    origin: np.ndarray | None = None

    def scalar(self, xo):
        o = self.origin
        f = self.target.front
        n = self.target.normal
        n0, n1, n2 = float(n[0]), float(n[1]), float(n[2])
        d0 = xo[0] + float(o[0]) - float(f[0])
        d1 = xo[1] + float(o[1]) - float(f[1])
        d2 = xo[2] + float(o[2]) - float(f[2])
        dn = d0 * n0 + d1 * n1 + d2 * n2
        r0, r1, r2 = d0 - dn * n0, d1 - dn * n1, d2 - dn * n2
        y2 = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        g0, g1, g2 = (r0 / y2, r1 / y2, r2 / y2) if y2 > 1e-12 else (0.0, 0.0, 0.0)
        s, ds = _switch(y2, self.alpha_m, self.r, -1.0)
        if self.base is not None:
            b, db = self.base.scalar(xo)
            u = 1.0 - s
            return b * u, [db[0] * u - b * ds * g0, db[1] * u - b * ds * g1, db[2] * u - b * ds * g2]
        if dn >= self.front_range:
            return 0.0, [0.0, 0.0, 0.0]
        c = (self.m_high - self.m_low) * ds
        return (self.m_high - self.m_low) * s + self.m_low, [c * g0, c * g1, c * g2]

    def __call__(self, xo):
        x = xo + self.origin
        y2, g2 = self.target.axis_distance(x)
        s, ds = _switch(y2, self.alpha_m, self.r, -1.0)
        if self.base is not None:
            b, db = self.base(xo)
            return b * (1.0 - s), db * (1.0 - s) - b * ds * g2
        y1, _ = self.target.front_distance(x)
        if y1 >= self.front_range:
            return 0.0, np.zeros(3)
        return (self.m_high - self.m_low) * s + self.m_low, (self.m_high - self.m_low) * ds * g2


class ExtractionParams(Params):
    m_high: float = Field(2.0, ge=0, le=1000, description="m̄ of Eq. 13")
    m_low: float = Field(0.0, ge=0, le=1000, description="m̲ of Eq. 13")
    alpha_m: float = Field(20.0, gt=0, le=1000, description="rate of the centre-line switch")
    r: float = Field(0.15, gt=0, le=10, description="centre-line switch radius (m)")
    front_range: float = Field(0.1, gt=0, le=10, description="metric on while y₁ < front_range (m)")
    column_scale: float = Field(
        0.75, gt=0, description="metric on within column_scale × size of the cubby's centre line"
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
                    ExtractionMetric(c, target, p.m_high, p.m_low, p.alpha_m, p.r, p.front_range, p.column_scale),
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
    frame: str | None = None


@register
class CubbyAttraction(TermType):
    name = "cubby_attraction"
    Params = CubbyAttractionParams

    def place(self, p, ctx, term, layer, role, form):
        target = ctx.goal_cubby()
        point = ctx.point_space(p.frame)
        offset = Offset(ctx.goal())
        space = ctx.add_space(f"{point}/{term}", point, offset)
        metric = ColumnMetric(target, p.alpha_m, p.r, p.m_high, p.m_low, p.front_range, origin=np.array(ctx.goal()))

        def follow(goal, R):  # the target cubby stays the compiled one
            offset.place(goal)
            metric.origin[:] = goal

        ctx.on_goal(follow)
        return [Placement(space, FabricTerm(term, layer, metric, SmoothNorm(p.k, p.alpha_psi), role, form))]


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
