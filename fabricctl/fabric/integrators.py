"""Integrators for ``q̈ = a(q, q̇)``: explicit Euler (1 ms in the paper) and classical RK4 (10 ms)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Accel = Callable[[np.ndarray, np.ndarray], np.ndarray]


def euler(a: Accel, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``q ← q + dt q̇``, ``q̇ ← q̇ + dt a(q, q̇)``."""
    qdd = a(q, qd)
    return q + dt * qd, qd + dt * qdd


def rk4(a: Accel, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Fourth-order Runge–Kutta on the first-order system ``(q, q̇)' = (q̇, a(q, q̇))``."""
    k1q, k1v = qd, a(q, qd)
    k2q, k2v = qd + 0.5 * dt * k1v, a(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
    k3q, k3v = qd + 0.5 * dt * k2v, a(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
    k4q, k4v = qd + dt * k3v, a(q + dt * k3q, qd + dt * k3v)
    return (
        q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q),
        qd + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v),
    )


INTEGRATORS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {"euler": euler, "rk4": rk4}
