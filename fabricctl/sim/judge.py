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
from numba import njit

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
        r = self.rated
        limits = self.lower is not None
        lower, upper = (self.lower, self.upper) if limits else (_NONE, _NONE)
        velocity, effort = (r.velocity, r.effort) if r is not None else (_NONE, _NONE)
        rows = _block(q, qd, tau, limits, lower, upper, r is not None, velocity, effort, 1.0 + self.tolerance,
                      self.clip_steps, self.peak_speed if r is not None else _NONE,
                      self.peak_torque if r is not None else _NONE, self._clipped if r is not None else _NO_COUNT)
        (li, lj), (si, sj), (ti, tj) = rows.tolist()
        if li >= 0:
            side, lim = ("<", self.lower[lj]) if q[li, lj] < self.lower[lj] else (">", self.upper[lj])
            found.append((li, f"joint limit crossed: joint {lj + 1} at {q[li, lj]:.4g} {side} {lim:.4g} rad "
                              f"at t={t[li]:.3f}s"))
        if si >= 0:
            found.append((si, f"joint {sj + 1} speed {abs(qd[si, sj]):.4g} > {r.velocity[sj]:.4g} rad/s "
                              f"at t={t[si]:.3f}s"))
        if ti >= 0:
            found.append((ti, f"joint {tj + 1} torque {abs(tau[ti, tj]):.4g} clipped to {r.effort[tj]:.4g} N·m "
                              f"for longer than one control period at t={t[ti]:.3f}s"))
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


_NONE, _NO_COUNT = np.zeros(0), np.zeros(0, dtype=np.int64)


@njit(cache=True, nogil=True)
def _block(q, qd, tau, limits, lower, upper, rated, velocity, effort, over, clip_steps, peak_speed, peak_torque,
           clipped):  # fmt: skip
    """:meth:`Judge.block`'s first violations as rows ``(row, joint)`` (``-1`` where none): a joint outside
    ``[lower, upper]``, a speed over ``over`` × its rating, a torque over its rating for more than ``clip_steps``
    steps in a row (``clipped``: the run's counts, updated up to that row); updates the peaks."""
    out = np.full((3, 2), -1, dtype=np.int64)
    rows, n = q.shape
    if limits:
        for i in range(rows):
            for j in range(n):
                if out[0, 0] < 0 and (q[i, j] < lower[j] or q[i, j] > upper[j]):
                    out[0, 0], out[0, 1] = i, j
    if not rated:
        return out
    for i in range(rows):
        for j in range(n):
            speed, torque = np.abs(qd[i, j]) / velocity[j], np.abs(tau[i, j]) / effort[j]
            peak_speed[j] = max(peak_speed[j], speed)
            peak_torque[j] = max(peak_torque[j], torque)
            if out[1, 0] < 0 and speed > over:
                out[1, 0], out[1, 1] = i, j
    for i in range(rows):
        for j in range(n):
            clipped[j] = clipped[j] + 1 if np.abs(tau[i, j]) / effort[j] > 1.0 else 0
        for j in range(n):
            if clipped[j] > clip_steps:
                out[2, 0], out[2, 1] = i, j
                return out
    return out
