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
end is a *viable* level (the receding horizon's terminal condition): the largest ``x ≤ x_v`` from which the clock
can brake to ``x_min = σ_min²`` within one more horizon ``H`` at constant ``u = −(x − x_min)/H`` while the end
knot's ``(q', q'')`` keep every acceleration limit,

    ``x ≤ x_b = min_j (c a_j + x_min |q'_j|/(2H)) / (|q'_j|/(2H) + |q''_j|)``,

so a horizon never ends in a state from which the next one cannot slow down (without it the plan ended at
``x_v`` and a bend revealed by the next horizon could need more braking than ``H`` allows). ``X_i`` only falls
as the horizon moves on. Where no limit binds, ``σ ≡ 1``, ``u = 0``: the
robot runs the fabric as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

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
        ratio = _speed_ratio(c, self.velocity, qd)
        if ratio < math.inf:  # some joint moves
            bound = min(bound, ratio**2)
        if self.tool_speed is not None and tool_speed is not None and tool_speed > 0.0:
            bound = min(bound, (c * self.tool_speed / tool_speed) ** 2)
        return bound

    def viable(self, qd: np.ndarray, qdd: np.ndarray) -> float:
        """``x_b``: the largest clock level from which braking to ``σ_min²`` within one horizon keeps the
        acceleration limits at the fabric state ``(q', q'')`` (module docstring)."""
        return _viable(self.share, self.acceleration, self.sigma_min**2, 2.0 * self.horizon, qd, qdd)

    def step(self, dtau: float, points) -> Step:
        """A step's acceleration limits at its ``points`` ``(f, q', q'')`` (at ``τ_i + f Δ``, where
        ``x = x_i + f Δ u``): ``|x q'' + (f Δ q'' + ½ q') u| ≤ c a``, as bounds on ``u`` linear in ``x``
        (:func:`step_lines`)."""
        f, v, a = (np.array(c, dtype=float) for c in zip(*points, strict=True))
        return Step(dtau, *step_lines(dtau, f, v, a, self.share * self.acceleration))

    def _reach(self, step: Step, x_next: float) -> tuple[float, float, float]:
        """The reach ``x + uΔ ∈ [x_min, x_next]`` as ``u ≤ c_u − d x`` and ``u ≥ c_l − d x``: ``(c_u, c_l, d)``."""
        inv = 1.0 / step.dtau
        return x_next * inv, min(self.sigma_min**2, x_next) * inv, inv

    def controllable(self, step: Step, x_next: float, x_speed: float) -> float:
        """Backward step: the largest ``x ≤ x_speed`` from which some ``u`` keeps the step's limits and ends at
        ``x + u Δ ∈ [x_min, x_next]``. With the upper bounds ``u ≤ c_q − d_q x`` and the lower ``u ≥ c_p − d_p x``
        the feasible ``x`` form an interval whose top is the lowest crossing ``(c_q − c_p)/(d_q − d_p)`` over the
        pairs with ``d_q > d_p``."""
        cu, cl, d = self._reach(step, x_next)
        best = _lowest_crossing(step.cq, step.dq, step.cp, step.dp, cu, cl, d, min(x_speed, step.x_flat))
        return max(best, 0.0)

    def rate(self, x: float, step: Step, x_next: float) -> float:
        """Forward step: the largest ``u`` that keeps the step's limits from ``x`` and ends at ``x + uΔ ≤ x_next``.
        If none does (a world that changed under a fixed clock), the ``u`` of the reach ``x + uΔ ∈ [x_min, x_next]``
        with the smallest worst share of the rated accelerations (:func:`_least_violation`)."""
        cu, cl, d = self._reach(step, x_next)
        hi_a, low_a = _u_bounds(step.cq, step.dq, step.cp, step.dp, x)
        hi, low = min(hi_a, cu - d * x), max(low_a, cl - d * x)
        if low <= hi + 1e-9 * (1.0 + abs(hi)):  # x on its bound X: low = hi up to rounding
            return max(hi, low)
        return _least_violation(step.cq, step.dq, step.cp, step.dp, x, cl - d * x, cu - d * x)


@njit(cache=True, nogil=True)
def _speed_ratio(c, velocity, qd):
    """``min_j c v_j / |q'_j|`` over the joints (``|q'_j|`` at least 1e-300); ``inf`` if no joint moves."""
    if np.abs(qd).max() <= 0.0:
        return math.inf
    best = math.inf
    for j in range(qd.size):
        best = min(best, c * velocity[j] / max(abs(qd[j]), 1e-300))
    return best


@njit(cache=True, nogil=True)
def _viable(c, acceleration, x_min, two_h, qd, qdd):
    """``x_b = min_j (c a_j + x_min w_j) / (w_j + |q''_j|)``, ``w_j = |q'_j| / 2H`` (:meth:`TimeScaling.viable`)."""
    best = math.inf
    for j in range(qd.size):
        w = abs(qd[j]) / two_h
        best = min(best, (c * acceleration[j] + x_min * w) / max(w + abs(qdd[j]), 1e-300))
    return best


@njit(cache=True, nogil=True)
def step_lines(dtau, f, v, a, lim):
    """``(c_q, d_q, c_p, d_p, x_flat)`` of :class:`Step` for the rows ``α = ±q''``, ``β = ±(f Δ q'' + ½ q')``,
    ``γ = lim``: ``u ≤ γ/β − (α/β) x`` where ``β > 0``, ``u ≥`` the same where ``β < 0``, ``x ≤ γ/α`` where
    ``β = 0 < α`` (``|β|`` below 1e-9 counts as 0)."""
    k, n = v.shape
    cq, dq, cp, dp = np.empty(2 * k * n), np.empty(2 * k * n), np.empty(2 * k * n), np.empty(2 * k * n)
    nq, npl, flat = 0, 0, math.inf
    for sign in (1.0, -1.0):
        for i in range(k):
            for j in range(n):
                alpha = sign * a[i, j]
                beta = sign * (f[i] * dtau * a[i, j] + 0.5 * v[i, j])
                if beta > _TINY:
                    cq[nq], dq[nq] = lim[j] / beta, alpha / beta
                    nq += 1
                elif beta < -_TINY:
                    cp[npl], dp[npl] = lim[j] / beta, alpha / beta
                    npl += 1
                elif alpha > _TINY:
                    flat = min(flat, lim[j] / alpha)
    return cq[:nq].copy(), dq[:nq].copy(), cp[:npl].copy(), dp[:npl].copy(), flat


@njit(cache=True, nogil=True)
def _lowest_crossing(cq, dq, cp, dp, cu, cl, d, best):
    """``min(best, (c_q − c_p)/(d_q − d_p))`` over the pairs of upper and lower lines with ``d_q − d_p > 0``
    (the reach's lines ``(c_u, d)`` and ``(c_l, d)`` appended)."""
    for a in range(cq.size + 1):
        ca, da = (cq[a], dq[a]) if a < cq.size else (cu, d)
        for b in range(cp.size + 1):
            cb, db = (cp[b], dp[b]) if b < cp.size else (cl, d)
            slope = da - db
            if slope > _TINY:
                best = min(best, (ca - cb) / slope)
    return best


@njit(cache=True, nogil=True)
def _u_bounds(cq, dq, cp, dp, x):
    """``(min c_q − d_q x, max c_p − d_p x)`` of the acceleration lines at ``x``."""
    hi, low = math.inf, -math.inf
    for a in range(cq.size):
        hi = min(hi, cq[a] - dq[a] * x)
    for b in range(cp.size):
        low = max(low, cp[b] - dp[b] * x)
    return hi, low


@njit(cache=True, nogil=True)
def _least_violation(cq, dq, cp, dp, x, lo, hi):
    """``argmin_{u ∈ [lo, hi]} max(max_q (u − U_q)/c_q, max_p (L_p − u)/|c_p|)``, ``U_q = c_q − d_q x``,
    ``L_p = c_p − d_p x``: each term is a row's acceleration over its limit, as a share of the limit, less 1
    (``β u + α x − γ = β (u − U_q)`` and ``β/γ = 1/c_q``). The maximum is convex in ``u``: golden-section search."""
    if hi <= lo:
        return hi

    def worst(u):
        w = -math.inf
        for a in range(cq.size):
            w = max(w, (u - (cq[a] - dq[a] * x)) / abs(cq[a]))
        for b in range(cp.size):
            w = max(w, ((cp[b] - dp[b] * x) - u) / abs(cp[b]))
        return w

    g = 0.5 * (math.sqrt(5.0) - 1.0)
    a, b = lo, hi
    c, e = b - g * (b - a), a + g * (b - a)
    fc, fe = worst(c), worst(e)
    for _ in range(80):
        if fc <= fe:
            b, e, fe = e, c, fc
            c = b - g * (b - a)
            fc = worst(c)
        else:
            a, c, fc = c, e, fe
            e = a + g * (b - a)
            fe = worst(e)
    return 0.5 * (a + b)


@dataclass(frozen=True)
class Step:
    """One step's acceleration limits as bounds on ``u``: ``u ≤ c_q − d_q x``, ``u ≥ c_p − d_p x``, ``x ≤ x_flat``."""

    dtau: float
    cq: np.ndarray
    dq: np.ndarray
    cp: np.ndarray
    dp: np.ndarray
    x_flat: float
