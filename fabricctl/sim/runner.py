"""The runner: integrate the fabric as a reference generator and track it in MuJoCo by computed torque.

The reference (``sim/reference.py``) is the fabric integrated in its own time, interpolated by quintic Hermite
curves and run on the time-scaling clock that keeps the robot's rated limits; the robot is sent its command
(``Reference.command``: the reference through the rated-limit filter of ``sim/rate_limit.py``, the reference itself
unless the world changed under the plan), and at every MuJoCo step the joint torques are
``τ = M(q)(q̈_r + k_p (q_r − q) + k_d (q̇_r − q̇)) + c(q, q̇)`` (``mj_step1`` → torques → ``mj_step2``). Success is
judged on MuJoCo's state and contacts only; the minimum clearance is MuJoCo's distance, exact on every step
(``sim/clearance.py``). A non-finite state or a speed above ``max_speed`` is reported as a
divergence — the last line of defence: with barriers defined on every state and error control, it is a bug.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np
from numba import njit

from fabricctl.fabric.integrators import StepTooSmall
from fabricctl.geometry import rotation_angle_deg
from fabricctl.robots.description import RatedLimits
from fabricctl.sim.clearance import ClearanceMonitor
from fabricctl.sim.judge import Judge
from fabricctl.sim.motion import World
from fabricctl.sim.reference import Diverged, Integration, Reference, ToolSpeed


@dataclass(frozen=True)
class RunSettings:
    duration: float
    method: str = "rk43"
    dt: float = 0.01
    atol: float = 1e-4
    rtol: float = 1e-3
    min_dt: float = 1e-8
    kp: float = 400.0
    kd: float = 40.0
    tolerance: float = 0.05
    rest_speed: float = 0.05
    stop_at_rest: bool = False
    max_speed: float = 100.0
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    rated: RatedLimits | None = None
    """The robot's rated limits: judged, and kept by time scaling (``fabric/time_scaling.py``)."""
    time_scaling: bool = True
    jerk_limit: bool = True
    """Also fail a run whose reference jerk exceeds the rated jerk (else only reported in ``peaks``)."""
    goal_rotation: np.ndarray | None = None
    orientation_tolerance_deg: float | None = None
    """A pose goal judged on its orientation: the tracked site is at the target only within this angle of
    ``goal_rotation`` too, so a run does not end at rest while its hand still turns."""

    def turned_off(self, rotation: np.ndarray) -> float | None:
        """How far (deg) ``rotation`` is off the goal orientation beyond ``orientation_tolerance_deg`` (the angle
        of ``R*ᵀ R``); ``None`` within it or when the orientation is not judged."""
        if self.goal_rotation is None or self.orientation_tolerance_deg is None:
            return None
        angle = rotation_angle_deg(self.goal_rotation, rotation)
        return angle if angle > self.orientation_tolerance_deg else None

    @property
    def integration(self) -> Integration:
        """How the fabric is integrated into the reference the robot tracks."""
        return Integration(self.dt, self.method, self.atol, self.rtol, self.min_dt, self.max_speed, self.rated,
                           self.time_scaling)  # fmt: skip


@dataclass
class RunResult:
    id: str
    success: bool
    reason: str
    final_error: float
    duration_s: float
    path_length: float
    wall_s: float
    min_clearance: float | None = None
    """The minimum clearance over the run's MuJoCo states up to the failing one (:meth:`Simulation.clearance_now`),
    at most the scene's clearance range; ``≤ 0`` if the run failed by a contact, else ``≥ 0``; ``None`` in a world
    without obstacles."""
    min_clearance_t: float | None = None
    """Time (s) of the first state with ``min_clearance`` (a row of ``trajectory["t"]``)."""
    orientation_error_deg: float | None = None
    """Pose goals: the goal frame's final orientation error (deg)."""
    steps: int = 0
    rejected_steps: int = 0
    notes: list[str] = field(default_factory=list)
    """What the user should know about the start (e.g. inside a barrier's margin)."""
    peaks: dict = field(default_factory=dict)
    """Per joint, the run's peak speed, reference acceleration and jerk, and commanded torque, as shares of the
    rated limits (empty without them)."""
    replans: int = 0
    """How often the reference re-planned its look-ahead on a changed world (0 in a static one)."""
    limited: int = 0
    """Commanded samples the rated-limit filter changed (``sim/rate_limit.py``; 0 where the clock kept the ratings)."""
    slowest_clock: float = 1.0
    """The smallest time-scaling clock ``σ = dτ/dt`` of the run (1: the fabric ran at its own speed)."""
    trajectory: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def summary(self) -> dict:
        out = {
            "id": self.id,
            "success": self.success,
            "reason": self.reason,
            "final_error": round(self.final_error, 6),
            "duration_s": round(self.duration_s, 4),
            "path_length": round(self.path_length, 6),
            "wall_s": round(self.wall_s, 3),
            "steps": self.steps,
            "rejected_steps": self.rejected_steps,
        }
        if self.orientation_error_deg is not None:
            out["orientation_error_deg"] = round(self.orientation_error_deg, 3)
        if self.min_clearance is not None:
            out["min_clearance"] = round(self.min_clearance, 6)
            out["min_clearance_t"] = round(self.min_clearance_t, 3)
        if self.notes:
            out["notes"] = list(self.notes)
        if self.replans:
            out["replans"] = self.replans
        if self.limited:
            out["limited"] = self.limited
        if self.peaks:
            out["peaks"] = self.peaks
            out["slowest_clock"] = round(self.slowest_clock, 4)
        return out


class Simulation:
    """A compiled MuJoCo model with the system's joints, actuators, a ``tcp`` site and scene geoms; the clearance
    between the system and the scene is measured up to ``clearance_range`` (``sim/clearance.py``)."""

    def __init__(self, model: mujoco.MjModel, scene_geoms: list[str], point_dim: int = 3, clearance_range: float = 0.1):
        self.model = model
        self.clearance_range = clearance_range
        self.point_dim = point_dim
        self.data = mujoco.MjData(model)
        self.nq = model.nu
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self.scene_geoms = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in scene_geoms}
        self._Ma, self._e = np.zeros(model.nv), np.zeros(model.nv)
        self._warnings = self.data.warning.number  # a view: MuJoCo's warning counts
        self.warned = False
        self._scratch = mujoco.MjData(model)
        self._jac = np.zeros((3, model.nv))
        self._conaffinity = model.geom_conaffinity.copy()
        self.clearance = ClearanceMonitor(model, self.data, sorted(self.scene_geoms), clearance_range)

    def enable_obstacles(self, names: list[str] | None) -> None:
        """Only the named scene geoms collide (all if ``None``); the others are disabled for the run."""
        for g in self.scene_geoms:
            on = names is None or mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g) in names
            self.model.geom_conaffinity[g] = self._conaffinity[g] if on else 0
            self.model.geom_rgba[g, 3] = 1.0 if on else 0.0

    def reset(self, q: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.warned = False
        self.clearance.start()
        self.data.qpos[: self.nq] = q
        mujoco.mj_forward(self.model, self.data)

    def has_obstacles(self) -> bool:
        """Whether any scene geom collides in this run (:meth:`enable_obstacles`)."""
        return any(self.model.geom_conaffinity[g] for g in self.scene_geoms)

    def step(self, q_r, qd_r, a_r, kp: float, kd: float, q_out, qd_out, point_out, tau_out, applied_out) -> float:
        """One MuJoCo step tracking the reference; writes the state it started from (positions, velocities
        and the tool point, all consistent: ``mj_step1`` has just computed them), the torque commanded from it
        and the torque MuJoCo applied (clipped to the actuators' control range) into the ``*_out`` rows. Returns
        the minimum clearance up to that state (:meth:`clearance_now`); :attr:`warned`: whether MuJoCo has
        raised a warning since the last reset (it then resets the state)."""
        m, d = self.model, self.data
        mujoco.mj_step1(m, d)
        _track(d.qpos, d.qvel, d.site_xpos, self.site, q_r, qd_r, a_r, kp, kd, q_out, qd_out, point_out, self._e)
        mujoco.mj_mulM(m, d, self._Ma, self._e)
        _command(self._Ma, d.qfrc_bias, tau_out, d.ctrl)
        mujoco.mj_step2(m, d)
        self.warned = _applied(d.actuator_force, applied_out, self._warnings)
        return self.clearance_now()

    def clearance_now(self) -> float:
        """The minimum clearance up to the current state (``mj_step1`` or ``mj_forward`` has run on it): at most
        ``0`` when MuJoCo has a contact (the most negative ``dist`` of its contacts, robot self-contacts included),
        else at least ``0``."""
        c = self.clearance.update()
        d = self.data
        return min(c, 0.0, float(d.contact.dist.min())) if d.ncon else max(c, 0.0)

    def tool_speed(self, q: np.ndarray, qd: np.ndarray) -> float:
        """``‖J_tcp(q) q̇‖`` (on scratch data: the simulation's state is untouched)."""
        m, d = self.model, self._scratch
        d.qpos[: self.nq] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, self._jac, None, self.site)
        return float(np.linalg.norm(self._jac[:, : self.nq] @ qd))

    def point(self) -> np.ndarray:
        return self.data.site_xpos[self.site, : self.point_dim].copy()

    def contact_now(self) -> str | None:
        """Contact at the current configuration (runs collision detection)."""
        mujoco.mj_forward(self.model, self.data)
        return self.contact()

    def contact(self) -> str | None:
        """``scene_geom/system_geom`` of a system–scene contact, or ``self geom/geom`` of a robot's
        self-collision, if any (contacts of the last step)."""
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 not in self.scene_geoms and c.geom2 not in self.scene_geoms:
                name = lambda g: mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g)  # noqa: E731
                return f"self {name(c.geom1)}/{name(c.geom2)}"
            for g in (c.geom1, c.geom2):
                if g in self.scene_geoms:
                    other = c.geom2 if g == c.geom1 else c.geom1
                    return f"{mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g)}" + (
                        f"/{mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, other) or other}"
                    )
        return None


@njit(cache=True, nogil=True)
def _track(qpos, qvel, site_xpos, site, q_r, qd_r, a_r, kp, kd, q_out, qd_out, point_out, e_out):
    """Copy the state ``mj_step1`` computed (joints, site point) into the rows ``*_out``; ``e_out`` the tracking
    acceleration ``q̈_r + k_p (q_r − q) + k_d (q̇_r − q̇)``."""
    for j in range(q_out.size):
        q_out[j], qd_out[j] = qpos[j], qvel[j]
        e_out[j] = a_r[j] + kp * (q_r[j] - qpos[j]) + kd * (qd_r[j] - qvel[j])
    for k in range(point_out.size):
        point_out[k] = site_xpos[site, k]


@njit(cache=True, nogil=True)
def _command(Ma, bias, tau_out, ctrl):
    """``τ = M a + c`` into the row ``tau_out`` and MuJoCo's controls."""
    for j in range(tau_out.size):
        tau_out[j] = Ma[j] + bias[j]
        ctrl[j] = tau_out[j]


@njit(cache=True, nogil=True)
def _applied(force, applied_out, warnings):
    """Copy the actuator forces MuJoCo applied into ``applied_out``; whether any warning count is positive."""
    for j in range(applied_out.size):
        applied_out[j] = force[j]
    return (warnings > 0).any()


Accel = Callable[[np.ndarray, np.ndarray], np.ndarray]


class ReferenceSource(Protocol):
    """What the runner tracks: a compiled controller (``fabricctl.Controller``) starts the reference."""

    def reference(self, q0: np.ndarray, tool_speed: ToolSpeed | None = None) -> Reference: ...


_MJ_WARNINGS = {
    mujoco.mjtWarning.mjWARN_INERTIA: "bad inertia (a mass matrix that is not positive definite)",
    mujoco.mjtWarning.mjWARN_CONTACTFULL: "contact buffer overflow",
    mujoco.mjtWarning.mjWARN_CNSTRFULL: "constraint buffer overflow",
    mujoco.mjtWarning.mjWARN_BADQPOS: "simulation unstable (bad positions)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "simulation unstable (bad velocities)",
    mujoco.mjtWarning.mjWARN_BADQACC: "simulation unstable (bad accelerations)",
    mujoco.mjtWarning.mjWARN_BADCTRL: "bad control (torques not finite)",
}


def mujoco_warning(data: mujoco.MjData) -> str | None:
    """MuJoCo's own warning (``mjData.warning``) raised since the last reset, as a failure reason, or None."""
    for kind, text in _MJ_WARNINGS.items():
        if data.warning[kind].number:
            return f"MuJoCo: {text}, dof/index {data.warning[kind].lastinfo}"
    return None



def run(
    problem_id: str,
    source: ReferenceSource | Accel,
    sim: Simulation,
    q0: np.ndarray,
    target: np.ndarray,
    settings: RunSettings,
    world: World | None = None,
) -> RunResult:
    """Run one problem to its time limit (or to rest at the target if ``stop_at_rest``).

    ``source`` is the controller whose reference the robot tracks (``fabricctl.Controller``, as the CLI runs it),
    or a bare ``accel(q, q̇)`` integrated by ``settings.integration``. Each control interval ``h`` of real time
    advances the fabric by ``Δτ = σ h + ½ σ̇ h²`` of its own time (``σ ≡ 1`` without rated limits or time
    scaling). Recorded at every MuJoCo step (1 ms): time, MuJoCo joint positions and velocities, the reference
    position and acceleration, the commanded torque and the tool point, each row one consistent state; a contact
    in any of them (the final one included) fails the run.

    ``min_clearance`` is the minimum clearance (``sim/clearance.py``) over these states up to the failing one.

    A moving ``world`` (``sim/motion.py``; ``source`` a controller) places its obstacles' mocap bodies before
    every MuJoCo step and gives the controller the obstacles' poses, velocities and the goal at the start of every
    control interval, before the reference is read: the reference re-plans on them (``sim/reference.py``).
    ``target`` is the final goal."""
    wall0 = time.perf_counter()
    h = settings.dt
    rated = settings.rated
    if hasattr(source, "reference"):
        start = source.reference
    else:
        integration = settings.integration
        start = lambda q, tool_speed=None: integration.start(source, q, tool_speed)  # noqa: E731
    n_sub = max(1, round(h / sim.model.opt.timestep))
    fractions = np.arange(n_sub) / n_sub
    n_steps = math.ceil(settings.duration / h)
    judge = Judge(rated, settings.lower, settings.upper, clip_steps=n_sub)
    q0 = np.array(q0, dtype=float)
    nq, dim = q0.shape[0], sim.point_dim
    sim.reset(q0)
    blocks: list[tuple[np.ndarray, ...]] = []
    seen: list[np.ndarray] = []  # a moving world: the mocap bodies and the goal at every step
    settled_at, failure, reference = None, None, None
    clearance, clearance_t = sim.clearance_range, 0.0
    t, slowest = 0.0, 1.0
    tool = sim.tool_speed if rated is not None and rated.tool_speed is not None else None
    for k in range(n_steps):
        times = k * h + fractions * h
        if world is not None:
            world.observe(source, times[0])
        try:
            if reference is None:  # integrates the fabric's first horizon: may diverge too
                reference = start(q0, tool_speed=tool)
            Qr, Vr, Ar, sigma = reference.command(times)
        except StepTooSmall as exc:
            failure = f"stiff at t={t:.3f}s: {exc}"
            break
        except (Diverged, FloatingPointError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError) as exc:
            failure = f"diverged at t={t:.3f}s: {exc}"
            break
        Q, V, P = np.empty((n_sub, nq)), np.empty((n_sub, nq)), np.empty((n_sub, dim))
        U, F, C = np.empty((n_sub, nq)), np.empty((n_sub, nq)), np.empty(n_sub)
        if world is not None:
            W = np.empty((n_sub, sim.model.nmocap * 3 + len(target)))
        for i in range(n_sub):
            if world is not None:
                world.place(sim.data, times[i])
                W[i] = np.concatenate([sim.data.mocap_pos.reshape(-1), world.goal(times[i])])
            C[i] = sim.step(Qr[i], Vr[i], Ar[i], settings.kp, settings.kd, Q[i], V[i], P[i], U[i], F[i])
            if failure is not None:
                continue
            if sim.warned:  # MuJoCo reset the state: the run ends here
                failure, at = f"{mujoco_warning(sim.data)} at t={times[i]:.3f}s", i
            elif sim.data.ncon and (hit := sim.contact()) is not None:
                failure, at = f"contact {hit} at t={times[i]:.3f}s", i
        verdict = judge.block(times, Q, V, U)
        if verdict is not None and (failure is None or verdict[0] < at):
            failure, at = verdict[1], verdict[0]
        c = C[at] if failure else C[-1]
        if c < clearance:
            clearance, clearance_t = float(c), float(times[int(np.argmax(C <= c))])
        blocks.append((times, Q, V, Qr, Ar, U, F, P))
        if world is not None:
            seen.append(W)
        t = (k + 1) * h
        slowest = min(slowest, float(sigma.min()))
        if failure:
            break
        err = float(np.linalg.norm(P[-1] - target))
        arrived = err < settings.tolerance and settings.turned_off(sim.data.site_xmat[sim.site].reshape(3, 3)) is None
        if arrived and float(np.linalg.norm(V[-1])) < settings.rest_speed:
            if settled_at is None:
                settled_at = t
            if settings.stop_at_rest:
                break
        else:
            settled_at = None
    if world is not None:
        world.place(sim.data, t)
    mujoco.mj_forward(sim.model, sim.data)  # the final state, consistent
    q_last = reference.command(np.array([t]))[0] if reference is not None and failure is None else q0[None, :]
    c = sim.clearance_now()
    if not blocks:  # no step ran: the start is the run's only state
        clearance, clearance_t = c, t
    if failure is None:
        if c < clearance:
            clearance, clearance_t = c, t
        if sim.data.ncon and (hit := sim.contact()) is not None:
            failure = f"contact {hit} at t={t:.3f}s"
    last = (np.array([t]), sim.data.qpos[None, :nq].copy(), sim.data.qvel[None, :nq].copy(), q_last,
            np.zeros((1, nq)), sim.data.ctrl[None, :nq].copy(), sim.data.actuator_force[None, :nq].copy(),
            sim.data.site_xpos[None, sim.site, :dim].copy())
    ts, qs, qds, qrs, qdd_r, taus, applied, pts = (np.concatenate(p) for p in zip(*blocks, last, strict=True))
    traj = {"t": ts, "q": qs, "qd": qds, "q_ref": qrs, "qdd_ref": qdd_r, "tau": taus, "tau_applied": applied,
            "point": pts}
    if world is not None:  # where the moving obstacles (mocap bodies, in order) and the goal were at each state
        last_w = np.concatenate([sim.data.mocap_pos.reshape(-1), world.goal(t)])[None]
        W = np.concatenate([*seen, last_w])
        traj["mocap"] = W[:, : sim.model.nmocap * 3].reshape(len(W), -1, 3)
        traj["goal"] = W[:, sim.model.nmocap * 3 :]
    peaks, over_acc, over_jerk = judge.reference(ts[:-1], qdd_r[:-1])
    if over_acc or over_jerk:
        peaks["over"] = [o for o in (over_acc, over_jerk) if o]
    failure = failure or over_acc or (over_jerk if settings.jerk_limit else None)
    final_err = float(np.linalg.norm(pts[-1] - target))
    path = float(np.sum(np.linalg.norm(np.diff(traj["point"], axis=0), axis=1)))
    speed = float(np.linalg.norm(qds[-1]))
    if failure:
        success, reason = False, failure
    elif settled_at is not None:
        success, reason = True, "reached"
    elif final_err >= settings.tolerance:
        success, reason = False, f"timeout: stalled {final_err:.3f} m short of the target"
    elif (off := settings.turned_off(sim.data.site_xmat[sim.site].reshape(3, 3))) is not None:
        success, reason = False, (f"timeout: at the target position, {off:.1f}° off its orientation (tolerance "
                                  f"{settings.orientation_tolerance_deg:g}°)")  # fmt: skip
    else:
        success, reason = False, f"timeout: at the target but not at rest (joint speed {speed:.3f})"
    return RunResult(
        problem_id,
        success,
        reason,
        final_err,
        settled_at if settled_at is not None else t,
        path,
        time.perf_counter() - wall0,
        steps=reference.steps if reference is not None else 0,
        replans=reference.replans if reference is not None else 0,
        limited=reference.limiter.limited if reference is not None and reference.limiter is not None else 0,
        rejected_steps=reference.rejected if reference is not None else 0,
        min_clearance=clearance if sim.has_obstacles() else None,
        min_clearance_t=clearance_t if sim.has_obstacles() else None,
        peaks=peaks,
        slowest_clock=slowest,
        trajectory=traj,
    )
