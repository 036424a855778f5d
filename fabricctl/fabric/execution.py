"""Execution laws: the final root acceleration from the four channels (paper Sec. V, VII-C).

With ``M = M_geometry + M_forcing``:
``π₀ = −M⁺ f_geometry`` (the geometry) and ``π_f = −M⁺ (f_geometry + f_forcing)`` (the forced geometry).

- Energized geometry (unforced): ``q̈ = π₀ + α_Le q̇`` conserves ``Le``.
- Basic damping: ``q̈ = π_f + (α_Le − β) q̇``.
- Speed control: ``q̈ = π_f + α_reg q̇``, ``α_reg = α_ex^η − β_reg + α_boost`` with
  ``α_ex^η = η α_ex(π₀) + (1 − η) α_ex(π_f)``,
  ``β_reg = s_β(x) B + B̲ + max(0, α_ex^η − α_Le)``,
  ``η = ½(tanh(−α_η (L_ex − L_ex,d) − α_shift) + 1)`` (Eq. 9),
  ``s_β = ½(tanh(−α_β (‖x‖ − r − τ‖ẋ_ex‖)) + 1)`` (Eq. 8 with a braking horizon ``τ``: damping starts
  ``τ‖ẋ_ex‖`` earlier, the distance covered while ``B`` halts the motion when ``τ = 1/B``; ``τ = 0`` is Eq. 8),
  ``α_boost = min(k η (1 − s_β) s_q / (‖ẋ_ex‖ + ε), boost_max)``, ``s_q = max(0, 1 − ρ⁴)`` with
  ``ρ = maxⱼ |q̇ⱼ|/q̇ⱼ,max`` over the robot's rated joint speeds: no boost while a joint moves at its rated speed
  (the boost acts on all of ``q̇``, null space included; ``ρ = 0`` without rated limits).
  Since ``α_reg − α_Le ≤ −s_β B − B̲ + α_boost``, the system is the energized fabric with positive damping
  wherever the (transient) boost is off.
The execution energy is ``L_ex = ½ ẋᵀẋ`` on the execution space, desired ``L_ex,d = ½ v_d²``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from fabricctl.fabric.energy import energization
from fabricctl.fabric.spec import Spec, solve
from fabricctl.fabric.tree import Channels, Term


@dataclass(frozen=True)
class Resolved:
    """Accelerations and coefficients at the root, for laws and diagnostics."""

    pi0: np.ndarray
    pi_forced: np.ndarray
    alpha_le: float


def resolve(ch: Channels, qd: np.ndarray) -> Resolved:
    M = ch.geometry.M + ch.forcing.M
    pi0 = -solve(M, ch.geometry.f)
    pi_f = -solve(M, ch.geometry.f + ch.forcing.f)
    return Resolved(pi0, pi_f, energization(pi0, qd, ch.energy))


class ExecutionLaw(ABC):
    """Maps root channels, velocity and goal distance to the root acceleration ``q̈``."""

    @abstractmethod
    def accel(self, ch: Channels, qd: np.ndarray, goal_distance: float) -> np.ndarray: ...


@dataclass(frozen=True)
class EnergizedGeometry(ExecutionLaw):
    """``q̈ = π₀ + α_Le q̇``: the unforced geometry energized to conserve the fabric's energy."""

    def accel(self, ch: Channels, qd: np.ndarray, goal_distance: float) -> np.ndarray:
        r = resolve(ch, qd)
        return r.pi0 + r.alpha_le * qd


@dataclass(frozen=True)
class BasicDamping(ExecutionLaw):
    """``q̈ = π_f + (α_Le − β) q̇``: the forced energized fabric with constant damping ``β``."""

    beta: float

    def accel(self, ch: Channels, qd: np.ndarray, goal_distance: float) -> np.ndarray:
        r = resolve(ch, qd)
        return r.pi_forced + (r.alpha_le - self.beta) * qd


@dataclass(frozen=True)
class SpeedControl(ExecutionLaw):
    """Speed regulation along the direction of motion, Eq. (7)–(9)."""

    v_d: float
    alpha_eta: float = 4.0
    alpha_shift: float = 0.0
    B: float = 6.0
    B_low: float = 0.01
    alpha_beta: float = 10.0
    r: float = 0.3
    k_boost: float = 0.0
    eps: float = 1e-3
    boost_max: float = math.inf
    brake_horizon: float = 0.0
    joint_speed_limits: tuple[float, ...] | None = None
    """The robot's rated joint speeds (from its robot file, at compile time)."""

    def speed_ratio(self, qd: np.ndarray) -> float:
        """``ρ = maxⱼ |q̇ⱼ|/q̇ⱼ,max`` (0 without rated limits)."""
        if self.joint_speed_limits is None:
            return 0.0
        return max(abs(v) / lim for v, lim in zip(qd.tolist(), self.joint_speed_limits, strict=True))

    def regulation(
        self, a_ex0: float, a_exf: float, alpha_le: float, l_ex: float, goal_distance: float, speed_ratio: float
    ) -> float:
        """``α_reg`` from the energization coefficients, the execution energy, the goal distance and ``ρ``.

        ``α_boost`` is capped at ``boost_max`` (s⁻¹): where the execution space barely moves while the
        configuration does (null-space motion), ``k/‖ẋ_ex‖`` would otherwise inject unbounded energy."""
        eta = 0.5 * (math.tanh(-self.alpha_eta * (l_ex - 0.5 * self.v_d**2) - self.alpha_shift) + 1.0)
        speed = math.sqrt(2.0 * l_ex)
        s_beta = 0.5 * (math.tanh(-self.alpha_beta * (goal_distance - self.r - self.brake_horizon * speed)) + 1.0)
        a_eta = eta * a_ex0 + (1.0 - eta) * a_exf
        beta_reg = s_beta * self.B + self.B_low + max(0.0, a_eta - alpha_le)
        s_q = max(0.0, 1.0 - speed_ratio**4)
        boost = min(self.k_boost * eta * (1.0 - s_beta) * s_q / (speed + self.eps), self.boost_max)
        return a_eta - beta_reg + boost

    def coefficients(self, ch: Channels, qd: np.ndarray, goal_distance: float) -> tuple[Resolved, float]:
        r = resolve(ch, qd)
        ex = ch.execution
        a_ex0 = energization(r.pi0, qd, ex)
        a_exf = energization(r.pi_forced, qd, ex)
        l_ex = 0.5 * float(qd @ ex.M @ qd)
        return r, self.regulation(a_ex0, a_exf, r.alpha_le, l_ex, goal_distance, self.speed_ratio(qd))

    def accel(self, ch: Channels, qd: np.ndarray, goal_distance: float) -> np.ndarray:
        r, alpha_reg = self.coefficients(ch, qd, goal_distance)
        return r.pi_forced + alpha_reg * qd


class ExecutionEnergy(Term):
    """``L_ex = ½ ẋᵀẋ`` on its space: the spec ``(I, 0)`` in the execution channel."""

    name = "execution_energy"
    layer = "execution"
    channel = "execution"

    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> Channels:
        n = x.shape[0]
        return Channels(execution=Spec(np.eye(n), np.zeros(n)))
