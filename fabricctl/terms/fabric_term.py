"""The one fabric term every YAML term type instantiates.

A term pairs an isotropic Finsler energy ``Le = s_m(ẋ) g(x) ‖ẋ‖²`` with an acceleration-based potential ``ψ₁``
(``s_m`` an optional velocity gate). Its role and the fabric form decide the channels it feeds:

- geometric form, role ``geometry``: policy ``π = −s_p(ẋ) ‖ẋ‖² ∇ψ₁`` (HD2) in the geometry channel with
  metric ``Me``; ``(Me, fe)`` in the energy channel.
- geometric form, role ``forcing``: policy ``π = −∇ψ₁`` in the forcing channel with metric ``Me``;
  ``(Me, fe)`` in the energy channel. Its potential ``ψ`` has ``∇ψ = Me ∇ψ₁``.
- Lagrangian form (either role): Euler–Lagrange of ``L = Le − ψ``: ``(Me, fe)`` in the geometry and energy
  channels and the force ``∇ψ = 2 g(x) ∇ψ₁`` (ungated metric) in the forcing channel — the classical
  mechanical system the geometric form is compared against (paper Sec. VIII, App. A).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from fabricctl.fabric.energy import isotropic_energy
from fabricctl.fabric.spec import Spec
from fabricctl.fabric.tree import Channels, Term
from fabricctl.terms.shapes import Shape, smoothstep

Role = Literal["geometry", "forcing"]
Form = Literal["geometric", "lagrangian"]


def velocity_gate(xd: np.ndarray) -> float:
    """``s(ẋ) = 1`` if ``ẋ < 0`` (approaching a 1-D barrier) else 0; HD0 in ``ẋ``."""
    return 1.0 if xd[0] < 0.0 else 0.0


def smooth_gate(xd: np.ndarray, speeds: np.ndarray, band: float) -> np.ndarray:
    """``S(c) = t²(3 − 2t)``, ``t = clip(−c/b, 0, 1)``, ``c = ẋ/v``: 0 while not approaching (``ẋ ≥ 0``, where the
    step is 0 too), 1 from an approach cosine of ``−b`` on, C¹ in between."""
    return smoothstep(np.clip(-xd / (band * np.where(speeds > 0.0, speeds, np.inf)), 0.0, 1.0))


def metric_gate(term, xd: np.ndarray) -> np.ndarray:
    """Per coordinate, the gate on a 1-D term's metric (``FabricTerm``, ``SeparableTerm``): 1 ungated, the step
    ``[ẋ < 0]``, or the smooth gate where ``term.gate_band > 0`` (geometric form, geometry role; its speeds the
    space's ``TaskMap.gate_speeds``, ``|ẋ|`` if it has none)."""
    if not term.metric_gate:
        return np.ones_like(xd)
    if term.gate_band > 0.0 and term.form == "geometric" and term.role == "geometry":
        speeds = term.gate_speeds() if term.gate_speeds is not None else None
        return smooth_gate(xd, np.abs(xd) if speeds is None else speeds[: xd.size], term.gate_band)
    return (xd < 0.0).astype(float)


@dataclass
class FabricTerm(Term):
    name: str
    layer: str
    metric: Shape
    potential: Shape
    role: Role = "geometry"
    form: Form = "geometric"
    metric_gate: bool = False
    policy_gate: bool = False
    potential_origin: np.ndarray | None = None
    """Reference point of ``ψ`` (its zero) for the Lyapunov value; the space's origin if ``None``."""
    gate_band: float = 0.0
    """A 1-D term's smooth metric gate (``terms/separable.py``); 0: the step."""
    gate_speeds: Callable[[], np.ndarray | None] | None = field(default=None, repr=False, compare=False)
    plan_term = "isotropic"

    @property
    def channel(self) -> str:  # type: ignore[override]
        return "geometry" if self.form == "geometric" and self.role == "geometry" else "forcing"

    def _metric_gate(self, xd: np.ndarray) -> float:
        """The metric's gate (:func:`metric_gate` of the first coordinate, as :func:`velocity_gate`)."""
        return float(metric_gate(self, xd[:1])[0])

    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> Channels:
        g, dg = self.metric(x)
        energy = isotropic_energy(g, dg, xd, self._metric_gate(xd))
        _, dpsi = self.potential(x)
        if self.form == "lagrangian":
            return Channels(geometry=energy, energy=energy, forcing=Spec(np.zeros_like(energy.M), 2.0 * g * dpsi))
        if self.role == "forcing":
            return Channels(forcing=Spec.policy(energy.M, -dpsi), energy=energy)
        gate = velocity_gate(xd) if self.policy_gate else 1.0
        return Channels(geometry=Spec.policy(energy.M, -gate * (xd @ xd) * dpsi), energy=energy)

    def energy_value(self, x: np.ndarray, xd: np.ndarray) -> float:
        g, _ = self.metric(x)
        return float(self._metric_gate(xd) * g * (xd @ xd))

    def potential_value(self, x: np.ndarray) -> float:
        """``ψ(x) = ∫ 2 g ∇ψ₁ · dz`` along the segment from the origin (0 for a pure geometry)."""
        if self.form == "geometric" and self.role == "geometry":
            return 0.0
        x0 = np.zeros_like(x) if self.potential_origin is None else self.potential_origin
        d = x - x0

        def integrand(t: float) -> float:
            z = x0 + t * d
            return 2.0 * self.metric(z)[0] * float(self.potential(z)[1] @ d)

        from scipy.integrate import quad  # here: scipy.integrate costs a second to import, and only this needs it

        return quad(integrand, 0.0, 1.0, limit=200, epsabs=1e-12, epsrel=1e-10)[0]
