"""A bank of independent 1-D fabric terms on the coordinates of one space (e.g. every collision point
against every wall), evaluated as arrays.

With ``Le = Σᵢ sᵢ(ẋᵢ) g(xᵢ) ẋᵢ²``: ``Me = diag(2 sᵢ gᵢ)``, ``fe = sᵢ ẋᵢ² g'(xᵢ)``; geometry
``πᵢ = −s_p(ẋᵢ) ẋᵢ² ψ₁'(xᵢ)`` (HD2). Identical to one ``FabricTerm`` per coordinate.

Smooth gates (``gate_band = b > 0``, geometric form, geometry role): the step ``s = [ẋ < 0]`` switches the
term's metric ``2 s g`` on and off where a point turns away from a barrier, and the fabric's ``q̈`` (a
metric-weighted mean of every term's policy) jumps with it. The metric is then ``2 S(ẋ/v) g`` with ``v`` the speed
of what the coordinate measures (``TaskMap.gate_speeds``) and ``S`` the C¹ step of ``fabric_term.smooth_gate`` on
the approach cosine ``c = ẋ/v ∈ [−1, 1]``: HD0 (``ẋ`` and ``v`` scale together), so the policy stays HD2 and
``q̈`` is continuous in ``q̇`` wherever ``v > 0``. The energy ``Le = S g ẋ²`` carries the same metric, as the forced
fabric's balance needs (``d(Le + ψ)/dt = −q̇ᵀ(M_E M⁻¹ − I)∂ψ − …`` vanishes only for ``M_E = M``: with the energy
kept on the step the stress family left three arms circling at their targets). Its energization, from the spec
``(2 S g, S ẋ² g')``, leaves out the momentum ``g ẋ² ∂S/∂ẋ``: ``Le`` changes by ``g ẋ² Ṡ`` while the cosine is in
the band, where ``|ẋ| ≤ b v`` (at most ``b² g v²`` a crossing; ``tests/test_jerk.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fabricctl.fabric.spec import Spec
from fabricctl.fabric.tree import Channels, Term
from fabricctl.terms.fabric_term import Form, Role, metric_gate
from fabricctl.terms.shapes import Elementwise


@dataclass
class SeparableTerm(Term):
    name: str
    layer: str
    metric: Elementwise
    potential: Elementwise
    role: Role = "geometry"
    form: Form = "geometric"
    metric_gate: bool = False
    policy_gate: bool = False
    gate_band: float = 0.0
    """The smooth gate's band ``b`` on the approach cosine (module docstring); 0: the step."""
    gate_speeds: Callable[[], np.ndarray | None] | None = field(default=None, repr=False, compare=False)
    """The space's ``TaskMap.gate_speeds`` (read at each evaluation)."""
    plan_term = "bank"

    @property
    def channel(self) -> str:  # type: ignore[override]
        return "geometry" if self.form == "geometric" and self.role == "geometry" else "forcing"

    def _gate(self, xd: np.ndarray, on: bool) -> np.ndarray:
        return (xd < 0.0).astype(float) if on else np.ones_like(xd)

    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> Channels:
        g, dg = self.metric.elementwise(x)
        s = metric_gate(self, xd)
        energy = Spec(2.0 * s * g, s * xd * xd * dg)  # diagonal metric
        _, dpsi = self.potential.elementwise(x)
        if self.form == "lagrangian":
            return Channels(geometry=energy, energy=energy, forcing=Spec(np.zeros_like(energy.M), 2.0 * g * dpsi))
        if self.role == "forcing":
            return Channels(forcing=Spec.policy(energy.M, -dpsi), energy=energy)
        pi = -self._gate(xd, self.policy_gate) * xd * xd * dpsi
        return Channels(geometry=Spec.policy(energy.M, pi), energy=energy)

    def energy_value(self, x: np.ndarray, xd: np.ndarray) -> float:
        g, _ = self.metric.elementwise(x)
        return float(np.sum(metric_gate(self, xd) * g * xd * xd))

    def potential_value(self, x: np.ndarray) -> float:
        """``ψ = Σᵢ ∫₁^{xᵢ} 2 g ψ₁'`` (0 for a pure geometry)."""
        if self.form == "geometric" and self.role == "geometry":
            return 0.0

        def dpsi(z: float) -> float:
            zz = np.array([z])
            return float(2.0 * self.metric.elementwise(zz)[0][0] * self.potential.elementwise(zz)[1][0])

        from scipy.integrate import quad  # here: scipy.integrate costs a second to import, and only this needs it

        return float(sum(quad(dpsi, 1.0, float(xi), limit=200)[0] for xi in x))
