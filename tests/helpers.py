"""Shared numerical helpers for the tests: finite differences of maps and energies."""

from __future__ import annotations

import numpy as np


def fd_jacobian(fun, y: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(y.shape[0]):
        e = np.zeros_like(y)
        e[i] = h
        cols.append((fun(y + e) - fun(y - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def check_map(task_map, y: np.ndarray, yd: np.ndarray, tol_j: float = 1e-6, tol_c: float = 1e-5) -> None:
    """``J`` equals ∂φ/∂y and ``J̇ẏ`` equals d/dt (J(y + t ẏ) ẏ) at t = 0, by central differences."""
    _, J, Jdyd = task_map(y, yd)
    J_fd = fd_jacobian(lambda z: task_map(z, yd)[0], y)
    np.testing.assert_allclose(J, J_fd, atol=tol_j, rtol=1e-6)
    h = 1e-6
    Jp = task_map(y + h * yd, yd)[1]
    Jm = task_map(y - h * yd, yd)[1]
    np.testing.assert_allclose(Jdyd, (Jp - Jm) @ yd / (2 * h), atol=tol_c, rtol=1e-5)


def euler_lagrange(L, q: np.ndarray, qd: np.ndarray, h: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """``M = ∂²L/∂q̇²`` and ``f = ∂q̇q L q̇ − ∂q L`` of a Lagrangian ``L(q, q̇)`` by central differences."""
    n = q.shape[0]

    def dL_dqd(qq, vv):
        return fd_jacobian(lambda v: np.atleast_1d(L(qq, v)), vv, h)[0]

    M = fd_jacobian(lambda v: dL_dqd(q, v), qd, h)
    mixed = fd_jacobian(lambda z: dL_dqd(z, qd), q, h)  # ∂/∂q of ∂L/∂q̇
    dL_dq = fd_jacobian(lambda z: np.atleast_1d(L(z, qd)), q, h)[0]
    return M.reshape(n, n), mixed @ qd - dL_dq
