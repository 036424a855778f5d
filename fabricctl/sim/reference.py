"""The reference the robot tracks: the fabric's path, integrated ahead in its own time ``τ``, run on a clock.

The fabric is integrated in spans of ``dt`` (one Euler or RK4 step, or as many error-controlled ``rk43`` steps as
the state needs); every accepted state ``(τ_i, q_i, q'_i, q''_i)`` is a knot, and between knots the path is the
quintic Hermite curve through positions, velocities and accelerations (so the reference acceleration is
continuous). With rated limits the knots are planned ahead by ``horizon`` and the clock ``σ = dτ/dt`` is the
time scaling of ``fabric/time_scaling.py``: on step ``i``, ``u = 2σ̇`` is linear in ``τ`` with slope ``v_i``, so in
real time ``σ̈ = ½ v_i σ`` from ``(σ_i, σ̇_i)`` (``time_scaling.clock``), for a real duration ``D_i`` that ends the
step at ``τ_{i+1}`` (``time_scaling.duration``). Without limits ``σ ≡ 1`` and ``τ = t``.

A moving world (``world``: the fabric whose runtime inputs the knots were integrated on) is planned on its
predicted motion: observed at fabric time ``τ₀`` at ``c₀`` with velocity ``v`` and acceleration ``a``, a moving
obstacle is placed, for the span starting at ``τ``, at ``c₀ + v s + ½ a s²``, ``s = (τ − τ₀)/σ₀``, moving at
``(v + a s)/σ₀`` in fabric time (``dc/dτ = ċ/σ``; the prediction assumes the clock keeps its rate ``σ₀``). When the
world's inputs change (``Inputs.version``) the next :meth:`Reference.at` compares them with what the plan assumed
at the current fabric time: a goal, a static obstacle's pose, or the set of moving obstacles that differ, or a
moving obstacle more than ``STALE_M`` (position) or ``STALE_MPS`` (velocity) off its prediction (its path turned,
or the clock drifted from ``σ₀``), make the knots ahead stale, and the reference re-plans: it keeps the knots up to
the end of the step the clock is on (its clock is fixed; the reference stays C²), drops the rest and integrates
the horizon again from the world as observed, so the robot follows the new world after at most one step (one
control period). Nothing follows a plan whose world is off by more than these tolerances.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from fabricctl.fabric.fabric import Fabric
from fabricctl.fabric.integrators import INTEGRATORS, ErrorControl
from fabricctl.fabric.time_scaling import Step, TimeScaling, braking_window, clock, clock1, duration, step_lines
from fabricctl.robots.description import RatedLimits
from fabricctl.sim.rate_limit import RateLimiter

Accel = Callable[[np.ndarray, np.ndarray], np.ndarray]
ToolSpeed = Callable[[np.ndarray, np.ndarray], float]


@dataclass(frozen=True)
class Integration:
    """How the fabric is integrated into a reference: spans of ``dt`` (s) by ``method`` (``rk43``: error control
    with ``atol``/``rtol``, steps down to ``min_dt``), a state faster than ``max_speed`` is a divergence, and with
    ``rated`` limits and ``time_scaling`` the clock keeps them (module docstring)."""

    dt: float = 0.005
    method: str = "rk43"
    atol: float = 1e-4
    rtol: float = 1e-3
    min_dt: float = 1e-8
    max_speed: float = math.inf
    rated: RatedLimits | None = None
    time_scaling: bool = True

    def start(self, accel: Accel, q0: np.ndarray, tool_speed: ToolSpeed | None = None,
              world: Fabric | None = None) -> Reference:  # fmt: skip
        """The reference of ``accel`` from rest at ``q0`` (integrates its first horizon: may raise
        :class:`Diverged`, ``StepTooSmall`` or a floating-point error). ``tool_speed(q, q̇)`` is needed only if the
        rated limits bound the tool's speed; ``world``: the fabric ``accel`` evaluates, re-planned on when its
        inputs change (module docstring)."""
        control = None
        if self.method == "rk43":
            control = ErrorControl(self.atol, self.rtol, max_dt=self.dt, min_dt=self.min_dt)
        scaling = None
        if self.rated is not None and self.time_scaling:
            scaling = TimeScaling(self.rated.velocity, self.rated.acceleration, self.rated.tool_speed, self.rated.jerk)
        tool = tool_speed if self.rated is not None and self.rated.tool_speed is not None else None
        return Reference(accel, q0, dt=self.dt, method=self.method, control=control, scaling=scaling,
                         tool_speed=tool, max_speed=self.max_speed, world=world)  # fmt: skip


STALE_M, STALE_MPS = 0.002, 0.02
"""A moving obstacle this far (m) or this much faster or slower (m/s) than the plan predicted makes it stale."""

_CHECKS = np.linspace(0.0, 1.0, 5)
"""Where on each step the rated accelerations are kept: the interpolant's acceleration is a cubic in ``f``."""


class Diverged(RuntimeError):
    """The fabric's state is not finite or faster than ``max_speed``."""


@njit(cache=True, nogil=True)
def quintic(q0, v0, a0, q1, v1, a1, r, h):
    """Positions, velocities, accelerations and third derivatives of the quintic Hermite curves with ends
    ``(q, q', q'')`` (rows of ``(k, n)`` arrays) at the fractions ``r[i]`` of steps of length ``h[i]``:
    ``q(r) = q₀ + r h q'₀ + ½ r² h² q''₀ + c₃ r³ + c₄ r⁴ + c₅ r⁵``."""
    k, n = q0.shape
    p, v, a, jk = np.empty((k, n)), np.empty((k, n)), np.empty((k, n)), np.empty((k, n))
    for i in range(k):
        s, hs = r[i], h[i]
        s2, s3 = s * s, s * s * s
        s4, s5 = s3 * s, s3 * s2
        for j in range(n):
            dq, hv0, hv1 = q1[i, j] - q0[i, j], hs * v0[i, j], hs * v1[i, j]
            ha0, ha1 = hs * hs * a0[i, j], hs * hs * a1[i, j]
            c3 = 10 * dq - 6 * hv0 - 4 * hv1 - 1.5 * ha0 + 0.5 * ha1
            c4 = -15 * dq + 8 * hv0 + 7 * hv1 + 1.5 * ha0 - ha1
            c5 = 6 * dq - 3 * hv0 - 3 * hv1 - 0.5 * ha0 + 0.5 * ha1
            p[i, j] = q0[i, j] + s * hv0 + 0.5 * s2 * ha0 + c3 * s3 + c4 * s4 + c5 * s5
            v[i, j] = (hv0 + s * ha0 + 3 * c3 * s2 + 4 * c4 * s3 + 5 * c5 * s4) / hs
            a[i, j] = (ha0 + 6 * c3 * s + 12 * c4 * s2 + 20 * c5 * s3) / (hs * hs)
            jk[i, j] = (6 * c3 + 24 * c4 * s + 60 * c5 * s2) / (hs * hs * hs)
    return p, v, a, jk


@njit(cache=True, nogil=True)
def _step_bounds(Q, V, A, k, r, h, lim):
    """Step ``k`` at the fractions ``r`` of :func:`quintic` between the knots ``k`` and ``k + 1`` (rows of ``Q``,
    ``V``, ``A``): the fields of its :class:`~fabricctl.fabric.time_scaling.Step` after ``Δ = h`` and its points'
    ``(q', q'', q''')``."""
    m = r.size
    rows, ends = np.full(m, k), np.full(m, k + 1)
    _, v, a, j = quintic(Q[rows], V[rows], A[rows], Q[ends], V[ends], A[ends], r, np.full(m, h))
    return step_lines(h, r, v, a, lim), v, a, j


@njit(cache=True, nogil=True)
def _sample(times, seg, T, x, u, v, tau, Q, V, A):
    """``(q_r, q̇_r, q̈_r, σ)`` at real ``times`` on the steps ``seg`` (the clock's ``T``, ``x``, ``u``, ``v``; the
    knots ``tau``, ``Q``, ``V``, ``A``): ``(σ, σ̇, τ)`` by :func:`~fabricctl.fabric.time_scaling.clock` at
    ``s = t − T_i``, ``q̇_r = σ q'``, ``q̈_r = σ² q'' + σ̇ q'`` on the quintic at ``r = (τ − τ_i)/Δ_i``."""
    s = times - T[seg]
    sigma, sigma_dot, dtau = clock(np.sqrt(x[seg]), 0.5 * u[seg], 0.5 * v[seg], s)
    h = tau[seg + 1] - tau[seg]
    r = np.clip(dtau / h, 0.0, 1.0)
    j = seg + 1
    q, qv, qa, _ = quintic(Q[seg], V[seg], A[seg], Q[j], V[j], A[j], r, h)
    qd, qdd = np.empty_like(qv), np.empty_like(qa)
    for i in range(qv.shape[0]):
        for k in range(qv.shape[1]):
            qd[i, k] = sigma[i] * qv[i, k]
            qdd[i, k] = sigma[i] * sigma[i] * qa[i, k] + sigma_dot[i] * qv[i, k]
    return q, qd, qdd, sigma


@njit(cache=True, nogil=True)
def _finite(q, qd, qdd):
    """Whether every entry of the state ``(q, q̇, q̈)`` is finite."""
    return np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()


class Reference:
    """The fabric's knots ahead of the robot and the clock that runs them; :meth:`at` gives the reference. The
    fabric is integrated by ``control`` (``rk43``'s error control) if given, else by the fixed-step ``method``."""

    def __init__(
        self,
        accel: Accel,
        q0: np.ndarray,
        *,
        dt: float,
        method: str = "rk4",
        control: ErrorControl | None = None,
        scaling: TimeScaling | None = None,
        tool_speed: Callable[[np.ndarray, np.ndarray], float] | None = None,
        max_speed: float = math.inf,
        viable_end: bool = True,
        world: Fabric | None = None,
    ):
        self.accel, self.dt, self.scaling, self.max_speed = accel, dt, scaling, max_speed
        self._limits = None if scaling is None else scaling.plan * scaling.acceleration
        self.limiter = None if scaling is None else RateLimiter(scaling.velocity, scaling.acceleration, scaling.jerk)
        self.world = world
        self.replans = 0
        self._seen = -1 if world is None else world.inputs.version
        self._motion: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
        self._tau0, self._sigma0 = 0.0, 1.0
        if world is not None:
            self._observe()
        self.viable_end = viable_end  # the horizon's terminal condition (``TimeScaling.viable``); off: ``x_v`` only
        self.control = control
        self.integrate = None if control is not None else INTEGRATORS[method]
        self.tool_speed = tool_speed
        self.h_try, self.steps, self.rejected = dt, 0, 0
        self._steps: list = []
        n = q0.shape[0]
        cap = 256
        self.tau = np.zeros(cap)
        self.Q, self.V, self.A = np.zeros((cap, n)), np.zeros((cap, n)), np.zeros((cap, n))
        self.xv, self.X = np.ones(cap), np.ones(cap)
        self.x, self.u, self.v = np.ones(cap), np.zeros(cap), np.zeros(cap)  # clock x = σ², u = dx/dτ at knots; du/dτ
        self.T, self.D = np.zeros(cap), np.zeros(cap)  # real start and duration of each step
        self.relaxed = [0] * 4  # forward steps by the constraints given up (``TimeScaling.slope``)
        q0 = np.array(q0, dtype=float)
        self.n = 0  # knots so far
        self._append(0.0, q0, np.zeros(n), accel(q0, np.zeros(n)))
        self.seg, self.fixed = -1, -1  # the step the clock is on; the last knot whose clock ``x`` is fixed
        self.x[0] = self._settle_start()
        self.fixed = 0
        self._commit()
        self._restore()

    # ------------------------------------------------------------------ a moving world

    def _world(self) -> Fabric:
        assert self.world is not None  # the methods of a moving world run only with one
        return self.world

    def _observe(self) -> None:
        """Snapshot the world as observed now: the goal, every pose, the moving obstacles ``(index, c₀, v, a)``."""
        inputs = self._world().inputs
        self._motion = [(i, inputs.centers[i].copy(), inputs.velocities[i].copy(), inputs.accelerations[i].copy())
                        for i in inputs.moving()]  # fmt: skip
        self._fixed_world = self._static_world()
        self._seen = inputs.version

    def _static_world(self) -> list:
        """The goal, the rotations and the poses of the obstacles that do not move (what a plan takes as fixed)."""
        inputs = self._world().inputs
        moving = {i for i, *_ in self._motion}
        return [inputs.position, inputs.rotation, *inputs.rotations,
                *[c for i, c in enumerate(inputs.centers) if i not in moving]]  # fmt: skip

    def _stale(self, tau: float) -> bool:
        """Whether the world now differs from what the plan assumed at fabric time ``tau`` (module docstring)."""
        inputs = self._world().inputs
        if [i for i, *_ in self._motion] != inputs.moving():
            return True
        now = self._static_world()
        if any((a is None) != (b is None) or (a is not None and not np.array_equal(a, b))
               for a, b in zip(now, self._fixed_world, strict=True)):  # fmt: skip
            return True
        s = (tau - self._tau0) / self._sigma0
        for i, c, v, a in self._motion:
            if (np.linalg.norm(inputs.centers[i] - (c + v * s + 0.5 * a * s * s)) > STALE_M
                    or np.linalg.norm(inputs.velocities[i] - (v + a * s)) > STALE_MPS
                    or not np.array_equal(inputs.accelerations[i], a)):  # fmt: skip
                return True
        return False

    def _now(self, t: float) -> float:
        """The fabric time ``τ(t)`` of real time ``t`` on the step the clock is on."""
        i = self.seg
        s = min(max(t - self.T[i], 0.0), self.D[i])
        return min(self.tau[i] + clock1(math.sqrt(self.x[i]), 0.5 * self.u[i], 0.5 * self.v[i], s)[2], self.tau[i + 1])

    def _predict(self, tau: float) -> None:
        """Place the moving obstacles where their motion puts them at fabric time ``tau`` (module docstring)."""
        s, sig = (tau - self._tau0) / self._sigma0, self._sigma0
        for i, c, v, a in self._motion:
            self._world().place_obstacle(i, c + v * s + 0.5 * a * s * s, (v + a * s) / sig, a / (sig * sig))

    def _restore(self) -> None:
        """The observed world back in the fabric (after the look-ahead's predicted poses)."""
        for i, c, v, a in self._motion:
            self._world().place_obstacle(i, c, v, a)

    def _replan(self, t: float) -> None:
        """Drop the knots after the fixed one and re-plan from the world as observed at real time ``t``."""
        self._observe()
        self._tau0 = self._now(t)
        self._sigma0 = max(math.sqrt(self.x[self.fixed]), self.scaling.sigma_min if self.scaling else 1.0)
        self.n = self.fixed + 1
        del self._steps[self.fixed:]
        self.replans += 1

    # ------------------------------------------------------------------ knots

    def _append(self, tau, q, qd, qdd) -> None:
        if self.n == self.tau.shape[0]:
            for name in ("tau", "Q", "V", "A", "xv", "X", "x", "u", "v", "T", "D"):
                arr = getattr(self, name)
                setattr(self, name, np.concatenate([arr, np.zeros_like(arr)]))
        i = self.n
        self.tau[i], self.Q[i], self.V[i], self.A[i] = tau, q, qd, qdd
        if self.scaling is not None:
            tool = self.tool_speed(q, qd) if self.tool_speed is not None else None
            self.xv[i] = self.scaling.speed_bound(qd, tool)
            self.X[i] = min(self.xv[i], self.scaling.viable(qd, qdd)) if self.viable_end else self.xv[i]
        self.n += 1

    def _extend(self) -> None:
        """Integrate one span ``dt`` of ``τ`` from the last knot (the moving obstacles where they are predicted
        to be); the new knots get their controllable bounds."""
        i = self.n - 1
        q, qd, a0, t0 = self.Q[i], self.V[i], self.A[i], self.tau[i]
        if self._motion:
            self._predict(t0)
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            if self.control is not None:
                knots, _, self.h_try, r = self.control.advance(self.accel, q, qd, a0, self.dt, self.h_try)
                self.rejected += r
            else:
                assert self.integrate is not None  # no error control: a fixed-step method
                q1, qd1 = self.integrate(self.accel, q, qd, self.dt)
                knots = [(0.0, q, qd, a0), (self.dt, q1, qd1, self.accel(q1, qd1))]
        old = self.n
        for t, q1, qd1, a1 in knots[1:]:
            if not _finite(q1, qd1, a1):
                raise Diverged("non-finite state")
            speed = float(np.linalg.norm(qd1))
            if speed > self.max_speed:
                raise Diverged(f"speed {speed:.4g} > {self.max_speed:.4g}")
            self._append(t0 + t, q1, qd1, a1)
        self.steps += self.n - old
        if self.scaling is not None:
            self._backward(old)

    def _step(self, i):
        """Step ``i`` at the fractions ``_CHECKS`` of it (cached: the knots are final): its acceleration limits as
        bounds on a constant ``u`` (the plan), its points ``(f, q', q'', q''')`` (the forward pass) and the bound of
        the fabric's own jerk on ``x`` (``TimeScaling.jerk_bound``)."""
        assert self.scaling is not None
        while len(self._steps) <= i:
            k = len(self._steps)
            h = self.tau[k + 1] - self.tau[k]
            lines, v, a, j = _step_bounds(self.Q, self.V, self.A, k, _CHECKS, h, self._limits)
            self._steps.append((Step(h, *lines), (_CHECKS, v, a, j), self.scaling.jerk_bound(j)))
        return self._steps[i]

    def _backward(self, old: int) -> None:
        """``X_i`` from the new horizon's end back to where it no longer changes (it only falls)."""
        assert self.scaling is not None
        for i in range(self.n - 2, self.fixed, -1):
            plan, _, x_jerk = self._step(i)
            new = self.scaling.controllable(plan, self.X[i + 1], min(self.xv[i], x_jerk))
            if i < old - 1 and new >= self.X[i]:
                break
            self.X[i] = new

    # ------------------------------------------------------------------ clock

    def _settle_start(self) -> float:
        """The clock at the start: ``σ_min²`` (or the plan's ``X_0`` if lower), ``u = 0``; the robot starts at rest
        (``q̇ = σ q' = 0``) and its acceleration ``x q''`` from ``q̈ = 0``, so the clock starts slow and ramps up."""
        if self.scaling is None:
            return 1.0
        while self.tau[self.n - 1] < self.scaling.horizon:
            self._extend()
        return min(self.X[0], self.scaling.sigma_min**2)

    def _line(self, i: int) -> tuple[np.ndarray, np.ndarray, float]:
        """The braking window at knot ``i`` (``time_scaling.braking_window`` over ``TimeScaling.window``): the knots
        ahead as ``(τ_k − τ_i, X_k)`` and ``V``, the slope ``|du/dτ|`` the jerk left over the plan's share allows
        where ``q'`` is largest ahead (``(c − c_p) j``: the fabric's own jerk is planned up to ``c_p j``)."""
        sc = self.scaling
        assert sc is not None
        return braking_window(self.tau, self.X, self.V, i, self.n, sc.window, sc.budgets[2])

    def _commit(self) -> None:
        """Fix the next step's ``v = du/dτ`` (the largest the limits allow) once its end's bound is final."""
        i = self.seg + 1
        horizon = self.scaling.horizon if self.scaling is not None else 0.0
        while self.n < i + 2 or self.tau[self.n - 1] < self.tau[i + 1] + horizon:
            self._extend()
        if i > 0:
            self.T[i] = self.T[i - 1] + self.D[i - 1]
        h = self.tau[i + 1] - self.tau[i]
        if self.scaling is None:
            self.v[i], self.u[i + 1], self.x[i + 1] = 0.0, 0.0, 1.0
        else:
            plan, points, _ = self._step(i)
            target = self.scaling.rate(self.x[i], plan, self.X[i + 1])
            bounds = (self.X[i + 1], self.xv[i + 1], self.tau[i + 2] - self.tau[i + 1])
            v, level = self.scaling.slope(self.x[i], self.u[i], h, points, bounds, target, self._line(i + 1))
            self.relaxed[level] += 1
            self.v[i], self.u[i + 1] = v, self.u[i] + v * h
            self.x[i + 1] = max(self.x[i] + (self.u[i] + 0.5 * v * h) * h, 0.0)
        self.D[i] = duration(math.sqrt(self.x[i]), 0.5 * self.u[i], 0.5 * self.v[i], h, math.sqrt(self.x[i + 1]))
        self.seg, self.fixed = i, i + 1

    def at(self, times: np.ndarray):
        """The reference ``(q_r, q̇_r, q̈_r)`` and clock ``σ`` at increasing real times (rows); re-planned first if
        the world changed since the knots ahead were integrated."""
        if self.world is not None and self.world.inputs.version != self._seen:
            if self._stale(self._now(float(times[0]))):
                self._replan(float(times[0]))
            self._seen = self.world.inputs.version
        seg = np.empty(len(times), dtype=int)
        for k, t in enumerate(times):
            while t >= self.T[self.seg] + self.D[self.seg]:
                self._commit()
            seg[k] = self.seg
        if self._motion:
            self._restore()
        return _sample(times, seg, self.T, self.x, self.u, self.v, self.tau, self.Q, self.V, self.A)

    def command(self, times: np.ndarray):
        """What the robot is sent at increasing real times: :meth:`at` through the rated-limit filter
        (``sim/rate_limit.py``; the reference itself while it keeps the ratings, i.e. unless the world changed
        under the plan). Returns ``(q, q̇, q̈, σ)``; ``limiter.limited`` counts the samples it changed."""
        q, qd, qdd, sigma = self.at(times)
        if self.limiter is not None:
            q, qd, qdd = self.limiter(times, q, qd, qdd)
        return q, qd, qdd, sigma
