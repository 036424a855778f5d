"""A loaded scene ready to run: its system, MuJoCo model, obstacles and run settings."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from fabricctl.compile import PointSystem, RobotSystem
from fabricctl.config.behavior import BehaviorConfig
from fabricctl.config.errors import unknown_name_hint
from fabricctl.config.scene import (
    PointSystemConfig,
    PoseTargetConfig,
    ProblemConfig,
    SceneConfig,
    obstacle_geometry,
)
from fabricctl.controller import Controller, Goal, compile_world
from fabricctl.experiments.start_check import tight_start
from fabricctl.fabric import Fabric
from fabricctl.geometry import Box, Circle, Solid, quat_matrix, rotation_angle_deg
from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.cubbies import Cubby, CubbySet
from fabricctl.robots import Robot, load_robot
from fabricctl.robots.ik import solve_ik
from fabricctl.sim.motion import Track, World
from fabricctl.sim.robot_model import add_robot
from fabricctl.sim.runner import RunResult, RunSettings, Simulation, run
from fabricctl.sim.scene_model import add_obstacles, add_point, new_spec


class NoStart(ValueError):
    """No collision-free IK configuration reaches a cubby's target; ``ik_error`` (m): the smallest position error
    of the IK solutions (0 where they reach it, in contact)."""

    def __init__(self, ik_error: float, message: str):
        super().__init__(message)
        self.ik_error = ik_error


@dataclass
class SceneRuntime:
    config: SceneConfig
    base_dir: Path
    system: PointSystem | RobotSystem
    sim: Simulation
    settings: RunSettings
    circles: list[tuple[np.ndarray, float]]
    obstacle_names: list[str]
    boxes: list[Box] = field(default_factory=list)
    """Every box of the scene (listed ones and cubby walls); a problem's own are :meth:`problem_world`'s."""
    cubbies: dict[str, Cubby] = field(default_factory=dict)
    box_names: list[str] = field(default_factory=list)
    _starts: dict[str, np.ndarray] = field(default_factory=dict)
    start_notes: dict[str, str] = field(default_factory=dict)
    """Cubbies whose start has less than ``cubbies.start_clearance``: how close it is."""
    obstacles: list[Circle | Box | Solid] = field(default_factory=list)
    """The listed obstacles (``obstacles:``, in order) then the cubby walls."""
    obstacle_geoms: list[list[str]] = field(default_factory=list)
    """The MuJoCo geoms of each obstacle."""
    goal_sites: dict[str, int] = field(default_factory=dict)
    """MuJoCo site of each pose goal's frame."""
    _by_name: dict[str, int] = field(default_factory=dict, repr=False)
    _clearance: Any = field(default=None, repr=False)

    @staticmethod
    def build(config: SceneConfig, base_dir: Path, robot: Robot | None = None) -> SceneRuntime:
        """The scene's system, MuJoCo model and settings; ``robot`` is the scene's robot if already loaded (without
        the scene's ``joint_limits``, which need a robot of their own)."""
        obstacles = [obstacle_geometry(o, i, base_dir) for i, o in enumerate(config.obstacles)]
        sysc = config.system
        spec = new_spec(config.tracking.dt, gravity=not isinstance(sysc, PointSystemConfig))
        lower = upper = rated = None
        if isinstance(sysc, PointSystemConfig):
            system = PointSystem(sysc.dim)
            add_point(spec, sysc.dim, sysc.radius, sysc.mass)
        else:
            limits = None if sysc.joint_limits is None else (sysc.joint_limits.lower, sysc.joint_limits.upper)
            if robot is None or limits is not None:
                robot = load_robot(base_dir / sysc.robot, base_pose=tuple(sysc.base_pose), joint_limits=limits)
            system = RobotSystem(robot)
            add_robot(spec, robot)
            lower, upper, rated = robot.lower, robot.upper, robot.rated
        cubbies: dict[str, Cubby] = {}
        if config.cubbies is not None:
            cc = config.cubbies
            for sc in cc.sets:
                cs = CubbySet(
                    sc.name, sc.rows, sc.cols, np.array(sc.opening), sc.yaw, tuple(sc.row_names), cc.size, cc.wall,
                    cc.target_depth, sc.posts,
                )
                obstacles.extend(cs.walls())
                cubbies.update({c.name: c for c in cs.cubbies()})
        geoms = add_obstacles(spec, obstacles, frozenset(i for i, o in enumerate(config.obstacles) if o.motion))
        names = [g[0] for g in geoms]
        frames = sorted({p.target.frame for p in config.problems if isinstance(p.target, PoseTargetConfig)})
        if frames and isinstance(system, PointSystem):
            raise ValueError("pose goals need a robot: a point system's targets are positions")
        for frame in frames:
            add_frame_site(spec, system.robot, frame, f"goal:{frame}")
        model = spec.compile()
        sim = Simulation(
            model,
            [g for gs in geoms for g in gs],
            sysc.dim if isinstance(sysc, PointSystemConfig) else 3,
            config.success.clearance_range,
        )
        sites = {f: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"goal:{f}") for f in frames}
        s = config.success
        settings = RunSettings(
            duration=config.duration,
            method=config.integrator.method,
            dt=config.integrator.dt,
            atol=config.integrator.atol,
            rtol=config.integrator.rtol,
            min_dt=config.integrator.min_dt,
            kp=config.tracking.kp,
            kd=config.tracking.kd,
            tolerance=s.tolerance,
            rest_speed=s.rest_speed,
            stop_at_rest=s.stop_at_rest,
            max_speed=s.max_speed,
            lower=lower,
            upper=upper,
            rated=rated,
            time_scaling=config.tracking.time_scaling,
            jerk_limit=s.jerk_limit,
        )
        circles = [(np.array(o.center, dtype=float), o.radius) for o in obstacles if isinstance(o, Circle)]
        boxes = [o for o in obstacles if isinstance(o, Box)]
        box_names = [n for n, o in zip(names, obstacles, strict=True) if isinstance(o, Box)]
        return SceneRuntime(
            config, base_dir, system, sim, settings, circles, names, boxes, cubbies, box_names,
            obstacles=obstacles, obstacle_geoms=geoms, goal_sites=sites,
        )

    def problems(self) -> list[ProblemConfig]:
        """The scene's problems: listed ones, or its default cubby pairs."""
        if self.config.problems or self.config.cubbies is None:
            return list(self.config.problems)
        return [self.cubby_problem(a, b) for a, b in self.config.cubbies.default]

    def cubby_problem(self, start: str, goal: str) -> ProblemConfig:
        """Start at rest inside cubby ``start`` (IK, collision-free), target cubby ``goal``'s target point."""
        for name in (start, goal):
            if name not in self.cubbies:
                raise ValueError(
                    f"unknown cubby {name!r}; " + unknown_name_hint(name, list(self.cubbies), what="cubbies")
                )
        return ProblemConfig(
            id=f"{start}->{goal}",
            start=list(self.start_configuration(start)),
            target=list(self.cubbies[goal].target),
            goal_cubby=goal,
        )

    def start_configuration(self, cubby: str) -> np.ndarray:
        """A collision-free configuration with the tool at the cubby's centre, pointing into it (a failure,
        :class:`NoStart`, is kept too)."""
        if cubby not in self._starts:
            try:
                self._starts[cubby] = self._reach(self.cubbies[cubby])
            except NoStart as exc:
                self._starts[cubby] = exc
        found = self._starts[cubby]
        if isinstance(found, NoStart):
            raise found
        return found

    def _reach(self, c: Cubby) -> np.ndarray:
        """IK from seeds facing the cubby, the tool along ``−n`` or tilted down by 20° / 35°: the first
        collision-free solution with ``cubbies.start_clearance`` between spheres and walls, else the clearest one,
        noted in :attr:`start_notes` (reported with every problem that starts there). Only if none of these
        seeds is collision-free, a wider set (tool tilted up to 50° down or 20° up, other shoulder, elbow and
        wrist angles) is tried the same way."""
        robot = self.system.robot
        x, y, yaw = robot.base_pose
        base_yaw = float(np.arctan2(c.target[1] - y, c.target[0] - x) - yaw)
        clearance = self._clearance_map()
        wanted = self.config.cubbies.start_clearance
        best, best_err = None, (np.inf, None)
        first = [(t, lift, -2.0, w) for t in (0.0, 0.35, 0.6) for lift, w in
                 ((0.3, 0.0), (0.0, 0.0), (0.6, 0.0), (0.3, 0.5), (0.3, -0.5))]
        wider = [(t, lift, e, w) for t in (-0.35, 0.0, 0.35, 0.6, 0.9) for lift in (-0.3, 0.0, 0.3, 0.6, 0.9)
                 for e in (-2.0, -1.2, -2.6) for w in (0.0, 0.5, -0.5)]
        for seeds in (first, [s for s in wider if s not in first]):
            if best is not None:
                break
            for tilt, lift, elbow, wrist in seeds:
                approach = -c.normal * np.cos(tilt) - np.array([0.0, 0.0, np.sin(tilt)])
                seed = np.array([base_yaw, lift, 0.0, elbow, wrist, 2.3, 0.78])
                q, err = solve_ik(robot, "tcp", c.target, approach, seed, margin=0.15)
                self.sim.reset(q)
                hit = self.sim.contact_now()
                if err < 1e-3 and hit is None:
                    gap = clearance(q)
                    if gap >= wanted:
                        return q
                    if best is None or gap > best[0]:
                        best = (gap, q)
                elif err < best_err[0]:
                    best_err = (err, hit)
        if best is None:
            raise NoStart(
                best_err[0],
                f"cubby {c.name!r}: no collision-free configuration reaches its target {c.target.round(3).tolist()} "
                f"(best IK error {best_err[0]:.3f} m, contact {best_err[1]}); move the shelf or the base pose"
            )
        self.start_notes[c.name] = (
            f"start in {c.name}: no IK solution with {wanted:g} m between the collision spheres and the walls; "
            f"the clearest has {best[0]:.4f} m"
        )
        return best[1]

    def banded_start(self, q0: np.ndarray, clearance: float, joint: float, gap: float, seed: float) -> np.ndarray:
        """A start near ``q0`` at the edge of the barriers' margins (a family's ``start_band``, ``joint_gap``): joint
        ``joint`` (unless ``-1``) put ``gap`` from its nearer limit, then ``q0`` moved along a random joint-space
        direction ``d`` until the smallest sphere–wall clearance is ``clearance`` (unless NaN): the root of
        ``c(q0 + s d) − clearance`` on the first bracket of ``s ∈ (0, 0.8]`` rad, by bisection. Draws whose start
        has a MuJoCo contact (the real geometry) or leaves the joint limits are redrawn; ``q0`` if none of 40 is
        clear (so a family problem always has a start)."""
        robot = self.system.robot
        rng = np.random.default_rng(int(seed))
        c_of = self._clearance_map()
        lo, hi = robot.lower, robot.upper
        j = int(joint) % len(q0) if joint >= 0 else -1  # a drawn joint index, for any number of joints
        for _ in range(40):
            q = np.array(q0, dtype=float)
            if j >= 0:
                q[j] = lo[j] + gap if q[j] - lo[j] < hi[j] - q[j] else hi[j] - gap
            d = rng.normal(size=q.size)
            if j >= 0:
                d[j] = 0.0
            d /= np.linalg.norm(d)
            if not math.isnan(clearance):
                q = self._to_clearance(q, d, clearance, c_of, lo, hi)
                if q is None:
                    continue
            if np.any(q < lo) or np.any(q > hi):
                continue
            self.sim.reset(q)
            if self.sim.contact_now() is None:
                return q
        return np.array(q0, dtype=float)

    @staticmethod
    def _to_clearance(q, d, target, c_of, lo, hi, step=0.02, reach=0.8):
        """``q + s d`` with ``c = target`` on the first sign change of ``c − target`` along ``s`` (bisection)."""
        f0 = c_of(q) - target
        if f0 == 0.0:
            return q
        a, s = 0.0, step
        while s <= reach:
            p = q + s * d
            if np.any(p < lo) or np.any(p > hi):
                return None
            if (c_of(p) - target) * f0 <= 0.0:
                b = s
                for _ in range(30):
                    m = 0.5 * (a + b)
                    if (c_of(q + m * d) - target) * f0 > 0.0:
                        a = m
                    else:
                        b = m
                return q + b * d
            a, s = s, s + step
        return None

    def _clearance_map(self):
        """``q ↦`` smallest distance of the robot's collision spheres to the scene's boxes (built once)."""
        if self._clearance is None:
            self._clearance = self._new_clearance_map()
        return self._clearance

    def _new_clearance_map(self):
        robot = self.system.robot
        kin = robot.kinematics()
        pts = robot.moving_points
        m = SpheresToBoxes(kin, [p.name for p in pts], np.array([p.radius for p in pts]),
                           np.array([b.center for b in self.boxes]), np.array([b.rotation() for b in self.boxes]),
                           np.array([0.5 * b.size for b in self.boxes]))

        def clearance(q: np.ndarray) -> float:
            kin.update(q, np.zeros_like(q))
            return float(m(q, np.zeros_like(q))[0].min())

        return clearance

    def problem(self, problem_id: str) -> ProblemConfig:
        for p in self.problems():
            if p.id == problem_id:
                return p
        if "->" in problem_id and self.cubbies:
            return self.cubby_problem(*problem_id.split("->", 1))
        raise KeyError(f"no problem {problem_id!r}; known: {', '.join(p.id for p in self.problems())}")

    def world_indices(self, problem: ProblemConfig) -> list[int]:
        """Indices (into :attr:`obstacles`) of the obstacles ``problem`` sees: those it lists (by index into
        the scene's ``obstacles:`` or by name), all listed ones if it lists none, and every cubby wall."""
        n = len(self.config.obstacles)
        if problem.obstacles is None:
            return list(range(len(self.obstacles)))
        if len(self._by_name) != n:
            self._by_name = {name: i for i, name in enumerate(self.obstacle_names[:n])}
        by_name = self._by_name
        chosen = [by_name[o] if isinstance(o, str) else o for o in problem.obstacles]
        return sorted(set(chosen)) + list(range(n, len(self.obstacles)))

    def problem_world(self, problem: ProblemConfig) -> list[Circle | Box | Solid]:
        """The obstacles ``problem`` sees (:meth:`world_indices`)."""
        return [self.obstacles[i] for i in self.world_indices(problem)]

    def problem_circles(self, problem: ProblemConfig) -> list[tuple[np.ndarray, float]]:
        world = self.problem_world(problem)
        return [(np.array(o.center, dtype=float), o.radius) for o in world if isinstance(o, Circle)]

    def problem_limits(self, problem: ProblemConfig) -> tuple[np.ndarray, np.ndarray] | None:
        if problem.joint_limits is None:
            return None
        return np.array(problem.joint_limits.lower), np.array(problem.joint_limits.upper)

    def compile(self, behavior: BehaviorConfig, problem: ProblemConfig, *, fast: bool = True) -> Fabric:
        """The fabric of ``behavior`` for ``problem``: its target, obstacles, limits and target cubby. ``fast``
        evaluates it through the flat plan (fabric/plan.py); the tree stays the reference."""
        cubby = self.cubbies.get(problem.goal_cubby) if problem.goal_cubby else None
        return compile_world(behavior, self.system, self.goal(problem), self.problem_world(problem),
                             self.problem_limits(problem), list(self.cubbies.values()), cubby, fast=fast)  # fmt: skip

    def goal(self, problem: ProblemConfig) -> Goal:
        """``problem``'s target: a position of the tool point, or a pose of a frame."""
        pose = problem.target if isinstance(problem.target, PoseTargetConfig) else None
        orientation = np.array(pose.orientation, dtype=float) if pose and pose.orientation else None
        return Goal(np.array(problem.position(), dtype=float), pose.frame if pose else None, orientation)

    def controller(self, behavior: BehaviorConfig, problem: ProblemConfig) -> Controller:
        """The controller of ``behavior`` for ``problem`` (:meth:`compile`), integrated as the scene says: the
        object :meth:`run_problem` runs, and a library user gets."""
        robot = getattr(self.system, "robot", None)
        fabric = self.compile(behavior, problem)
        return Controller(fabric, self.system.nq, self.settings.integration, robot, self.goal(problem),
                          self.problem_world(problem))  # fmt: skip

    def run_problem(self, behavior: BehaviorConfig, problem: ProblemConfig) -> RunResult:
        target = np.array(problem.position(), dtype=float)
        world = self.world_indices(problem)
        limits = self.problem_limits(problem)
        settings = self.settings if limits is None else replace(self.settings, lower=limits[0], upper=limits[1])
        controller = self.controller(behavior, problem)
        fabric = controller.fabric
        self.sim.enable_obstacles([g for i in world for g in self.obstacle_geoms[i]])
        pose = problem.target if isinstance(problem.target, PoseTargetConfig) else None
        tol = self.config.success.orientation_tolerance_deg
        if pose is not None and pose.orientation is not None and tol is not None:  # at rest only once turned too
            settings = replace(settings, goal_rotation=quat_matrix(pose.orientation), orientation_tolerance_deg=tol)
        self.sim.site = self.goal_sites[pose.frame] if pose else self.tcp_site
        q0 = np.array(problem.start, dtype=float)
        notes = [n for c, n in self.start_notes.items() if np.array_equal(self._starts[c], q0)]
        notes += tight_start(fabric, q0, [self.obstacle_names[i] for i in world if isinstance(self.obstacles[i], Box)])
        moving = self.world_motion(problem, controller.goal.position)
        if moving is not None:
            target = moving.final_goal()
        result = run(problem.id, controller, self.sim, q0, target, settings, moving)
        result.notes = notes + fabric.start_notes
        if pose is not None and pose.orientation is not None:
            self._judge_orientation(result, pose)
        return result

    def world_motion(self, problem: ProblemConfig, goal: np.ndarray) -> World | None:
        """The moving obstacles ``problem`` sees (by their index in its world) and its goal changes from ``goal``;
        ``None`` if nothing moves."""
        tracks = []
        for j, i in enumerate(self.world_indices(problem)):
            motion = self.config.obstacles[i].motion if i < len(self.config.obstacles) else None
            if motion is not None:
                body = mujoco.mj_name2id(self.sim.model, mujoco.mjtObj.mjOBJ_BODY, self.obstacle_names[i])
                center = np.array(self.obstacles[i].center, dtype=float)
                tracks.append((j, int(self.sim.model.body_mocapid[body]), Track(center, motion)))
        if not tracks and not problem.goal_changes:
            return None
        return World(tracks, np.array(goal, dtype=float), list(problem.goal_changes))

    @property
    def tcp_site(self) -> int:
        return mujoco.mj_name2id(self.sim.model, mujoco.mjtObj.mjOBJ_SITE, "tcp")

    def _judge_orientation(self, result: RunResult, pose: PoseTargetConfig) -> None:
        """``orientation_error_deg``: the angle of ``R_goalᵀ R`` of the goal frame in MuJoCo's final state; with
        ``success.orientation_tolerance_deg`` a larger one fails the run."""
        R = self.sim.data.site_xmat[self.sim.site].reshape(3, 3)
        result.orientation_error_deg = rotation_angle_deg(quat_matrix(pose.orientation), R)
        tol = self.config.success.orientation_tolerance_deg
        if tol is not None and result.success and result.orientation_error_deg > tol:
            result.success = False
            result.reason = f"orientation {result.orientation_error_deg:.1f}° off the goal (tolerance {tol:g}°)"


def add_frame_site(spec: mujoco.MjSpec, robot, frame: str, name: str) -> None:
    """A MuJoCo site at the Pinocchio frame ``frame`` of ``robot``: on the body of the link the frame hangs
    from, at the frame's placement relative to that link (a link itself: at its origin)."""
    import pinocchio as pin

    model = robot.model
    fid = robot.frame_id(frame)
    link = fid
    while model.frames[link].type != pin.FrameType.BODY or spec.body(model.frames[link].name) is None:
        if model.frames[link].parentFrame == link:
            raise ValueError(f"pose goal frame {frame!r} is on no link of the robot")
        link = model.frames[link].parentFrame
    rel = model.frames[link].placement.inverse() * model.frames[fid].placement
    q = pin.Quaternion(rel.rotation)
    spec.body(model.frames[link].name).add_site(
        name=name, pos=list(rel.translation), quat=[q.w, q.x, q.y, q.z], size=[0.01, 0.0, 0.0], group=4
    )


def with_base_offset(config: SceneConfig, offset: tuple[float, float, float]) -> SceneConfig:
    """The scene with its robot base moved by ``(Δx, Δy, Δθ)``: ``base_pose + offset`` (world-frame translation,
    yaw added); the obstacles and cubbies stay where they are. Point systems have no base: only a zero offset."""
    if not any(offset):
        return config
    if isinstance(config.system, PointSystemConfig):
        raise ValueError(f"scene {config.name!r}: a point system has no base to offset (offset {list(offset)})")
    pose = [float(p + d) for p, d in zip(config.system.base_pose, offset, strict=True)]
    return config.model_copy(update={"system": config.system.model_copy(update={"base_pose": pose})})


def build_with_base_offset(config: SceneConfig, base_dir: Path, offset: tuple[float, float, float]) -> SceneRuntime:
    """:meth:`SceneRuntime.build` of the scene with its robot base moved by ``offset``."""
    return SceneRuntime.build(with_base_offset(config, offset), base_dir)
