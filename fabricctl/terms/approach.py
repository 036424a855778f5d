"""Approach along a pose goal's approach axis: the generic counterpart of the cubby layer (``cubby.py``).

The goal pose ``(p*, R*)`` defines the approach direction ``a = R* e_axis``, the tool axis the hand moves along into
the goal (``panda_hand``: ``z``), and the pre-grasp pose ``(p* − d a, R*)``. Each point ``o`` fixed in the hand frame
(its origin and/or ``b e_i``, ``anchors``), ``x = p_f + R_f o``, has the pre-grasp position ``x_w = p* + R* o − d a``
and the approach line ``{g + s a}``, ``g = p* + R* o``. With ``z = x − x_w`` the term's potential is

``Ψ(x) = (1 − σ) ψ₁(z)``, ``σ = ½(tanh(−α_s ζ) + 1)``, ``ζ = (y₂² − r²)/r``, ``y₂ = ‖e‖``, ``e = (I − a aᵀ)(x − g)``,

``ψ₁`` of Eq. 15: off its line (``y₂ > r``) a point is drawn to its pre-grasp position and onto the line; on it
(``σ → 1``) the term lets go, and the goal attraction pulls the hand in along ``a``. ``ζ`` is ``y₂ − r`` to first
order at the switch and ``−r`` on the line (``α_s r ≥ 3`` lets go fully), and smooth everywhere: a switch on
``y₂`` itself puts a cone on the line (``∇y₂ = e/y₂`` has no limit there, the force jumps by ``α_s ψ₁ (1 − t²)``
across it), which a point held on its line by the goal chattered across, and the error control crawled (a study's
trial at 10⁻⁵ s steps, ``∂q̈/∂q`` ~ 10⁸). ``∇Ψ = (1 − σ) ∇ψ₁ + ψ₁ (α_s/r)(1 − t²) e`` (``t = tanh(−α_s ζ)``) is a
gradient field, so with the constant metric ``G = m I`` the forcing ``−G⁻¹∇Ψ`` has the
potential ``Ψ`` (an energy-decreasing forcing term under damping); as a geometry ``π = −‖ẋ‖² ∇Ψ`` it is HD2. The hand
origin alone lets go on the approach line whatever its orientation; points off the tool axis are on their lines
only when the hand is also turned to ``R*`` (a roll ``φ`` about ``a`` puts ``b e_x`` ``2b sin(φ/2)`` off its line).
Compiled as ``P_LINE``; the lines move in place when the goal changes. No term for a goal without an orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from fabricctl.fabric import codes
from fabricctl.fabric.codes import Compiled
from fabricctl.maps.basic import Offset
from fabricctl.maps.frame import FrameOffsetPoint
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import Constant, Shape, SmoothNorm

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class LinePotential(Shape):
    """``Ψ(z) = (1 − σ(y₂)) ψ₁(z)`` on ``z = x − x_w`` (module doc); ``origin = x_w``, ``point = g``, ``normal = a``
    (arrays rewritten in place on a goal update)."""

    k: float
    alpha_psi: float
    origin: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    switch_alpha: float
    r: float

    only_3d = True

    def __call__(self, z):
        psi1, dpsi1 = SmoothNorm(self.k, self.alpha_psi)(z)
        e = z + self.origin - self.point
        e = e - (e @ self.normal) * self.normal
        t = math.tanh(-self.switch_alpha * (float(e @ e) / self.r - self.r))  # ζ = (y₂² − r²)/r
        gate = 0.5 * (1.0 - t)
        dgate = self.switch_alpha * (1.0 - t * t) * psi1 / self.r
        return gate * psi1, gate * dpsi1 + dgate * e

    def compiled(self):
        pp = [self.k, self.alpha_psi, *self.origin, *self.point, *self.normal, self.switch_alpha, self.r]
        return Compiled("potential", codes.P_LINE, pp)


class ApproachParams(Params):
    axis: Literal["x", "y", "z"] = Field("z", description="the goal frame's approach axis a")
    distance: float = Field(0.15, gt=0, le=10, description="pre-grasp distance d behind the goal along −a (m)")
    anchors: list[Literal["origin", "x", "y", "z"]] = Field(
        ["origin"], min_length=1, max_length=4, description="the frame's origin and/or points b e_i on its axes "
        "(x, y: held until the roll is right)"
    )
    spread: float = Field(0.1, gt=0, le=10, description="distance b of the axis points from the origin (m)")
    m: float = Field(2.0, gt=0, le=1000, description="constant metric m (priority)")
    switch_alpha: float = Field(
        40.0, gt=0, le=1000, description="rate α_s of the line switch (1/m); α_s r ≥ 3 lets go fully"
    )
    r: float = Field(0.075, gt=0, le=10, description="radius r of the approach line where the term lets go (m)")
    k: float = Field(15.0, gt=0, le=10000, description="gradient strength of ψ₁ (Eq. 15)")
    alpha_psi: float = Field(10.0, gt=0, le=1000, description="transition rate of ∇ψ₁ (Eq. 15)")
    frame: str | None = Field(None, description="robot frame to attract; the pose target's frame if omitted")


def _line(p, R, o: np.ndarray, axis: int, d: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Goal position ``g = p* + R* o`` of point ``o``, the approach direction ``a`` and ``x_w = g − d a``."""
    R = np.asarray(R, dtype=float)
    a = R[:, axis].copy()
    g = np.asarray(p, dtype=float) + R @ o
    return g, a, g - d * a


@register
class ApproachWaypoint(TermType):
    name = "approach_waypoint"
    Params = ApproachParams
    role = "forcing"

    def place(self, p, ctx, term, layer, role, form):
        R_goal = ctx.goal_rotation()
        if R_goal is None:
            return []
        axis = _AXES[p.axis]
        frame = p.frame or ctx.goal_frame()
        placements = []
        for name in dict.fromkeys(p.anchors):
            o = np.zeros(3) if name == "origin" else p.spread * np.eye(3)[_AXES[name]]
            g, a, w = _line(ctx.goal(), R_goal, o, axis, p.distance)
            if name == "origin":
                point = ctx.point_space(frame)
            else:
                point = ctx.add_space(f"{term}/{name}", "root", FrameOffsetPoint(ctx.kinematics(), frame, o))
            offset = Offset(w.copy())
            space = ctx.add_space(f"{point}/{term}", point, offset)
            psi = LinePotential(p.k, p.alpha_psi, w, g, a, p.switch_alpha, p.r)

            def follow(goal, R, o=o, psi=psi, offset=offset):
                g, a, w = _line(goal, R, o, axis, p.distance)
                psi.origin[:], psi.point[:], psi.normal[:] = w, g, a
                offset.place(w)

            t = FabricTerm(term, layer, Constant(p.m), psi, role, form)
            ctx.on_goal(follow, offset, t)
            placements.append(Placement(space, t))
        return placements
