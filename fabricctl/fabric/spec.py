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
    """Natural-form spec ``M ẍ + f = 0``; a 1-D ``M`` stands for the diagonal matrix ``diag(M)``."""

    M: np.ndarray
    f: np.ndarray

    def dense(self) -> np.ndarray:
        return np.diag(self.M) if self.M.ndim == 1 else self.M

    @staticmethod
    def zero(n: int) -> Spec:
        return Spec(np.zeros((n, n)), np.zeros(n))

    @staticmethod
    def policy(M: np.ndarray, pi: np.ndarray) -> Spec:
        """Policy form ``[M, π]`` as the natural spec ``(M, −M π)``."""
        return Spec(M, -(M * pi if M.ndim == 1 else M @ pi))

    def __add__(self, other: Spec) -> Spec:
        if self.M.ndim == other.M.ndim:
            return Spec(self.M + other.M, self.f + other.f)
        return Spec(self.dense() + other.dense(), self.f + other.f)

    def pull(self, J: np.ndarray, Jdqd: np.ndarray) -> Spec:
        """Pullback through a map with Jacobian ``J`` and curvature term ``J̇q̇``."""
        if self.M.ndim == 1:
            MJ = self.M[:, None] * J
            return Spec(J.T @ MJ, J.T @ (self.f + self.M * Jdqd))
        MJ = self.M @ J
        return Spec(J.T @ MJ, J.T @ (self.f + self.M @ Jdqd))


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
