"""Scalar metric and potential shapes used by the term library.

A metric shape gives ``g(x)`` and ``∇g`` for an isotropic Finsler energy ``Le = g(x)‖ẋ‖²``;
a potential shape gives ``ψ₁(x)`` and ``∇ψ₁`` for an acceleration-based potential.
Radial shapes depend on ``r = ‖x‖``; 1-D shapes on the scalar ``x = x[0]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


class Shape(ABC):
    """A scalar function of position with its gradient."""

    @abstractmethod
    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]: ...

    scalar: Callable[[list[float]], tuple[float, list[float]]] | None = None
    """Optional ``(g, ∇g)`` of a point given as a list of floats (no arrays: for the plan's single terms)."""

    @classmethod
    def batch(cls, shapes: list[Shape]) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """An evaluator of ``shapes[t]`` at ``X[t]`` for all ``t`` at once: ``X (T, d) → (g (T,), ∇g (T, d))``.
        The default calls each shape; subclasses vectorise over their parameters."""

        def run(X):
            out = [sh(x) for sh, x in zip(shapes, X, strict=True)]
            return np.array([o[0] for o in out], dtype=float), np.array([o[1] for o in out], dtype=float)

        return run


def _sq(x: list[float]) -> float:
    """``‖x‖²`` of a list of floats (explicit for 3-D: no generator in the plan's hot loop)."""
    if len(x) == 3:
        return x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    return sum([v * v for v in x])


def _scaled(c: float, x: list[float]) -> list[float]:
    """``c x`` of a list of floats."""
    if len(x) == 3:
        return [c * x[0], c * x[1], c * x[2]]
    return [c * v for v in x]


def _radial(x: np.ndarray) -> tuple[float, np.ndarray]:
    r = float(np.sqrt(x @ x))
    return r, (x / r if r > 1e-12 else np.zeros_like(x))


@dataclass(frozen=True)
class Constant(Shape):
    """``g(x) = λ``."""

    value: float

    def __call__(self, x):
        return self.value, np.zeros_like(x)

    def scalar(self, x):
        return self.value, [0.0] * len(x)

    @classmethod
    def batch(cls, shapes):
        g = np.array([sh.value for sh in shapes], dtype=float)

        def run(X):
            return g, np.zeros_like(X)

        return run


@dataclass(frozen=True)
class RadialBasis(Shape):
    """Eq. 14: ``g = (m̄ − m̲) exp(−(α_m ‖x‖)²) + m̲``."""

    m_high: float
    m_low: float
    alpha_m: float

    def __call__(self, x):
        e = math.exp(-(self.alpha_m**2) * float(x @ x))
        return (self.m_high - self.m_low) * e + self.m_low, -2.0 * self.alpha_m**2 * (self.m_high - self.m_low) * e * x

    def scalar(self, x):
        e = math.exp(-(self.alpha_m**2) * _sq(x))
        c = -2.0 * self.alpha_m**2 * (self.m_high - self.m_low) * e
        return (self.m_high - self.m_low) * e + self.m_low, _scaled(c, x)


@dataclass(frozen=True)
class TanhSwitch(Shape):
    """``g = (m̄ − m̲) s(‖x‖) + m̲`` with ``s(r) = ½(tanh(−α_m (r − r₀)) + 1)``: high priority within ``r₀``.

    (Sec. IX-B prints ``tanh(+α_m(‖y‖ − r))``, which raises the priority far from the target, against the
    text around it; the sign here follows the text.)
    """

    m_high: float
    m_low: float
    alpha_m: float
    r0: float

    def __call__(self, x):
        r, u = _radial(x)
        t = math.tanh(-self.alpha_m * (r - self.r0))
        s = 0.5 * (t + 1.0)
        ds = -0.5 * self.alpha_m * (1.0 - t * t)
        return (self.m_high - self.m_low) * s + self.m_low, (self.m_high - self.m_low) * ds * u

    def scalar(self, x):
        r = math.sqrt(_sq(x))
        t = math.tanh(-self.alpha_m * (r - self.r0))
        s = 0.5 * (t + 1.0)
        c = (self.m_high - self.m_low) * (-0.5 * self.alpha_m * (1.0 - t * t))
        return (self.m_high - self.m_low) * s + self.m_low, ([c * (v / r) for v in x] if r > 1e-12 else [0.0] * len(x))


class Elementwise(Shape):
    """A 1-D shape; ``elementwise`` applies it to every coordinate of a vector of distances."""

    @abstractmethod
    def elementwise(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def __call__(self, x):
        f, df = self.elementwise(x[:1])
        return float(f[0]), df


def continued_power(c: float, p: float, y0: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``f(x) = c/x^p`` for ``x ≥ y₀``, its second-order Taylor polynomial at ``y₀`` below:
    ``f(y₀) + f'(y₀) d + ½ f''(y₀) d²``, ``d = x − y₀ < 0``. Finite for every ``x``, C², and (for ``c > 0``)
    positive and strictly decreasing on the whole line: ``f' = f'(y₀) + f''(y₀) d < f'(y₀) < 0``.
    Returns ``(f, f')``."""
    s = np.maximum(x, y0)
    f = c / s**p
    df = -p * f / s
    d = np.minimum(x - y0, 0.0)
    d2f = (p + 1.0) * (-df) / s
    return f + d * (df + 0.5 * d2f * d), df + d2f * d


def continued_power1(c: float, p: float, y0: float, x: float) -> tuple[float, float]:
    """:func:`continued_power` of one float."""
    s = x if x > y0 else y0
    f = c / s**p
    df = -p * f / s
    if x >= y0:
        return f, df
    d = x - y0
    d2f = (p + 1.0) * (-df) / s
    return f + d * (df + 0.5 * d2f * d), df + d2f * d


@dataclass(frozen=True)
class InversePower(Elementwise):
    """1-D ``f(x) = c / x^p`` (barrier metric ``k_b/x²``, limit metric ``λ/x``, barrier potential ``α_b/x⁸``),
    continued below ``y0`` by its quadratic Taylor polynomial (:func:`continued_power`): defined on every state,
    including ``x ≤ 0`` (a conservative collision sphere overlapping a wall)."""

    c: float
    p: float
    y0: float

    def elementwise(self, x):
        return continued_power(self.c, self.p, self.y0, x)

    def scalar1(self, x: float) -> tuple[float, float]:
        """``elementwise`` of one float."""
        return continued_power1(self.c, self.p, self.y0, x)


def barrier(k_b: float, alpha_b: float, power: float, y0: float) -> tuple[InversePower, InversePower]:
    """The collision barrier's metric ``k_b/y²`` and potential ``ψ₁ = α_b/y^power``, both continued below ``y0``."""
    return InversePower(k_b, 2.0, y0), InversePower(alpha_b, power, y0)


@dataclass(frozen=True)
class SmoothNorm(Shape):
    """Eq. 15: ``ψ₁ = k (‖x‖ + log(1 + exp(−2 α_ψ ‖x‖)) / α_ψ)``, ``∇ψ₁ = k tanh(α_ψ ‖x‖) x/‖x‖``."""

    k: float
    alpha_psi: float

    def __call__(self, x):
        r = float(np.sqrt(x @ x))
        a = self.alpha_psi
        psi = self.k * (r + math.log1p(math.exp(-2.0 * a * r)) / a)
        # tanh(a r)/r → a as r → 0
        scale = self.k * (math.tanh(a * r) / r if r > 1e-9 else a)
        return psi, scale * x

    def scalar(self, x):
        """Gradient only (``ψ₁`` returned as NaN)."""
        r = math.sqrt(_sq(x))
        scale = self.k * (math.tanh(self.alpha_psi * r) / r if r > 1e-9 else self.alpha_psi)
        return math.nan, _scaled(scale, x)

    @classmethod
    def batch(cls, shapes):
        """Gradients only (``ψ₁`` values are not needed by the plan; returned as NaN)."""
        k = np.array([sh.k for sh in shapes], dtype=float)
        a = np.array([sh.alpha_psi for sh in shapes], dtype=float)

        def run(X):
            r = np.sqrt(np.einsum("ti,ti->t", X, X))
            small = r <= 1e-9
            if small.any():
                rr = np.where(small, 1.0, r)
                scale = k * np.where(small, a, np.tanh(a * rr) / rr)
            else:
                scale = k * (np.tanh(a * r) / r)
            return np.full(r.shape, np.nan), scale[:, None] * X

        return run


@dataclass(frozen=True)
class InsideMargin(Elementwise):
    """1-D ``f(x) = c max(−x, 0)^p`` (``p ≥ 2``): zero with all its derivatives up to order ``p − 1`` on
    ``x ≥ 0`` (outside a barrier's margin), growing as ``c|x|^p`` inside it; ``f' = −c p max(−x, 0)^(p−1)``."""

    c: float
    p: float

    def elementwise(self, x):
        z = np.maximum(-x, 0.0)
        return self.c * z**self.p, -self.c * self.p * z ** (self.p - 1.0)

    def scalar1(self, x: float) -> tuple[float, float]:
        z = -x if x < 0.0 else 0.0
        return self.c * z**self.p, -self.c * self.p * z ** (self.p - 1.0)


def escape(k: float, c: float) -> tuple[InsideMargin, InsideMargin]:
    """The escape's metric ``c min(x, 0)²`` and potential ``ψ₁ = ½ k min(x, 0)²`` (forcing: ``ẍ = k|x|`` inside)."""
    return InsideMargin(c, 2.0), InsideMargin(0.5 * k, 2.0)


@dataclass(frozen=True)
class LimitBarrier(Elementwise):
    """Eq. 12: ``ψ = α₁/x² + α₂ log(exp(−α₃ (x − α₄)) + 1)`` on a 1-D distance ``x``; the ``α₁/x²`` barrier is
    continued below ``y0`` (:func:`continued_power`), the softplus is smooth everywhere."""

    a1: float
    a2: float
    a3: float
    a4: float
    y0: float

    def elementwise(self, x):
        z = -self.a3 * (x - self.a4)
        softplus = np.maximum(z, 0.0) + np.log1p(np.exp(-np.abs(z)))
        sigmoid = 0.5 * (1.0 + np.tanh(0.5 * z))
        b, db = continued_power(self.a1, 2.0, self.y0, x)
        return b + self.a2 * softplus, db - self.a2 * self.a3 * sigmoid

    def scalar1(self, x: float) -> tuple[float, float]:
        """Gradient of ``elementwise`` at one float (value returned as NaN)."""
        sigmoid = 0.5 * (1.0 + math.tanh(0.5 * (-self.a3 * (x - self.a4))))
        return math.nan, continued_power1(self.a1, 2.0, self.y0, x)[1] - self.a2 * self.a3 * sigmoid
