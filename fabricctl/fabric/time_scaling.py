"""Execution within rated limits by time scaling: the fabric runs unchanged in its own time ``τ``; the robot
follows its path on a clock ``σ = dτ/dt ∈ (0, 1]``, planned ahead over the fabric's own future (TOPP).

With ``q' = dq/dτ``, ``q'' = d²q/dτ²``, ``q''' = d³q/dτ³`` (the fabric's path), ``x = σ²``, ``u = dx/dτ = 2σ̇`` and
``v = du/dτ`` the robot's reference is

    ``q̇ = σ q'``,   ``q̈ = x q'' + ½ u q'``,   ``d q̈/dt = σ (x q''' + 3/2 u q'' + ½ v q')``,

the same path (so path consistency, stability and the fabric's energy behaviour hold exactly, in ``τ``) at a
speed the robot can make. The limits (``c`` a safety share below 1):

    ``x ≤ x_v = min(1, (c v_j/|q'_j|)², (c v_tool/‖ẋ'_tool‖)²)``,   ``|x q''_j + ½ u q'_j| ≤ c a_j``,
    ``|σ (x q'''_j + 3/2 u q''_j + ½ v q'_j)| ≤ c j_j``.

Two passes on the fabric's accepted steps ``τ_0 < τ_1 < …``, the limits kept at five points of each step.

*Plan* (second order, TOPP-RA: Pham & Pham 2018): with ``u`` constant on each step, a backward pass gives the
largest *controllable* ``X_i``: the largest ``x_i ≤ min(x_v, x_j)`` from which some ``u`` keeps
``|x q'' + ½ u q'| ≤ c_p a`` on the step and lands in ``x_{i+1} ≤ X_{i+1}`` (a two-variable linear programme,
solved exactly as the lowest crossing of its lower and upper ``u``-bounds), with ``x_j`` the level at which the
fabric's own jerk ``x^{3/2}|q'''|`` is ``c_p j`` and ``c_p`` the planning share, below ``c``. The path is known
only a horizon ahead, so ``X`` at the horizon's end is a *viable* level (the receding horizon's terminal
condition): the largest ``x ≤ x_v`` from which the clock can brake to ``x_min = σ_min²`` within one more horizon
``H`` at constant ``u = −(x − x_min)/H`` while the end knot's ``(q', q'')`` keep every acceleration limit,

    ``x ≤ x_b = min_j (c_p a_j + x_min |q'_j|/(2H)) / (|q'_j|/(2H) + |q''_j|)``,

so a horizon never ends in a state from which the next one cannot slow down. ``X_i`` only falls as the horizon
moves on.

*Execution* (third order): ``u`` is continuous and piecewise linear in ``τ`` (``v`` constant on a step, so ``x`` is
quadratic in ``τ`` and, in real time, ``σ̈ = ½ v σ``: :func:`clock1`); the forward pass (:meth:`TimeScaling.slope`)
takes on each step the largest ``v`` within the plan (``x ≤ X``, ``u`` at most the plan's rate, a braking window:
the clock can still brake under ``X`` ahead) that keeps the rated acceleration and jerk at the checked points and
``x ≥ σ_min²``. The gap ``c − c_p`` is its room to ramp ``u`` at the rated jerk where the plan would jump it. A step
where no ``v`` keeps the ratings gives up the jerk, then the accelerations (counted). Guarantees: speed at the knots
(``x ≤ X ≤ x_v``), acceleration and jerk at the checked points of every step that keeps its limits; the receding
horizon's viability is the plan's (the execution tracks it, it is not proved to stay within it). Where no limit
binds, ``σ ≡ 1``, ``u = 0``: the robot runs the fabric as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

_TINY = 1e-9


@dataclass(frozen=True)
class TimeScaling:
    velocity: np.ndarray
    acceleration: np.ndarray
    tool_speed: float | None = None
    jerk: np.ndarray | None = None
    """Rated jerk (none: the jerk is not bounded)."""
    share: float = 0.9
    plan: float = 0.6
    """The acceleration share the backward pass plans ``X`` with (below ``share``): the forward pass's jerk-limited
    ``u`` lags the plan's piecewise-constant one, and the difference is its room to follow."""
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

    def jerk_bound(self, qddd: np.ndarray) -> float:
        """``x_j = min(1, (c_p j_j/|q'''_j|)^{2/3})`` over a step's points ``q'''`` (rows): the fabric's own jerk at
        the clock, ``σ³ |q'''| = x^{3/2} |q'''|``, within the planning share ``c_p`` of the rating, so the plan slows
        down ahead of a fast change of ``q''`` (a barrier, a gate) and leaves the rest to ``u``'s terms."""
        if self.jerk is None:
            return 1.0
        r = np.max(np.abs(qddd) / self.jerk)
        return 1.0 if r <= self.plan else float((self.plan / r) ** (2.0 / 3.0))

    def viable(self, qd: np.ndarray, qdd: np.ndarray) -> float:
        """``x_b``: the largest clock level from which braking to ``σ_min²`` within one horizon keeps the
        acceleration limits at the fabric state ``(q', q'')`` (module docstring)."""
        return _viable(self.plan, self.acceleration, self.sigma_min**2, 2.0 * self.horizon, qd, qdd)

    def step(self, dtau: float, points) -> Step:
        """A step's acceleration limits at its ``points`` ``(f, q', q'')`` (at ``τ_i + f Δ``, where
        ``x = x_i + f Δ u``): ``|x q'' + (f Δ q'' + ½ q') u| ≤ c a``, as bounds on ``u`` linear in ``x``
        (:func:`step_lines`)."""
        f, v, a = (np.array(c, dtype=float) for c in zip(*points, strict=True))
        return Step(dtau, *step_lines(dtau, f, v, a, self.plan * self.acceleration))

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
        """The plan's rate: the largest constant ``u`` that keeps the step's limits (at the planning share) from ``x``
        and ends at ``x + uΔ ≤ x_next``.
        If none does (a world that changed under a fixed clock), the ``u`` of the reach ``x + uΔ ∈ [x_min, x_next]``
        with the smallest worst share of the rated accelerations (:func:`_least_violation`)."""
        cu, cl, d = self._reach(step, x_next)
        hi_a, low_a = _u_bounds(step.cq, step.dq, step.cp, step.dp, x)
        hi, low = min(hi_a, cu - d * x), max(low_a, cl - d * x)
        if low <= hi + 1e-9 * (1.0 + abs(hi)):  # x on its bound X: low = hi up to rounding
            return max(hi, low)
        return _least_violation(step.cq, step.dq, step.cp, step.dp, x, cl - d * x, cu - d * x)

    @cached_property
    def window(self) -> float:
        """The fabric time ``τ`` ahead the braking window looks: the rated acceleration's swing ``2 c a`` at
        the jerk left over the plan's share, ``(c − c_p) j`` (with ``σ ≤ 1``): ``2c/(c − c_p)`` ramps ``a_j/j_j``."""
        if self.jerk is None:
            return 0.0
        return 2.0 * self.share / (self.share - self.plan) * float(np.max(self.acceleration / self.jerk))

    def slope(self, x: float, u: float, dtau: float, points, bounds: tuple[float, float, float], target: float,
              line: tuple[np.ndarray, np.ndarray, float]):  # fmt: skip
        """Forward step of the clock: ``v = du/dτ`` on a step of length ``Δ`` from ``(x, u)``
        (``x(s) = x + u s + ½ v s²``, ``u(s) = u + v s``); ``bounds = (X, x_v, h')``: the planned and the speed bound
        of its end, the next step's length. The limits, at the step's ``points`` ``(f, q', q'', q''')`` (rows), each
        an interval of ``v``: ``|x q'' + ½ u q'| ≤ c a``; the jerk ``|σ (x q''' + 3/2 u q'' + ½ v q')| ≤ c j`` as
        ``|…| ≤ c j/σ̄``, with ``σ̄² = x(f)`` at the largest ``v`` the accelerations and ``x_v`` allow (``x(f)`` grows
        with ``v``: an upper bound of ``σ`` for every ``v`` chosen below it); ``x ≥ x_f``,
        ``x_f = min(σ_min², X, x + min(u, 0)Δ)``, on the whole step and on the next one at constant ``u``
        (``x(Δ) + u(Δ) h' ≥ x_f``: the next step need not bend ``u`` up sharply to stay above it); ``x(Δ) ≤ x_v``.
        Within them the largest ``v`` at most the plan's: the reach ``x(Δ) ≤ X``, ``u(Δ) ≤ target`` (the plan's
        rate) and the braking window ``line = (s, X_s, V)``: the clock braking at ``|du/dτ| = V`` from the step's
        end stays under ``X_s`` at the knots ``s`` ahead (linear in ``v``; :func:`braking_window`) — the lowest
        ``v`` of the limits if the plan asks for less. If the limits admit no ``v``, the jerk, then the
        accelerations are given up (``|u(Δ)|`` stays below the largest rate any ``x ≤ x_v`` allows at the end).
        Returns ``(v, level)``: 0 the plan kept, 1 the limits only, 2 without the jerk, 3 only the floor and
        ``x_v``."""
        f, qd, qdd, qddd = points
        X, x_speed, h_next = bounds
        lim_a, lim_j, _ = self.budgets
        return _slope(x, u, dtau, f, qd, qdd, qddd, X, x_speed, h_next, target, line[0], line[1], line[2], lim_a,
                      lim_j, self.sigma_min**2)  # fmt: skip

    @cached_property
    def budgets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c a, c j, (c − c_p) j)``: the executed acceleration and jerk limits and the jerk the plan leaves for
        the braking window (``∞`` without a jerk rating)."""
        if self.jerk is None:  # unbounded (not 0 · ∞ where the plan's share is the executed one)
            unbounded = np.full(self.acceleration.shape, math.inf)
            return self.share * self.acceleration, unbounded, unbounded
        return self.share * self.acceleration, self.share * self.jerk, (self.share - self.plan) * self.jerk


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


@njit(cache=True, nogil=True)
def _interval(k0, k1, limit):
    """``(hi, lo)``: the ``v`` with ``|k0 + k1 v| ≤ limit`` elementwise (rows ``(m, n)``, ``limit`` ``(m, n)``; an
    entry with ``k1 ≈ 0`` bounds no ``v``; the interval is empty, ``(−∞, ∞)``, if such an entry is over its limit)."""
    hi, lo, bounded = math.inf, -math.inf, False
    for p in range(k0.shape[0]):
        for j in range(k0.shape[1]):
            c0, c1, lim = k0[p, j], k1[p, j], limit[p, j]
            if abs(c1) > _TINY:
                a, b = (lim - c0) / c1, (-lim - c0) / c1
                hi = min(hi, max(a, b))
                lo = max(lo, min(a, b))
                bounded = True
            elif abs(c0) > lim * (1.0 + 1e-9):
                return -math.inf, math.inf
    return (hi, lo) if bounded else (math.inf, -math.inf)


@njit(cache=True, nogil=True)
def _floor(x, u, dtau, floor):
    """The least ``v`` with ``x + u s + ½ v s² ≥ floor`` for every ``s ∈ [0, Δ]`` (``x ≥ floor``): the maximum over
    ``s`` of ``2(floor − x − u s)/s²``, at ``s_c = 2(x − floor)/(−u)`` (value ``u²/(2(x − floor))``) if ``u < 0`` and
    ``s_c ≤ Δ``, else at ``s = Δ``. Then ``σ > 0`` on the step and it ends."""
    if u < 0.0 and 2.0 * (x - floor) <= -u * dtau:
        return u * u / (2.0 * max(x - floor, _TINY))
    return 2.0 * (floor - x - u * dtau) / (dtau * dtau)


@njit(cache=True, nogil=True)
def _brake(x, u, dtau, s, X, v):
    """The largest ``v'`` after which the clock can still brake under the bound ahead: the hardest braking from the
    step's end, ``x_b(s) = x(Δ) + u(Δ) s − ½ v s²`` (``|du/dτ| ≤ v``), at most ``X_k`` at every knot ``s_k`` of the
    window (``s_0 = 0``: the reach ``x(Δ) ≤ X_0``). Each knot is linear in ``v'``:
    ``v' ≤ (X_k − x − u(Δ + s_k) + ½ v s_k²)/(½Δ² + Δ s_k)``."""
    best = math.inf
    for k in range(s.size):
        room = X[k] - x - u * (dtau + s[k])
        if s[k] > 0.0:
            room += 0.5 * v * s[k] * s[k]
        best = min(best, room / (0.5 * dtau * dtau + dtau * s[k]))
    return best


@njit(cache=True, nogil=True)
def _slope(x, u, dtau, f, qd, qdd, qddd, X, x_speed, h_next, target, s_w, X_w, V, lim_a, lim_j, x_min):
    """:meth:`TimeScaling.slope` compiled (``lim_a = c a``, ``lim_j = c j``, ``x_min = σ_min²``)."""
    m, n = qd.shape
    x0, xv = np.empty((m, n)), np.empty((m, n))
    ka0, ka1, kj0, kj1 = np.empty((m, n)), np.empty((m, n)), np.empty((m, n)), np.empty((m, n))
    la, lj = np.empty((m, n)), np.empty((m, n))
    for p in range(m):
        d = f[p] * dtau
        for j in range(n):
            x0[p, j], xv[p, j] = x + u * d, 0.5 * d * d
            ka0[p, j] = x0[p, j] * qdd[p, j] + 0.5 * u * qd[p, j]
            ka1[p, j] = xv[p, j] * qdd[p, j] + 0.5 * d * qd[p, j]
            kj0[p, j] = x0[p, j] * qddd[p, j] + 1.5 * u * qdd[p, j]
            kj1[p, j] = xv[p, j] * qddd[p, j] + 1.5 * d * qdd[p, j] + 0.5 * qd[p, j]
            la[p, j] = lim_a[j]
    inv = 1.0 / (0.5 * dtau * dtau)
    r_speed = (x_speed - x - u * dtau) * inv
    acc_hi, acc_lo = _interval(ka0, ka1, la)
    v_top = min(acc_hi if acc_hi >= acc_lo else math.inf, r_speed)  # (acc_hi < acc_lo: none keeps a)
    for p in range(m):
        for j in range(n):
            xt = x0[p, j] + xv[p, j] * v_top if xv[p, j] > 0.0 else x0[p, j]
            lj[p, j] = lim_j[j] / math.sqrt(max(max(xt, x0[p, j]), _TINY))
    jerk_hi, jerk_lo = _interval(kj0, kj1, lj)
    # the floor x_f = min(σ_min², X) of this step, not above x + min(u, 0) Δ: where X was below σ_min² the last step
    # ended under a floor that has since risen, still falling, and x ≥ x_f would ask v ~ u²/(2(x − x_f))
    # (a clock thrown from σ_min² to 1 in one step; tests/test_jerk.py); the last step's terminal condition keeps
    # x + uΔ ≥ its floor, and the next-step condition below then bends u up towards 0 at a finite v
    floor = min(x_min, X, x + min(u, 0.0) * dtau)
    low = max(_floor(x, u, dtau, floor), (floor - x - u * (dtau + h_next)) / (0.5 * dtau * dtau + dtau * h_next))
    plan = min((X - x - u * dtau) * inv, (target - u) / dtau, _brake(x, u, dtau, s_w, X_w, V))
    u_cap = math.inf  # |u(Δ)| ≤ u_cap: beyond it no x ≤ x_v keeps the end's accelerations (kept when they are given up)
    for j in range(n):
        w = abs(qd[m - 1, j])
        if w > _TINY:
            u_cap = min(u_cap, 2.0 * (lim_a[j] + x_speed * abs(qdd[m - 1, j])) / w)
    free_hi, free_lo = (u_cap - u) / dtau, (-u_cap - u) / dtau
    for level in range(1, 4):
        if level == 1:
            hi, lo = min(acc_hi, jerk_hi), max(acc_lo, jerk_lo)
        elif level == 2:
            hi, lo = acc_hi, acc_lo
        else:
            hi, lo = math.inf, -math.inf
        hi, lo = min(hi, free_hi, r_speed), max(lo, free_lo, low)
        if lo <= hi + 1e-9 * (1.0 + abs(hi)):
            v = max(min(hi, plan), lo)
            return v, (0 if level == 1 and v <= plan + 1e-9 * (1.0 + abs(plan)) else level)
    return max(r_speed, low), 3


@njit(cache=True, nogil=True)
def braking_window(tau, X, V, i, n, window, lim_j):
    """The braking window at knot ``i``: the knots ``k ≥ i`` within ``window`` of ``τ_i`` (at least one step) as
    ``(τ_k − τ_i, X_k)``, and ``V = min_kj l_j/(|q'_kj| √X_k)`` over them, the slope ``|du/dτ|`` a jerk budget
    ``l_j`` (``lim_j``) allows where ``q'`` is largest ahead (``½ V |q'| σ ≤ ½ l``). Taken at ``τ_i`` alone it is
    unbounded from rest (``q' = 0``), and a clock that ramped ``u`` while ``q'`` was small could not bring it down at
    the rated jerk once ``½ u q'`` grew (``tests/test_jerk.py``). The knots themselves, not the least slope of ``X``
    over them: a bound that dips for a step and comes back (a fabric at rest whose ``q''`` flips) does not brake a
    clock that lies far below it (``tests/test_jerk.py``)."""
    k, Vb = i, math.inf
    while True:
        xk = math.sqrt(max(X[k], 1e-12))
        for j in range(V.shape[1]):
            w = abs(V[k, j])
            if w > 1e-12:
                Vb = min(Vb, lim_j[j] / (w * xk))
        if not (k + 1 < n and (k == i or tau[k] - tau[i] < window)):
            break
        k += 1
    return tau[i : k + 1] - tau[i], X[i : k + 1], Vb


@njit(cache=True, nogil=True)
def clock1(sigma, sigma_dot, c, s):
    """``(σ, σ̇, τ − τ_i)`` a real time ``s`` into a step that starts at ``(σ_i, σ̇_i)`` with ``du/dτ = 2c``: in real
    time ``σ̈ = c σ`` (``u = 2σ̇`` and ``du/dt = σ du/dτ``), so ``σ = σ_i C + σ̇_i s S₁``,
    ``τ − τ_i = σ_i s S₁ + σ̇_i s² S₂`` with ``C = cosh ωs``, ``S₁ = sinh(ωs)/(ωs)``, ``S₂ = (cosh ωs − 1)/(ωs)²``,
    ``ω² = c`` (``cos``, ``sin`` for ``c < 0``; their series near ``ωs = 0``)."""
    z = c * s * s
    w = math.sqrt(abs(z))
    if w < 1e-4:
        cw, s1, s2 = 1.0 + 0.5 * z, 1.0 + z / 6.0, 0.5 + z / 24.0
    elif z > 0.0:
        half = math.sinh(0.5 * w)
        cw, s1, s2 = math.cosh(w), math.sinh(w) / w, 2.0 * half * half / (w * w)
    else:
        half = math.sin(0.5 * w)
        cw, s1, s2 = math.cos(w), math.sin(w) / w, 2.0 * half * half / (w * w)
    return sigma * cw + sigma_dot * s * s1, sigma * c * s * s1 + sigma_dot * cw, sigma * s * s1 + sigma_dot * s * s * s2


@njit(cache=True, nogil=True)
def clock(sigma, sigma_dot, c, s):
    """:func:`clock1` elementwise: arrays ``(σ, σ̇, τ − τ_i)``."""
    sig, sd, tau = np.empty(s.size), np.empty(s.size), np.empty(s.size)
    for k in range(s.size):
        sig[k], sd[k], tau[k] = clock1(sigma[k], sigma_dot[k], c[k], s[k])
    return sig, sd, tau


@njit(cache=True, nogil=True)
def duration(sigma, sigma_dot, c, h, sigma_end):
    """The real time the step takes to advance ``τ`` by ``h`` (:func:`clock1`): Newton on ``τ(s) = h``
    (``dτ/ds = σ > 0``), kept in the bracket it narrows, from the trapezoid ``2h/(σ_i + σ_{i+1})``."""
    lo, hi = 0.0, math.inf
    s = 2.0 * h / (sigma + sigma_end)
    for _ in range(100):
        sig, _, tau = clock1(sigma, sigma_dot, c, s)
        err = tau - h
        if abs(err) <= 1e-13 * h:
            break
        if err > 0.0:
            hi = s
        else:
            lo = s
        nxt = s - err / sig if sig > 0.0 else -1.0
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi) if hi < math.inf else 2.0 * s
        s = nxt
    return s


@dataclass(frozen=True)
class Step:
    """One step's acceleration limits as bounds on ``u``: ``u ≤ c_q − d_q x``, ``u ≥ c_p − d_p x``, ``x ≤ x_flat``."""

    dtau: float
    cq: np.ndarray
    dq: np.ndarray
    cp: np.ndarray
    dp: np.ndarray
    x_flat: float
