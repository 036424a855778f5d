"""Execution within rated limits by time scaling: the fabric runs unchanged in its own time ``τ``; the robot
follows it on a slower clock ``σ = dτ/dt ∈ [σ_min, 1]``.

With ``q' = dq/dτ`` and ``q'' = d²q/dτ²`` the fabric's state and acceleration, the robot's reference is
``q̇ = σ q'``, ``q̈ = σ² q'' + σ̇ q'``: the same path (so path consistency, stability and the energy behaviour
of the fabric hold exactly, in ``τ``) at a speed the robot can make. Over each control interval of length ``h``
the clock moves linearly, ``σ(t) = σ_k + σ̇_k (t − t_k)``, so the reference velocity is continuous, and
``Δτ = σ_k h + ½ σ̇_k h²``. The clock aims at

    ``σ* = min(1, c v_j/|q'_j|, c v_tool/‖ẋ'_tool‖, √(c a_j/|q''_j|))``  (``c`` a safety share below 1),

the largest clock that keeps every joint speed (``|q'_j|`` looked ahead to ``|q'_j + q''_j T|``), the tool speed
and the fabric's own acceleration ``σ² q''`` within the limits, reached with time constant ``T``; ``σ̇`` is then
kept, where the state allows, inside the interval where ``|σ² q''_j + σ̇ q'_j| ≤ c a_j`` for every joint. An
interval that ends with ``σ|q'_j| > c v_j`` is integrated once more with ``σ̇`` lowered to end on the limit.
Where no limit binds, ``σ ≡ 1``, ``σ̇ = 0`` and the robot runs the fabric as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimeScaling:
    velocity: np.ndarray
    acceleration: np.ndarray
    tool_speed: float | None = None
    share: float = 0.9
    time_constant: float = 0.02
    sigma_min: float = 0.02

    def target(self, qd: np.ndarray, qdd: np.ndarray, tool_speed: float | None = None) -> float:
        """``σ*`` at the fabric state ``(q', q'')`` (``tool_speed = ‖ẋ'_tool‖``); the joint speeds are taken as
        the larger of ``|q'|`` and ``|q' + q'' T|``, where they are headed within the clock's time constant."""
        c = self.share
        s = 1.0
        vq = np.maximum(np.abs(qd), np.abs(qd + qdd * self.time_constant))
        if vq.max() > 0.0:
            s = min(s, float(np.min(c * self.velocity / np.maximum(vq, 1e-300))))
        if self.tool_speed is not None and tool_speed is not None and tool_speed > 0.0:
            s = min(s, c * self.tool_speed / tool_speed)
        aq = np.abs(qdd)
        if aq.max() > 0.0:
            s = min(s, math.sqrt(float(np.min(c * self.acceleration / np.maximum(aq, 1e-300)))))
        return max(s, self.sigma_min)

    def speed_clock(self, qd: np.ndarray) -> float:
        """The largest clock with ``σ|q'_j| ≤ c v_j`` for every joint: the check at an interval's end, where the
        runner repeats an interval with a slower clock if it ended above it."""
        vq = np.abs(qd)
        if vq.max() <= 0.0:
            return 1.0
        return min(1.0, float(np.min(self.share * self.velocity / np.maximum(vq, 1e-300))))

    def rate(self, sigma: float, qd: np.ndarray, qdd: np.ndarray, h: float, tool_speed: float | None = None) -> float:
        """``σ̇`` for the next interval of length ``h`` from clock ``σ``, with ``σ + σ̇ h ∈ [σ_min, 1]``."""
        goal = self.target(qd, qdd, tool_speed)
        if goal >= 1.0 and sigma >= 1.0:
            return 0.0
        rate = (goal - sigma) / max(self.time_constant, h)
        # keep |σ² q''_j + σ̇ q'_j| ≤ c a_j where the interval of σ̇ it allows is not empty
        lo, hi = -math.inf, math.inf
        for v, a, amax in zip(qd, qdd, self.share * self.acceleration, strict=True):
            if abs(v) < 1e-12:
                continue
            b1, b2 = (-amax - sigma * sigma * a) / v, (amax - sigma * sigma * a) / v
            lo, hi = max(lo, min(b1, b2)), min(hi, max(b1, b2))
        if lo <= hi:
            rate = min(max(rate, lo), hi)
        return (min(max(sigma + rate * h, self.sigma_min), 1.0) - sigma) / h
