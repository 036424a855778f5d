"""A moving world during a run: obstacles on their ``motion:`` and a goal that moves or switches.

An obstacle's centre ``c(t)`` (its orientation is kept), with ``s = max(t − delay, 0)`` the time since its motion
started: constant velocity ``c₀ + v s``; piecewise-linear waypoints (``ċ`` the segment's slope, held at the last
point); a circle about the axis through ``o`` along the unit ``n``, ``c = o + h + R_n(ω s) r₀``, ``ω = speed/‖r₀‖``
(``r₀`` the start's offset normal to the axis, ``h`` its offset along it), ``ċ = ω n × r``, ``c̈ = −ω² r``.
The runner reads the world at every MuJoCo step (the mocap bodies: contacts and clearance where the obstacles
really are) and gives the controller the poses and velocities at every control period (:meth:`World.observe`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fabricctl.config.scene import GoalChangeConfig, MotionConfig


@dataclass
class Track:
    """One obstacle's centre over time (module docstring)."""

    center: np.ndarray
    motion: MotionConfig

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c, ċ, c̈)`` at time ``t`` (s) of the run."""
        m, c0 = self.motion, self.center
        s = t - m.delay
        zero = np.zeros_like(c0)
        if m.velocity is not None:
            v = np.array(m.velocity, dtype=float)
            return (c0 + v * s, v, zero) if s > 0 else (c0.copy(), zero, zero)
        if m.waypoints is not None:
            times = np.array([0.0] + [w[0] for w in m.waypoints])
            points = np.array([c0] + [w[1:] for w in m.waypoints], dtype=float)
            if s <= 0 or s >= times[-1]:
                return (c0.copy() if s <= 0 else points[-1].copy()), zero, zero
            j = int(np.searchsorted(times, s, side="right")) - 1
            v = (points[j + 1] - points[j]) / (times[j + 1] - times[j])
            return points[j] + v * (s - times[j]), v, zero
        circ = m.circle
        n = np.array(circ.axis, dtype=float)
        n /= np.linalg.norm(n)
        o = np.array(circ.around, dtype=float)
        d = c0 - o
        h = (d @ n) * n
        r0 = d - h
        rho = float(np.linalg.norm(r0))
        if s <= 0 or rho == 0.0:
            return c0.copy(), zero, zero
        w = circ.speed / rho
        th = w * s
        r = r0 * np.cos(th) + np.cross(n, r0) * np.sin(th)  # Rodrigues: r₀ ⟂ n
        return o + h + r, w * np.cross(n, r), -w * w * r


@dataclass
class World:
    """A run's moving obstacles ``(index in the controller's world, MuJoCo mocap id, track)`` and its goal's
    changes (``goal0``: the goal before the first)."""

    obstacles: list[tuple[int, int, Track]]
    goal0: np.ndarray
    changes: list[GoalChangeConfig] = field(default_factory=list)
    _sent: dict = field(default_factory=dict, repr=False)

    def goal(self, t: float) -> np.ndarray:
        """The goal at time ``t``."""
        g = self.goal0
        for c in self.changes:
            if t < c.at:
                break
            p = np.array(c.position, dtype=float)
            f = 1.0 if c.over == 0 or t >= c.at + c.over else (t - c.at) / c.over
            g = g + f * (p - g)
        return g

    def final_goal(self) -> np.ndarray:
        return np.array(self.changes[-1].position, dtype=float) if self.changes else self.goal0

    def place(self, data, t: float) -> None:
        """The mocap bodies at time ``t`` (before the MuJoCo step from it)."""
        for _, mocap, track in self.obstacles:
            c = track.at(t)[0]
            data.mocap_pos[mocap, : len(c)] = c

    def observe(self, controller, t: float) -> None:
        """Give ``controller`` the world at time ``t``: each moving obstacle's pose, velocity and acceleration and
        the goal, where they differ from what it was last given (an unchanged world keeps the plan ahead)."""
        for i, _, track in self.obstacles:
            c, v, a = track.at(t)
            last = self._sent.get(i)
            if last is None or not all(np.array_equal(x, y) for x, y in zip(last, (c, v, a), strict=True)):
                controller.set_obstacle_pose(i, c, velocity=v, acceleration=a)
                self._sent[i] = (c, v, a)
        if self.changes:
            g = self.goal(t)
            if not np.array_equal(self._sent.get("goal", self.goal0), g):
                controller.set_goal(g)
                self._sent["goal"] = g
