"""Execution within rated limits by time scaling: the fabric runs unchanged in its own time ``τ``; the robot
follows its path on a clock ``σ = dτ/dt ∈ (0, 1]``, planned ahead over the fabric's own future (TOPP).

With ``q' = dq/dτ``, ``q'' = d²q/dτ²`` (the fabric's state and acceleration), ``x = σ²`` and ``u = dx/dτ = 2σ̇``
the robot's reference is

    ``q̇ = σ q'``,   ``q̈ = x q'' + ½ u q'``,

the same path (so path consistency, stability and the fabric's energy behaviour hold exactly, in ``τ``) at a
speed the robot can make. The limits are linear in ``(x, u)``:

    ``x ≤ x_v = min(1, (c v_j/|q'_j|)², (c v_tool/‖ẋ'_tool‖)²)``,   ``|x q''_j + ½ u q'_j| ≤ c a_j``

(``c`` a safety share below 1). On the fabric's accepted steps ``τ_0 < τ_1 < …`` with ``u`` constant on each
(``x_{i+1} = x_i + u_i Δ_i``, so ``σ̇ = u/2`` is constant and ``σ`` linear in real time), the acceleration
limit is kept at five points of each step. As in TOPP-RA (Pham & Pham 2018), a backward pass gives the largest
*controllable* ``X_i``: the largest ``x_i`` from which some ``u`` keeps every limit on the step and lands in
``x_{i+1} ≤ X_{i+1}`` (a two-variable linear programme, solved exactly as the lowest crossing of its lower and
upper ``u``-bounds);
the forward pass takes the largest such ``u``. The path is known only a horizon ahead, so ``X`` at the horizon's
end is ``x_v``, and ``X_i`` only falls as the horizon moves on. Where no limit binds, ``σ ≡ 1``, ``u = 0``: the
robot runs the fabric as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_TINY = 1e-9


@dataclass(frozen=True)
class TimeScaling:
    velocity: np.ndarray
    acceleration: np.ndarray
    tool_speed: float | None = None
    share: float = 0.9
    horizon: float = 0.3
    """The fabric time ``τ`` (s) planned ahead: enough to brake from the rated speeds at the rated accelerations."""
    sigma_min: float = 0.02
    """The clock never stops: ``x ≥ σ_min²`` unless the speed limit asks for less."""

    def speed_bound(self, qd: np.ndarray, tool_speed: float | None = None) -> float:
        """``x_v = min(1, (c v_j/|q'_j|)², (c v_tool/‖ẋ'_tool‖)²)`` at the fabric velocity ``q'``."""
        c, bound = self.share, 1.0
        vq = np.abs(qd)
        if vq.max() > 0.0:
            bound = min(bound, float(np.min(c * self.velocity / np.maximum(vq, 1e-300))) ** 2)
        if self.tool_speed is not None and tool_speed is not None and tool_speed > 0.0:
            bound = min(bound, (c * self.tool_speed / tool_speed) ** 2)
        return bound

    def _rows(self, dtau, points, x_next):
        """The step's limits as rows ``α x + β u ≤ γ``: the acceleration at each of its ``points`` ``(f, q', q'')``
        (at ``τ_i + f Δ``, where ``x = x_i + f Δ u``), and ``x_{i+1} ∈ [x_min, X_{i+1}]``."""
        lim = self.share * self.acceleration
        alpha, beta, gamma = [], [], []
        for f, v, a in points:
            b = f * dtau * a + 0.5 * v
            alpha += [a, -a]
            beta += [b, -b]
            gamma += [lim, lim]
        x_min = min(self.sigma_min**2, x_next)
        alpha.append([1.0, -1.0])
        beta.append([dtau, -dtau])
        gamma.append([x_next, -x_min])
        return np.concatenate(alpha), np.concatenate(beta), np.concatenate(gamma)

    def controllable(self, dtau, points, x_next: float, x_speed: float) -> float:
        """Backward step: the largest ``x ∈ [0, x_speed]`` from which some ``u`` keeps the step's limits and ends
        at ``x + u Δ ≤ x_next``. Each row with ``β > 0`` bounds ``u ≤ c_q − d_q x``, with ``β < 0`` ``u ≥ c_p −
        d_p x``; the set of ``x`` is ``[0, X]`` (``x = 0, u = 0`` keeps every limit) with ``X`` the lowest
        crossing ``(c_q − c_p)/(d_q − d_p)`` where ``d_q > d_p``."""
        alpha, beta, gamma = self._rows(dtau, points, x_next)
        best = x_speed
        flat = np.abs(beta) <= _TINY
        if flat.any():  # α x ≤ γ
            fa, fg = alpha[flat], gamma[flat]
            pos = fa > _TINY
            if pos.any():
                best = min(best, float(np.min(fg[pos] / fa[pos])))
        up, lo = beta > _TINY, beta < -_TINY
        cq, dq = gamma[up] / beta[up], alpha[up] / beta[up]
        cp, dp = gamma[lo] / beta[lo], alpha[lo] / beta[lo]
        slope = dq[:, None] - dp[None, :]
        gap = cq[:, None] - cp[None, :]
        binding = slope > _TINY
        if binding.any():
            best = min(best, float(np.min(gap[binding] / slope[binding])))
        return max(best, 0.0)

    def rate(self, x: float, dtau, points, x_next: float) -> tuple[float, bool]:
        """Forward step: the largest ``u`` that keeps the step's limits from ``x`` and ends at ``x + uΔ ≤ x_next``,
        and whether it keeps them all (if none does, the one that keeps the speed limit and is nearest to
        keeping the accelerations)."""
        alpha, beta, gamma = self._rows(dtau, points, x_next)
        rhs = gamma - alpha * x
        up, lo = beta > _TINY, beta < -_TINY
        hi = float(np.min(rhs[up] / beta[up])) if up.any() else math.inf
        low = float(np.max(rhs[lo] / beta[lo])) if lo.any() else -math.inf
        if low <= hi + 1e-9 * (1.0 + abs(hi)):  # x on its bound X: low = hi up to rounding
            return max(hi, low), True
        reach_hi, reach_lo = (x_next - x) / dtau, (min(self.sigma_min**2, x_next) - x) / dtau
        return min(max(0.5 * (low + hi), reach_lo), reach_hi), False
