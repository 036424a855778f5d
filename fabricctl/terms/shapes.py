"""Scalar metric and potential shapes used by the term library.

A metric shape gives ``g(x)`` and ``∇g`` for an isotropic Finsler energy ``Le = g(x)‖ẋ‖²``;
a potential shape gives ``ψ₁(x)`` and ``∇ψ₁`` for an acceleration-based potential.
Radial shapes depend on ``r = ‖x‖``; 1-D shapes on the scalar ``x = x[0]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fabricctl.fabric import codes
from fabricctl.fabric.codes import Compiled


class Shape(ABC):
    """A scalar function of position with its gradient, and its compiled form for the flat plan."""

    only_3d: ClassVar[bool] = False
    """The compiled form reads three coordinates."""

    @abstractmethod
    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]: ...

    def compiled(self) -> Compiled | None:
        """The kernel kind and parameter row of this shape (``fabric/codes.py``, run by ``fabric/kernels.py``);
        ``None``: none, the plan evaluates the term's subtree with the tree's code."""
        return None


def smoothstep(t):
    """``S(t) = 3t² − 2t³`` for ``t ∈ [0, 1]`` (floats or arrays): 0 and 1 at the ends with zero slope there, the C¹
    switch of the smooth gates, ramps and weights (``S'(t) = 6t(1 − t)``)."""
    return t * t * (3.0 - 2.0 * t)


def _radial(x: np.ndarray) -> tuple[float, np.ndarray]:
    r = float(np.sqrt(x @ x))
    return r, (x / r if r > 1e-12 else np.zeros_like(x))


@dataclass(frozen=True)
class Constant(Shape):
    """``g(x) = λ``."""

    value: float

    def __call__(self, x):
        return self.value, np.zeros_like(x)

    def compiled(self):
        return Compiled("metric", codes.M_CONSTANT, [self.value])


@dataclass(frozen=True)
class RadialBasis(Shape):
    """Eq. 14: ``g = (m̄ − m̲) exp(−(α_m ‖x‖)²) + m̲``."""

    m_high: float
    m_low: float
    alpha_m: float

    def __call__(self, x):
        e = math.exp(-(self.alpha_m**2) * float(x @ x))
        return (self.m_high - self.m_low) * e + self.m_low, -2.0 * self.alpha_m**2 * (self.m_high - self.m_low) * e * x

    def compiled(self):
        return Compiled("metric", codes.M_RBF, [self.m_high, self.m_low, self.alpha_m])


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

    def compiled(self):
        return Compiled("metric", codes.M_TANH, [self.m_high, self.m_low, self.alpha_m, self.r0])


class Elementwise(Shape):
    """A 1-D shape; ``elementwise`` applies it to every coordinate of a vector of distances."""

    reach: float = math.inf
    """``f = f' = 0`` for every ``x ≥ reach`` (a shape of compact support; ``inf``: none)."""

    @abstractmethod
    def elementwise(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def __call__(self, x):
        f, df = self.elementwise(x[:1])
        return float(f[0]), df


def continued_power(c: float, p: float, y0: float, x: np.ndarray, order: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``f(x) = c/x^p`` for ``x ≥ y₀``, its Taylor polynomial at ``y₀`` below, ``d = x − y₀ < 0``: of second
    order ``f(y₀) + f'(y₀) d + ½ f''(y₀) d²`` (C², and for ``c > 0`` positive and strictly decreasing on the whole
    line: ``f' = f'(y₀) + f''(y₀) d < f'(y₀) < 0``), or of first order (``order=1``) ``f(y₀) + f'(y₀) d`` (C¹,
    decreasing with the bounded slope ``f' = f'(y₀)`` below ``y₀``: ``|f'| ≤ p c/y₀^(p+1)`` everywhere).
    Returns ``(f, f')``."""
    s = np.maximum(x, y0)
    f = c / s**p
    df = -p * f / s
    d = np.minimum(x - y0, 0.0)
    if order == 1:
        return f + d * df, df + 0.0 * d
    d2f = (p + 1.0) * (-df) / s
    return f + d * (df + 0.5 * d2f * d), df + d2f * d


@dataclass(frozen=True)
class InversePower(Elementwise):
    """1-D ``f(x) = c / x^p`` (barrier metric ``k_b/x²``, limit metric ``λ/x``, barrier potential ``α_b/x⁸``),
    continued below ``y0`` by its quadratic Taylor polynomial (:func:`continued_power`; ``linear``: its linear
    one, of bounded slope): defined on every state, including ``x ≤ 0`` (a conservative collision sphere
    overlapping a wall)."""

    c: float
    p: float
    y0: float
    linear: bool = False

    def elementwise(self, x):
        return continued_power(self.c, self.p, self.y0, x, 1 if self.linear else 2)

    def compiled(self):
        return Compiled("1d", codes.INV_POWER, [self.c, self.p, self.y0, 1.0 if self.linear else 0.0, 0.0])


def barrier(k_b: float, alpha_b: float, power: float, y0: float,
            linear: bool = False) -> tuple[InversePower, InversePower]:  # fmt: skip
    """The collision barrier's metric ``k_b/y²`` and potential ``ψ₁ = α_b/y^power``, both continued below ``y0``
    (``linear``: by their first-order Taylor polynomials)."""
    return InversePower(k_b, 2.0, y0, linear), InversePower(alpha_b, power, y0, linear)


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

    def compiled(self):
        return Compiled("potential", codes.P_SMOOTHNORM, [self.k, self.alpha_psi])


@dataclass(frozen=True)
class Level(Elementwise):
    """1-D ``f(x) = c`` (a constant metric in a bank of 1-D terms)."""

    c: float

    def elementwise(self, x):
        return np.full_like(x, self.c, dtype=float), np.zeros_like(x, dtype=float)

    def compiled(self):
        return Compiled("1d", codes.LEVEL, [self.c, 0.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Deadband(Elementwise):
    """1-D ``ψ = (k/α) [log(1 + e^{α(x − w)}) + log(1 + e^{α(−x − w)})]``: flat (``|ψ'| < k e^{−α(w − |x|)}``) within
    ``w`` of 0, slope ``±k`` beyond it; ``ψ' = k [σ(α(x − w)) − σ(α(−x − w))]``, odd and smooth (σ the logistic)."""

    k: float
    alpha: float
    width: float

    def elementwise(self, x):
        zp, zm = self.alpha * (x - self.width), self.alpha * (-x - self.width)
        soft = np.logaddexp(0.0, zp) + np.logaddexp(0.0, zm)
        return self.k * soft / self.alpha, self.k * (0.5 * np.tanh(0.5 * zp) - 0.5 * np.tanh(0.5 * zm))

    def compiled(self):
        return Compiled("1d", codes.DEADBAND, [self.k, self.alpha, self.width, 0.0, 0.0])


@dataclass(frozen=True)
class ArcNorm(Shape):
    """Eq. 15 on the arc length of a chord: ``ψ = ψ₁(s(‖x‖))``, ``s(r) = c asin(r/c)`` up to ``r_c = u_c c``, then
    continued linearly with slope ``s'(r_c) = 1/√(1 − u_c²)``; ``∇ψ = k tanh(α_ψ s) s'(r) x/r``.

    For a point ``a`` from a frame's origin whose goal is rotated by ``θ`` about an axis normal to it the chord is
    ``r = 2a sin(θ/2)``: with ``c = 2a``, ``s = aθ`` and the torque is ``k a tanh(α_ψ aθ)`` — not the vanishing
    ``k a tanh(·) cos(θ/2)`` of ``SmoothNorm`` on the chord — up to ``θ_c = 2 asin(u_c)``."""

    k: float
    alpha_psi: float
    chord: float
    u_c: float = 0.995
    """``θ_c = 2 asin(u_c) ≈ 168°``, slope cap ``1/√(1 − u_c²) ≈ 10`` (chosen on mb_train.yaml's tuning part)."""

    def arc(self, r: float) -> tuple[float, float]:
        """``(s(r), s'(r))``."""
        c, uc = self.chord, self.u_c
        u = min(r / c, uc)
        slope = 1.0 / math.sqrt(1.0 - u * u)
        if r <= c * uc:
            return c * math.asin(u), slope
        return c * math.asin(uc) + (r - c * uc) * slope, slope

    def __call__(self, x):
        r = float(np.sqrt(x @ x))
        a = self.alpha_psi
        s, ds = self.arc(r)
        psi = self.k * (s + math.log1p(math.exp(-2.0 * a * s)) / a)
        scale = self.k * ds * (math.tanh(a * s) / r if r > 1e-9 else a)
        return psi, scale * x

    def compiled(self):
        return Compiled("potential", codes.P_ARC, [self.k, self.alpha_psi, self.chord, self.u_c])


@dataclass(frozen=True)
class InsideMargin(Elementwise):
    """1-D ``f(x) = c z^p``, ``z = max(h − x, 0)`` (``p ≥ 2``, ``h = offset``, 0: the margin's edge): zero with all
    its derivatives up to order ``p − 1`` on ``x ≥ h`` (outside a barrier's margin, or ``h`` beyond it), growing as
    ``c z^p`` below; ``f' = −c p z^(p−1)``.

    With a ``pole`` ``d > 0``: ``f = c z^p/(1 − z/d)``, which grows without bound as ``z → d``
    (``df/dz = c z^(p−1) (p (1 − z/d) + z/d)/(1 − z/d)²``), continued linearly from ``z_c = 0.99 d`` (finite on
    every state; ``f'`` there ``≈ 10⁴ c p z_c^(p−1)``)."""

    c: float
    p: float
    pole: float = 0.0
    offset: float = 0.0

    @property
    def reach(self) -> float:
        return self.offset

    def elementwise(self, x):
        z = np.maximum(self.offset - x, 0.0)
        if self.pole <= 0.0:
            return self.c * z**self.p, -self.c * self.p * z ** (self.p - 1.0)
        zc = 0.99 * self.pole
        s = np.minimum(z, zc)
        w = 1.0 - s / self.pole
        f = self.c * s**self.p / w
        df = self.c * s ** (self.p - 1.0) * (self.p * w + s / self.pole) / (w * w)
        return f + df * (z - s), -df

    def compiled(self):
        kind = codes.INSIDE_MARGIN if self.offset == 0.0 else codes.HELD_MARGIN  # the kernels' zero test: x ≥ 0
        return Compiled("1d", kind, [self.c, self.p, self.pole, self.offset, 0.0])


def escape(k: float, c: float, pole: float = 0.0, hold: float = 0.0) -> tuple[InsideMargin, InsideMargin]:
    """The escape's metric ``c min(x − h, 0)²`` and potential ``ψ₁ = ½ k min(x − h, 0)²`` (forcing: ``ẍ = k|x − h|``
    below ``h``; ``h = hold``, 0: the margin's edge), with a ``pole`` (``> 0``) ``ψ₁ = ½ k z²/(1 − z/d)``: unbounded
    at ``z = h − x = d`` (``InsideMargin``)."""
    return InsideMargin(c, 2.0, 0.0, hold), InsideMargin(0.5 * k, 2.0, pole, hold)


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

    def compiled(self):
        return Compiled("1d", codes.LIMIT_BARRIER, [self.a1, self.a2, self.a3, self.a4, self.y0])
