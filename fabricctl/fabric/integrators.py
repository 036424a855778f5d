"""Integrators for ``q̈ = a(q, q̇)``: explicit Euler, classical RK4, and RK4 with error control (``rk43``).

``rk43`` is classical RK4 with an embedded third-order solution that costs no extra evaluation: with the
first-same-as-last stage ``k₅ = a(q₁, q̇₁)`` (the next step's ``k₁``), the weights ``(1/6, 1/3, 1/3, 0, 1/6)``
satisfy the four order conditions of order three, so ``y₄ − y₃ = h/6 (k₄ − k₅)`` estimates the local error of
the third-order solution (an upper bound for RK4's). Steps whose scaled error exceeds 1, or whose stages
overflow, are rejected and retried shorter; the solution propagated is RK4's, so where no step is rejected
``rk43`` reproduces fixed-step RK4 bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

Accel = Callable[[np.ndarray, np.ndarray], np.ndarray]


def euler(a: Accel, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``q ← q + dt q̇``, ``q̇ ← q̇ + dt a(q, q̇)``."""
    qdd = a(q, qd)
    return q + dt * qd, qd + dt * qdd


def rk4(a: Accel, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Fourth-order Runge–Kutta on the first-order system ``(q, q̇)' = (q̇, a(q, q̇))``."""
    return _rk4(a, q, qd, dt, a(q, qd))[:2]


def _rk4(a: Accel, q, qd, dt, k1v):
    """RK4 from ``k₁ = (q̇, k1v)``; also returns ``k₃``'s velocity and ``k₄``'s acceleration. A stage's velocity
    ``q̇ + c k_v`` is the next stage's ``k_q``."""
    x, k2q = _kernel(_stage, q, qd, qd, k1v, 0.5 * dt)
    k2v = a(x, k2q)
    x, k3q = _kernel(_stage, q, k2q, qd, k2v, 0.5 * dt)
    k3v = a(x, k3q)
    x, k4q = _kernel(_stage, q, k3q, qd, k3v, dt)
    k4v = a(x, k4q)
    q1, qd1 = _kernel(_combine, q, qd, dt / 6.0, qd, k2q, k3q, k4q, k1v, k2v, k3v, k4v)
    return q1, qd1, k4q, k4v


def _kernel(fn, *args):
    """``fn``'s compiled form; where a result is not finite, its NumPy form again (``fn.py_func``), so that an
    overflow or invalid operation raises or warns as ``np.errstate`` says (the two agree bit for bit)."""
    out = fn(*args)
    return out[:-1] if out[-1] else fn.py_func(*args)[:-1]


@njit(cache=True, nogil=True)
def _stage(q, kq, qd, kv, c):
    """A stage's state ``(q + c k_q, q̇ + c k_v)`` and whether it is finite."""
    x, v = q + c * kq, qd + c * kv
    return x, v, np.isfinite(x).all() and np.isfinite(v).all()


@njit(cache=True, nogil=True)
def _combine(q, qd, c, k1q, k2q, k3q, k4q, k1v, k2v, k3v, k4v):
    """RK4's ``(q + c (k₁ + 2k₂ + 2k₃ + k₄), q̇ + c (…))`` with ``c = dt/6``, and whether it is finite."""
    q1, qd1 = q + c * (k1q + 2 * k2q + 2 * k3q + k4q), qd + c * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q1, qd1, np.isfinite(q1).all() and np.isfinite(qd1).all()


@njit(cache=True, nogil=True)
def _errors(h, k4q, qd1, k4v, a1, q, qd, atol, rtol):
    """``rk43``'s largest scaled errors of ``q`` and ``q̇`` (:class:`ErrorControl`), and whether they are finite."""
    eq = (h / 6.0) * np.abs(k4q - qd1) / (atol + rtol * np.abs(q))
    ev = (h / 6.0) * np.abs(k4v - a1) / (atol + rtol * np.abs(qd))
    e = np.array([eq.max(), ev.max()])
    return e, np.isfinite(eq).all() and np.isfinite(ev).all()


INTEGRATORS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {"euler": euler, "rk4": rk4}
"""The fixed-step methods (``rk43`` is :class:`ErrorControl`)."""


class StepTooSmall(RuntimeError):
    """The error control asked for a step below the minimum: the state is stiffer than the method can follow."""


@dataclass(frozen=True)
class ErrorControl:
    """Adaptive ``rk43`` steps: error ``eᵢ = |y₄ − y₃|ᵢ / (atol + rtol·|yᵢ|)`` over ``y = (q, q̇)``, scaled by the
    state the step starts from (so a runaway cannot accept itself); accepted if ``max eᵢ ≤ 1``. The next step is
    ``h·min(grow, max(shrink, 0.9·e^(−1/4)))``, never above ``max_dt``, and never shorter after an accepted step.
    What is left of a span between one and two steps is taken in two equal halves (a step and a sliver would put
    two knots a sliver apart, where the interpolant's third derivative is the noise of ``q''`` over the sliver).
    A stage that overflows counts as ``e = ∞``."""

    atol: float = 1e-4
    rtol: float = 1e-3
    max_dt: float = 0.005
    min_dt: float = 1e-8
    grow: float = 4.0
    shrink: float = 0.2

    def advance(self, a: Accel, q, qd, a0, t_end: float, h: float):
        """Integrate from ``(q, q̇)`` at time 0 (``a0 = a(q, q̇)``) to ``t_end`` with steps ≤ ``max_dt``.

        Returns ``(knots, a_end, h_next, rejected)``: the accepted states ``[(t, q, q̇, q̈), …]`` from 0 to
        ``t_end`` inclusive, ``a`` at the end (for the next call), the step to try next and the number of
        rejected steps. An accepted step never shortens the next one. Raises :class:`StepTooSmall` below
        ``min_dt``."""
        knots = [(0.0, q, qd, a0)]
        t, rejected = 0.0, 0
        h = min(h, self.max_dt)
        while t < t_end:
            rest = t_end - t
            step = rest if rest <= h else (0.5 * rest if rest < 2.0 * h else h)
            last = step == rest
            e, out = self._try(a, q, qd, a0, step)
            factor = self.grow if e == 0.0 else min(self.grow, max(self.shrink, 0.9 * e**-0.25))
            if e <= 1.0:
                q, qd, a0 = out
                t = t_end if last else t + step
                knots.append((t, q, qd, a0))
                h = min(self.max_dt, max(h, step * factor))
            else:
                rejected += 1
                h = step * factor
                if h < self.min_dt:
                    raise StepTooSmall(f"step below min_dt={self.min_dt:g} s at t+{t:.6f} s (scaled error {e:.3g})")
        return knots, a0, h, rejected

    def _try(self, a: Accel, q, qd, a0, h):
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                q1, qd1, k4q, k4v = _rk4(a, q, qd, h, a0)
                a1 = a(q1, qd1)
                (eq, ev), = _kernel(_errors, h, k4q, qd1, k4v, a1, q, qd, self.atol, self.rtol)
                e = max(float(eq), float(ev))
        except (FloatingPointError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError):
            return np.inf, None
        if not np.isfinite(e):
            return np.inf, None
        return e, (q1, qd1, a1)
