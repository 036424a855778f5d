"""The judge of a robot's rated limits, on MuJoCo's state at every step.

A run fails, with the joint, the quantity, its value, the limit and the time, if a measured joint speed exceeds
its rated speed by more than ``tolerance`` (2 %), a joint leaves its position range, or a commanded torque has
to be clipped to the rated effort (MuJoCo applies the clipped one, as a real robot does) for longer than one
control period. After the run, :meth:`Judge.reference` finds the reference's peak acceleration and jerk
(1 ms differences) and the largest over its limit by more than ``tolerance``: an acceleration over its rating
fails the run, a jerk over it where the scene sets ``success.jerk_limit``. Peaks of every quantity are reported
as shares of the limits.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fabricctl.robots.description import RatedLimits


@dataclass
class Judge:
    rated: RatedLimits | None
    lower: np.ndarray | None
    upper: np.ndarray | None
    clip_steps: int
    """MuJoCo steps a torque may stay clipped: one control period."""
    tolerance: float = 0.02
    peak_speed: np.ndarray | None = field(default=None, init=False)
    peak_torque: np.ndarray | None = field(default=None, init=False)
    _clipped: np.ndarray | None = field(default=None, init=False)

    def __post_init__(self):
        if self.rated is not None:
            n = self.rated.velocity.shape[0]
            self.peak_speed, self.peak_torque = np.zeros(n), np.zeros(n)
            self._clipped = np.zeros(n, dtype=int)

    def block(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> tuple[int, str] | None:
        """Judge consecutive MuJoCo states ``(q, q̇)`` at times ``t`` and the torques ``tau`` commanded from them
        (rows): the first violating row and its reason, or ``None``."""
        found: list[tuple[int, str]] = []
        if self.lower is not None:
            rows, joints = np.nonzero((q < self.lower) | (q > self.upper))
            if rows.size:
                i, j = int(rows[0]), int(joints[0])
                side, lim = ("<", self.lower[j]) if q[i, j] < self.lower[j] else (">", self.upper[j])
                found.append((i, f"joint limit crossed: joint {j + 1} at {q[i, j]:.4g} {side} {lim:.4g} rad "
                                 f"at t={t[i]:.3f}s"))
        r = self.rated
        if r is not None:
            speed = np.abs(qd) / r.velocity
            torque = np.abs(tau) / r.effort
            np.maximum(self.peak_speed, speed.max(axis=0), out=self.peak_speed)
            np.maximum(self.peak_torque, torque.max(axis=0), out=self.peak_torque)
            rows, joints = np.nonzero(speed > 1.0 + self.tolerance)
            if rows.size:
                i, j = int(rows[0]), int(joints[0])
                found.append((i, f"joint {j + 1} speed {abs(qd[i, j]):.4g} > {r.velocity[j]:.4g} rad/s "
                                 f"at t={t[i]:.3f}s"))
            for i, clipped in enumerate(torque > 1.0):
                self._clipped = np.where(clipped, self._clipped + 1, 0)
                long = np.flatnonzero(self._clipped > self.clip_steps)
                if long.size:
                    j = int(long[0])
                    found.append((i, f"joint {j + 1} torque {abs(tau[i, j]):.4g} clipped to {r.effort[j]:.4g} N·m "
                                     f"for longer than one control period at t={t[i]:.3f}s"))
                    break
        return min(found, key=lambda f: f[0]) if found else None

    def reference(self, t: np.ndarray, qdd: np.ndarray) -> tuple[dict, str | None, str | None]:
        """Peaks of the reference's acceleration and jerk (1 ms differences) over the run, and the largest
        acceleration and jerk over their limits by more than ``tolerance`` (``None`` where within them)."""
        r = self.rated
        if r is None or qdd.shape[0] < 2:
            return {}, None, None
        acc = np.abs(qdd) / r.acceleration
        jerk = np.abs(np.diff(qdd, axis=0)) / np.diff(t)[:, None] / r.jerk
        peaks = {
            "speed": self.peak_speed.round(4).tolist(),
            "acceleration": acc.max(axis=0).round(4).tolist(),
            "jerk": jerk.max(axis=0).round(4).tolist(),
            "torque": self.peak_torque.round(4).tolist(),
        }
        overs = []
        for name, ratio, unit, limit in (
            ("acceleration", acc, "rad/s²", r.acceleration),
            ("jerk", jerk, "rad/s³", r.jerk),
        ):
            k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            over = ratio[k, j] > 1.0 + self.tolerance
            overs.append(
                f"joint {j + 1} reference {name} {ratio[k, j] * limit[j]:.4g} > {limit[j]:.4g} {unit} at t={t[k]:.3f}s"
                if over else None
            )  # fmt: skip
        return peaks, overs[0], overs[1]
