"""The barrier of a moving obstacle: the static barrier of the obstacle where it is now, for the robot's own
approach (a geometry), and a damper of the relative approach, for the obstacle's (a force).

On the distance ``y = d(φ(q), t)`` of a sphere–obstacle pair (``maps/shapes.SpheresToMovingShapes``) the relative
approach ``ẏ = ṙ + u`` is the robot's ``ṙ = J q̇`` plus the obstacle's ``u = ∂d/∂t = −nᵀv``, and the curvature
term ``J̇q̇ = c_r + c_o`` likewise (``c_o = 0`` at ``v = a = 0``). With the metric ``M = 2 s(ẏ) w(y) G_b(y)``,
``s`` a C¹ gate on the relative approach (:meth:`MovingBarrier.gate`: a step, the static barriers' gate, would make
``q̈`` jump wherever a sphere rides along an obstacle at ``ẏ ≈ 0`` — the state the damper leads to — and the error
control crawl) and ``ρ = [ṙ < 0] ṙ²`` the term puts into the channels

- geometry ``(M, M (ρ ψ₁' − c_o))`` and energy ``(M, ρ (w G_b)' − M c_o)``: after the pullback (which adds
  ``M J̇q̇``) the static barrier ``ÿ = −[ṙ < 0] ṙ² ψ₁'(y)`` of the obstacle frozen at its current pose (its policy
  gated on the robot's own approach), HD2 in ``q̇``;
- forcing ``(0, M (β(y) min(ẏ, 0) + c_o))``: ``ÿ = −β(y) ẏ`` while ``ẏ < 0``, a damper of the relative approach,
  ``β = β_max (1 − 3t² + 2t³)``, ``t = clip(y/R, 0, 1)`` (C¹, zero beyond the reach ``R``), and the obstacle's
  curvature term.

What holds: the execution law energizes only the HD2 part, so its coefficients
``α = −q̇ᵀ(M π + f)/(q̇ᵀ M q̇)`` stay bounded as ``q̇ → 0`` (with the relative barrier in them they grow as
``1/‖q̇‖``: an obstacle coming at a resting arm then stops it in finite time, a stiff end). In the obstacle's frame
the damper never adds energy (``ẏ · (−β ẏ) ≤ 0``) and, followed, brings the relative approach to rest
(``ẏ → 0``, the sphere moving away with the obstacle's normal speed ``|u| ≤ ‖v‖``, no faster) within ``|ẏ|/β``
of travel; in the world's frame it is a force (it must be: an obstacle coming at a resting arm has to make it
move). ``w`` (C¹) fades the pair out between ``y = 0`` and ``y = −D``: deeper, the link's real geometry overlaps the
obstacle (a contact MuJoCo judges) and a barrier can neither prevent nor undo it — pushing a link through an
obstacle that sweeps across it only spins the arm up. Every demand is bounded, ``|ÿ| ≤ c ṙ² + β_max |ẏ|``
(``ψ₁``, ``G_b`` continued linearly below ``y_c``, ``|ψ₁'| ≤ c``, ``terms/collision.py``), so a collision the arm
cannot evade is a finite state MuJoCo judges.

Compiled form (the flat plan, ``plan_term = "moving"``): :meth:`MovingBarrier.compiled` encodes the term as one
row (``fabric/codes.encode_moving``: its metric's and potential's 1-D codes and ``β_max, R, D, v_g``), which
``kernels.moving_leaf`` evaluates per pair — these same formulas — on the map's ``(y, ẏ, ṙ, c_o)``
(``maps/shapes.SpheresToMovingShapes``; ``ṙ = ẏ + nᵀv``, ``c_o = J̇q̇ − c_r``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabricctl.fabric import codes
from fabricctl.fabric.spec import Spec
from fabricctl.fabric.tree import Channels, Term
from fabricctl.maps.shapes import SpheresToMovingShapes
from fabricctl.terms.shapes import InversePower, smoothstep


@dataclass
class MovingBarrier(Term):
    """The barrier ``(G_b, ψ₁)`` and the approach damper ``(β_max, R)`` on the pairs of ``distances`` (module
    docstring)."""

    name: str
    layer: str
    metric: InversePower
    potential: InversePower
    distances: SpheresToMovingShapes
    damping: float
    reach: float
    depth: float
    gate_speed: float
    plan_term = "moving"

    def compiled(self) -> np.ndarray | None:
        """The row ``kernels.moving_leaf`` evaluates (``codes.encode_moving``); ``None`` if a shape has no compiled
        form (the plan then runs :meth:`evaluate`)."""
        return codes.encode_moving(self.metric, self.potential, self.damping, self.reach, self.depth,
                                   self.gate_speed)  # fmt: skip

    def gain(self, y: np.ndarray) -> np.ndarray:
        """``β(y) = β_max (1 − 3t² + 2t³)``, ``t = clip(y/R, 0, 1)``."""
        t = np.clip(y / self.reach, 0.0, 1.0)
        return self.damping * (1.0 - smoothstep(t))

    def weighted_metric(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(w G_b, (w G_b)')`` with ``w = 3t² − 2t³``, ``t = clip(1 + y/D, 0, 1)``: 1 outside the obstacle,
        0 deeper than ``D`` inside it."""
        g, dg = self.metric.elementwise(y)
        t = np.clip(1.0 + y / self.depth, 0.0, 1.0)
        w = smoothstep(t)
        dw = np.where((t > 0.0) & (t < 1.0), 6.0 * t * (1.0 - t) / self.depth, 0.0)
        return w * g, dw * g + w * dg

    def gate(self, xd: np.ndarray) -> np.ndarray:
        """``s(ẏ) = 3t² − 2t³``, ``t = clip(−ẏ/v_g, 0, 1)``: 0 while the pair does not approach, 1 from ``ẏ = −v_g``."""
        return smoothstep(np.clip(-xd / self.gate_speed, 0.0, 1.0))

    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> Channels:
        r = xd - self.distances.time_rate()
        c_o = self.distances.obstacle_curvature
        g, dg = self.weighted_metric(x)
        _, dpsi = self.potential.elementwise(x)
        M = 2.0 * self.gate(xd) * g
        rr = np.where(r < 0.0, r * r, 0.0)
        return Channels(
            geometry=Spec(M, M * (rr * dpsi - c_o)),
            energy=Spec(M, rr * dg - M * c_o),
            forcing=Spec(np.zeros_like(M), M * (np.minimum(xd, 0.0) * self.gain(x) + c_o)),
        )

    def energy_value(self, x: np.ndarray, xd: np.ndarray) -> float:
        """``Le = Σ s(ẏ) w G_b(y) [ṙ < 0] ṙ²``: the robot's share (the energy the channels carry)."""
        g, _ = self.weighted_metric(x)
        r = xd - self.distances.time_rate()
        return float(np.sum(self.gate(xd) * g * np.where(r < 0.0, r * r, 0.0)))
