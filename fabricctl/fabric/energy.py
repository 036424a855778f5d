"""Finsler energies and energization.

An isotropic Finsler energy ``Le = s(ẋ) g(x) ‖ẋ‖²`` (``s`` an HD0 velocity gate, piecewise constant) has
energy tensor ``Me = ∂²Le/∂ẋ² = 2 s g I`` and curvature term
``fe = ∂ẋx Le ẋ − ∂x Le = s (2 ẋ (∇g·ẋ) − ‖ẋ‖² ∇g)``.

The energization coefficient of an acceleration ``a`` with respect to an energy spec ``(Me, fe)`` is
``α = −ẋᵀ(Me a + fe) / (ẋᵀ Me ẋ)``; ``ẍ = a + α ẋ`` then conserves ``Le`` because
``dLe/dt = ẋᵀ(Me ẍ + fe) = 0``. (The paper's Eq. 1 prints the bracket with the opposite sign;
``tests/test_fabric_properties.py`` shows this sign is the energy-conserving one.)
"""

from __future__ import annotations

import numpy as np

from fabricctl.fabric.spec import Spec

_TINY = 1e-12


def isotropic_energy(g: float, grad_g: np.ndarray, xd: np.ndarray, gate: float = 1.0) -> Spec:
    """Energy spec ``(Me, fe)`` of ``Le = gate · g(x) ‖ẋ‖²``."""
    n = xd.shape[0]
    s = gate * g
    Me = 2.0 * s * np.eye(n)
    fe = gate * (2.0 * xd * (grad_g @ xd) - (xd @ xd) * grad_g)
    return Spec(Me, fe)


def energization(a: np.ndarray, xd: np.ndarray, energy: Spec) -> float:
    """Coefficient ``α`` such that ``ẍ = a + α ẋ`` conserves the energy with spec ``(Me, fe)``."""
    denom = xd @ energy.M @ xd
    if denom <= _TINY:
        return 0.0
    return float(-(xd @ (energy.M @ a + energy.f)) / denom)


def bending_term(pi: np.ndarray, xd: np.ndarray, energy: Spec) -> np.ndarray:
    """Zero-work bending force ``f_f = Pe(−Me π − fe)`` with ``Pe = Me (Me⁻¹ − ẋẋᵀ/(ẋᵀ Me ẋ))`` (Eq. 2)."""
    Me = energy.M
    R = np.linalg.pinv(Me, hermitian=True) - np.outer(xd, xd) / max(xd @ Me @ xd, _TINY)
    return Me @ R @ (-Me @ pi - energy.f)
