"""Spectral semi-sprays (specs) in natural form and their algebra.

A natural-form spec ``(M, f)`` on a space X stands for the equation ``M ẍ + f = 0``.
A policy-form spec ``[M, π]`` (``ẍ = π``) is the natural spec ``(M, −M π)``.
Specs sum as ``(M1 + M2, f1 + f2)`` and pull back through ``x = φ(q)`` as
``(Jᵀ M J, Jᵀ (f + M J̇q̇))``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Spec:
    """Natural-form spec ``M ẍ + f = 0``."""

    M: np.ndarray
    f: np.ndarray

    @staticmethod
    def zero(n: int) -> Spec:
        return Spec(np.zeros((n, n)), np.zeros(n))

    @staticmethod
    def policy(M: np.ndarray, pi: np.ndarray) -> Spec:
        """Policy form ``[M, π]`` as the natural spec ``(M, −M π)``."""
        return Spec(M, -M @ pi)

    def __add__(self, other: Spec) -> Spec:
        return Spec(self.M + other.M, self.f + other.f)

    def pull(self, J: np.ndarray, Jdqd: np.ndarray) -> Spec:
        """Pullback through a map with Jacobian ``J`` and curvature term ``J̇q̇``."""
        MJ = self.M @ J
        return Spec(J.T @ MJ, J.T @ (self.f + self.M @ Jdqd))

    def accel(self) -> np.ndarray:
        """Resolved acceleration ``ẍ = −M⁺ f`` (pseudo-inverse where ``M`` is singular)."""
        return -solve(self.M, self.f)


def solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``M⁻¹ b`` for a symmetric positive semi-definite ``M``: Cholesky where ``M`` is well conditioned,
    the pseudo-inverse (minimum-norm least squares) where it is (nearly) singular."""
    try:
        L = np.linalg.cholesky(M)
        d = np.abs(np.diag(L))
        if d.min() > 1e-6 * d.max():
            return np.linalg.solve(L.T, np.linalg.solve(L, b))
    except np.linalg.LinAlgError:
        pass
    return np.linalg.pinv(M, rcond=1e-10, hermitian=True) @ b
