"""The rated-limit filter between the reference and the robot: what the robot is sent.

The clock (``fabric/time_scaling.py``) keeps the reference within the rated speeds, accelerations and jerks on the
world it planned on. A world that changes under it (an obstacle nearer than predicted, a goal moved) can ask for
more than the robot can do: the clock ``σ`` is continuous, so ``q̈ = σ² q'' + σ̇ q'`` cannot follow a ``q''`` that
jumped on a re-plan, and a real robot's interface refuses such a command (libfranka's discontinuity reflexes).
What the robot is sent is then the nearest rated motion. Sample by sample (times ``t_k``, ``Δ = t_k − t_{k−1}``)
the filter passes the reference ``(q_r, q̇_r, q̈_r)`` through unchanged while it keeps the ratings and the filter is
on it (a run that keeps them is the reference bit for bit); otherwise it tracks the reference within them,

    ``a_d = q̈_r + ω² (q_r − q_c⁻ − q̇_c⁻ Δ) + 2ω (q̇_r − q̇_c⁻)``,
    ``q̈_c = clip(a_d, max(−A, q̈_c⁻ − JΔ), min(A, q̈_c⁻ + JΔ))``, also within ``(±V − q̇_c⁻)/Δ`` where that leaves
    an interval, per joint,
    ``q_c = q_c⁻ + q̇_c⁻ Δ + ½ q̈_c Δ²``, ``q̇_c = q̇_c⁻ + q̈_c Δ``,

a critically damped tracker whose acceleration and jerk (``1 ms`` differences, as the judge takes them) never
exceed the ratings ``A`` and ``J``, and rejoins the reference once within ``ε_q``, ``ε_v`` of it with the
reference's sample itself within the ratings. Constants a priori, on no split: ``ω = 20 /s`` (the time constant
50 ms is ten times the 4 ms the rated jerk needs to swing the rated acceleration, so the jerk bound barely delays
the tracker; the runner's own tracking gains are ``ω² = 400``, ``2ω = 40``), ``ε_q = 10⁻⁵ rad``,
``ε_v = 10⁻⁴ rad/s`` (a rejoin moves the command by at most these). Every sample it changes is counted
(``limited``): on a static world none should be — the clock keeps the ratings there."""

from __future__ import annotations

import numpy as np
from numba import njit

OMEGA, EPS_Q, EPS_V = 20.0, 1e-5, 1e-4


class RateLimiter:
    """The filter of the module docstring for the rated ``velocity``, ``acceleration`` and ``jerk`` (none:
    unbounded), applied to samples at increasing times."""

    def __init__(self, velocity: np.ndarray, acceleration: np.ndarray, jerk: np.ndarray | None = None):
        n = len(acceleration)
        self.bounds = np.stack([np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float),
                                np.full(n, np.inf) if jerk is None else np.asarray(jerk, dtype=float)])  # fmt: skip
        self.q, self.v, self.a = np.zeros(n), np.zeros(n), np.zeros(n)
        self._state = np.array([-np.inf, 0.0, 0.0])  # last time, on the reference (1/0), samples changed

    @property
    def limited(self) -> int:
        """How many samples so far differ from the reference."""
        return int(self._state[2])

    def __call__(self, times: np.ndarray, Q: np.ndarray, V: np.ndarray, A: np.ndarray):
        """The commanded ``(q, q̇, q̈)`` at ``times`` for the reference samples ``Q, V, A`` (rows; rewritten in
        place where the filter departs from them)."""
        times = np.asarray(times, dtype=float)
        if times.size and not (times[0] > self._state[0] and np.all(np.diff(times) > 0)):
            raise ValueError(f"the command is sampled at increasing times; got {times[0]:g} after {self._state[0]:g}")
        _limit(times, Q, V, A, self.bounds, self._state, self.q, self.v, self.a,
               OMEGA, EPS_Q, EPS_V)  # fmt: skip
        return Q, V, A


@njit(cache=True, nogil=True)
def _within(a, a_prev, dt, bounds):
    """Whether the acceleration ``a`` and its change from ``a_prev`` over ``dt`` keep the ratings."""
    for j in range(a.shape[0]):
        if abs(a[j]) > bounds[1, j] or abs(a[j] - a_prev[j]) > bounds[2, j] * dt:
            return False
    return True


@njit(cache=True, nogil=True)
def _limit(times, Q, V, A, bounds, state, q, v, a, omega, eps_q, eps_v):
    """The filter over the rows (module docstring): rows it departs from rewritten in place; ``state`` and the
    command ``q``, ``v``, ``a`` carried over."""
    rows, n = Q.shape
    for k in range(rows):
        t = times[k]
        dt = t - state[0]
        if state[0] == -np.inf:  # the first sample: the reference's, its acceleration within the rating
            q[:], v[:] = Q[k], V[k]
            for j in range(n):
                a[j] = min(max(A[k, j], -bounds[1, j]), bounds[1, j])
            on = bool(np.all(a == A[k]))
        elif state[1] == 1.0 and _within(A[k], a, dt, bounds):
            q[:], v[:], a[:] = Q[k], V[k], A[k]
            on = True
        else:
            on = _within(A[k], a, dt, bounds)  # the reference's sample may follow the last command
            for j in range(n):
                want = A[k, j] + omega * omega * (Q[k, j] - q[j] - v[j] * dt) + 2.0 * omega * (V[k, j] - v[j])
                lo = max(-bounds[1, j], a[j] - bounds[2, j] * dt)
                hi = min(bounds[1, j], a[j] + bounds[2, j] * dt)
                lo_v, hi_v = (-bounds[0, j] - v[j]) / dt, (bounds[0, j] - v[j]) / dt
                if max(lo, lo_v) <= min(hi, hi_v):
                    lo, hi = max(lo, lo_v), min(hi, hi_v)
                acc = min(max(want, lo), hi)
                q[j] += v[j] * dt + 0.5 * acc * dt * dt
                v[j] += acc * dt
                a[j] = acc
                if abs(Q[k, j] - q[j]) > eps_q or abs(V[k, j] - v[j]) > eps_v:
                    on = False
            if on:  # rejoined: the reference's sample itself
                q[:], v[:], a[:] = Q[k], V[k], A[k]
        if not on:
            Q[k], V[k], A[k] = q, v, a
            state[2] += 1.0
        state[0], state[1] = t, 1.0 if on else 0.0
