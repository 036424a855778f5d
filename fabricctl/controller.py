"""The unit a user holds: a behaviour compiled once for a robot and a world, stepped in the user's control loop.

    import fabricctl

    ctl = fabricctl.Controller.from_files("behaviors/franka/generic.yaml", "behaviors/robots/panda.yaml",
                                          goal=[0.5, 0.1, 0.4], obstacles=[{"type": "box", "center": [0.6, 0, 0.2],
                                                                            "size": [0.2, 0.6, 0.02]}])
    ctl.begin(q0)                           # a run starts at q0 (a planner layer plans its path here)
    qdd = ctl.accel(q, qd)                  # one control tick: the measured state in, the fabric's q̈ out
    ref = ctl.stream(q0, period=0.001)      # or a reference for a position/velocity-commanded robot
    q_r, qd_r, qdd_r = ref.step()           # the reference one control period later (rated-limit clock)

The CLI's runner tracks the same object's reference (``SceneRuntime.controller``), so a library run and a CLI run
of one problem give the same bits. Goal and obstacles are runtime inputs of the compiled fabric:
:meth:`Controller.set_goal`, :meth:`Controller.set_obstacle_pose` and :meth:`Controller.set_obstacles` update the
parameters the fabric reads at every evaluation (no recompile, no new numba compilation; an obstacle's update and a
goal's cost less than one evaluation: ``benchmarks/bench_controller.py``), and afterwards the controller equals
one compiled with that goal and world (``tests/test_controller.py``).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import TypeAdapter, ValidationError

from fabricctl.compile import PointSystem, RobotSystem, compile_fabric
from fabricctl.config.behavior import BehaviorConfig, LayerConfig
from fabricctl.config.load import LoadedBehavior, load_behavior, load_robot_file
from fabricctl.config.scene import Obstacle, obstacle_geometry
from fabricctl.fabric import Fabric
from fabricctl.geometry import Box, Circle, Solid, quat_matrix
from fabricctl.robots import Robot
from fabricctl.sim.reference import Integration, Reference, ToolSpeed

BehaviorLike = str | Path | LoadedBehavior | BehaviorConfig | Mapping[str, Any]
"""A behaviour file, a loaded one, its model, or the model as a mapping (inline layers only)."""
ObstacleLike = Box | Circle | Solid | Mapping[str, Any]
"""A geometry, or an obstacle as a scene file writes it (``{type: box, center, size, rpy}``, …)."""

_OBSTACLE: TypeAdapter[Any] = TypeAdapter(Obstacle)


@dataclass(frozen=True)
class Goal:
    """Where the objective attracts: ``position`` (3,) of ``frame`` (the tool point ``tcp`` if ``None``), and for a
    pose goal the frame's ``orientation`` (quaternion ``wxyz``)."""

    position: np.ndarray
    frame: str | None = None
    orientation: np.ndarray | None = None


@dataclass
class Controller:
    """A compiled fabric with the integration settings of its reference.

    :meth:`accel` is one control tick (checked inputs, clear errors); :meth:`reference` / :meth:`stream` integrate
    the fabric from rest into the reference a robot tracks, on the rated-limit clock when the robot has limits and
    ``integration.time_scaling`` is on."""

    fabric: Fabric
    nq: int
    integration: Integration = field(default_factory=Integration)
    robot: Robot | None = None
    goal: Goal | None = None
    world: list[Box | Circle | Solid] = field(default_factory=list)
    """The obstacles the fabric sees (geometry)."""
    _build: dict[str, Any] = field(default_factory=dict, repr=False)
    _warned: set[int] = field(default_factory=set, repr=False)
    _begun: bool = field(default=False, repr=False)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_files(
        cls,
        behavior: BehaviorLike,
        robot: str | Path | Robot,
        goal: Sequence[float] | np.ndarray,
        *,
        frame: str | None = None,
        orientation: Sequence[float] | np.ndarray | None = None,
        obstacles: Sequence[ObstacleLike] = (),
        sets: Sequence[str] = (),
        base_pose: Sequence[float] = (0.0, 0.0, 0.0),
        joint_limits: tuple[Sequence[float], Sequence[float]] | None = None,
        integration: Integration | None = None,
    ) -> Controller:
        """Compile ``behavior`` for ``robot`` (a robot file or a loaded robot) and a world of ``obstacles``, with
        the objective attracting ``frame`` to ``goal`` (and to ``orientation`` for a pose goal).

        ``sets`` are ``--set`` overrides of a behaviour file; ``joint_limits`` (lower, upper) replace the robot's
        for the ``joint_limits`` term. File errors are :class:`~fabricctl.config.ConfigError` (``FILE:LINE:COL``);
        bad arguments, unknown frames and what the compiler refuses are ``ValueError``."""
        config = behavior_config(behavior, sets)
        pose = tuple(float(v) for v in _vector(base_pose, 3, "base_pose"))
        rob: Robot = robot if isinstance(robot, Robot) else load_robot_file(robot, base_pose=pose)
        position = _vector(goal, 3, "goal")
        quat = None
        if orientation is not None:
            if frame is None:
                raise ValueError("orientation: a pose goal names its frame (frame='panda_hand', …); "
                                 "the tool point tcp has no orientation")  # fmt: skip
            quat = _quaternion(orientation)
        if frame is not None and frame not in rob.frame_names:
            rob.frame_id(frame)  # raises UnknownFrameError (a ValueError) naming the known frames
        world = [_geometry(o, i) for i, o in enumerate(obstacles)]
        limits = None
        if joint_limits is not None:
            limits = (_vector(joint_limits[0], rob.nq, "joint_limits lower"),
                      _vector(joint_limits[1], rob.nq, "joint_limits upper"))  # fmt: skip
        goal_ = Goal(position, frame, quat)
        try:
            fabric = compile_world(config, RobotSystem(rob), goal_, world, limits)
        except KeyError as exc:  # an unknown frame or name: its message, not a KeyError's repr
            raise ValueError(str(exc.args[0]) if exc.args else str(exc)) from None
        integration = integration or Integration(rated=rob.rated)
        build = dict(config=config, robot=rob, obstacles=list(obstacles), joint_limits=joint_limits)
        return cls(fabric, rob.nq, integration, rob, goal_, world, build)

    def with_goal(self, goal: Sequence[float] | np.ndarray, *, frame: str | None = None,
                  orientation: Sequence[float] | None = None) -> Controller:  # fmt: skip
        """The same behaviour, robot, world and integration compiled anew for another goal, e.g. another goal
        frame (a recompile, a few ms; :meth:`set_goal` moves the goal of this one in less than a tick);
        ``frame`` and ``orientation`` as for :meth:`from_files` (a pose goal names them again)."""
        if not self._build:
            raise ValueError("with_goal needs a controller made by Controller.from_files")
        b = self._build
        return Controller.from_files(b["config"], b["robot"], goal, frame=frame, orientation=orientation,
                                     obstacles=b["obstacles"], joint_limits=b["joint_limits"],
                                     integration=self.integration)  # fmt: skip

    def set_goal(self, goal: Sequence[float] | np.ndarray, orientation: Sequence[float] | None = None) -> None:
        """Move the goal to ``goal`` (3,) of the compiled goal frame, and for a pose goal to ``orientation``
        (quaternion ``wxyz``; ``None`` keeps it). The frame and the kind of goal are fixed at compile time."""
        position = _vector(goal, 3 if self.goal is None else len(self.goal.position), "goal")
        rotation = quat = None
        if orientation is not None:
            if self.goal is not None and self.goal.orientation is None:
                raise ValueError("orientation: this controller was compiled for a position goal; compile a pose goal")
            quat = _quaternion(orientation)
            rotation = quat_matrix(quat)
        self.fabric.set_goal(position, rotation)
        self._begun = False
        if self.goal is not None:
            kept = self.goal.orientation if quat is None else quat
            self.goal = replace(self.goal, position=position, orientation=kept)

    def set_obstacle_pose(self, index: int, center: Sequence[float] | np.ndarray,
                          orientation: Sequence[float] | None = None, *, velocity: Sequence[float] | None = None,
                          acceleration: Sequence[float] | None = None) -> None:  # fmt: skip
        """Move obstacle ``index`` of :attr:`world` to ``center``, turned to ``orientation`` (quaternion ``wxyz``;
        ``None`` keeps it), its centre moving at ``velocity`` with ``acceleration`` (m/s, m/s²; ``None``: zero).
        Call it every control period with what is measured: the barriers see the relative approach speed
        (``ẏ = J q̇ + ∂d/∂t``), and a :meth:`reference` / :meth:`stream` re-plans its look-ahead from this world
        at its next step (predicting the obstacle's motion from ``velocity`` and ``acceleration``)."""
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise TypeError(f"index: an obstacle's position in the world (an int), got {index!r}")
        if not 0 <= index < len(self.world):
            raise ValueError(f"index: the world has {len(self.world)} obstacles, not one numbered {index}")
        dim = len(self.world[index].center)
        c = _vector(center, dim, "center")
        v = None if velocity is None else _vector(velocity, dim, "velocity")
        a = None if acceleration is None else _vector(acceleration, dim, "acceleration")
        q = None if orientation is None else _quaternion(orientation)
        rotation = None if q is None else quat_matrix(q)
        moves = any(x is not None and bool(np.any(x)) for x in (v, a))
        if moves and getattr(self.world[index], "moving", True) is False and index not in self._warned:
            # boxes and solids have a bounded barrier for moving obstacles (circles have one barrier)
            self._warned.add(int(index))
            warnings.warn(
                f"obstacle {index} was compiled static and is given a velocity: its barrier is the static one seen "
                "from a moving obstacle, whose demand on a slow arm is unbounded (README § Reactive worlds); "
                "declare it moving (a `motion:` in its mapping) to get the bounded barrier",
                RuntimeWarning,
                stacklevel=2,
            )
        self.fabric.set_obstacle_pose(_fabric_index(self.world, int(index)), c, rotation, v, a)
        quat = None if q is None else tuple(float(x) for x in q)
        self.world[int(index)] = _moved(self.world[int(index)], c, quat)

    def set_obstacles(self, obstacles: Sequence[ObstacleLike]) -> None:
        """Move every obstacle of :attr:`world` at once to its pose in ``obstacles`` (geometries or scene-file
        mappings, in the order of :attr:`world`), at rest. The number, kinds and sizes of the obstacles are
        compiled (another world is another fabric: :meth:`from_files`); their poses are runtime inputs. Nothing
        is changed unless every obstacle is valid."""
        if isinstance(obstacles, str | bytes | Mapping) or not isinstance(obstacles, Sequence):
            raise TypeError(f"obstacles: expected a list of obstacles, got {type(obstacles).__name__}")
        if len(obstacles) != len(self.world):
            raise ValueError(f"obstacles: the world has {len(self.world)} obstacles, got {len(obstacles)} "
                             "(another number of obstacles is another fabric: Controller.from_files)")  # fmt: skip
        new = [_geometry(o, i) for i, o in enumerate(obstacles)]
        poses = []
        for i, (old, o) in enumerate(zip(self.world, new, strict=True)):
            why = _shape_change(old, o)
            if why:
                raise ValueError(f"obstacles[{i}]: {why}; only an obstacle's pose is a runtime input "
                                 "(Controller.from_files compiles another shape)")  # fmt: skip
            center = _vector(o.center, len(old.center), f"obstacles[{i}] center")
            with np.errstate(invalid="ignore", divide="ignore"):
                rotation = None if isinstance(o, Circle) else o.rotation()
            if rotation is not None and not np.all(np.isfinite(rotation)):
                raise ValueError(f"obstacles[{i}]: its orientation is no rotation (a zero quaternion?)")
            poses.append((center, rotation))
        for i, (old, o, (center, rotation)) in enumerate(zip(list(self.world), new, poses, strict=True)):
            self.fabric.set_obstacle_pose(_fabric_index(self.world, i), center, rotation)
            kept: dict[str, Any] = {"name": old.name}
            if not isinstance(old, Circle):
                kept["moving"] = old.moving
            self.world[i] = replace(o, **kept)

    # ------------------------------------------------------------------ one control tick

    def begin(self, q0: Sequence[float] | np.ndarray) -> list[str]:
        """A run starts at ``q0``: the terms that prepare from the start do so (a ``planned_path`` layer plans its
        joint path); their notes. :meth:`reference` and :meth:`stream` call it; a loop of :meth:`accel` calls it
        first, and again after :meth:`set_goal` (a moved goal drops the planned path until the next start)."""
        notes = self.fabric.begin(_vector(q0, self.nq, "q0"))
        self._begun = True
        return notes

    def accel(self, q: Sequence[float] | np.ndarray, qd: Sequence[float] | np.ndarray) -> np.ndarray:
        """The fabric's acceleration ``q̈`` (nq,) at the measured state ``(q, q̇)``."""
        qa, qda = _vector(q, self.nq, "q"), _vector(qd, self.nq, "qd")
        if not self._begun and self.fabric.inputs.start_writers:
            raise RuntimeError("this behaviour prepares from the start of a run (a planned path): call "
                               "ctl.begin(q0) before the first accel, and again after set_goal")
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            out = np.array(self.fabric.accel(qa, qda), dtype=float)
        if not np.all(np.isfinite(out)):
            raise FloatingPointError(f"the fabric's acceleration is not finite at q={qa.tolist()}, qd={qda.tolist()}")
        return out

    def goal_distance(self) -> float:
        """``‖x‖`` of the objective's space (the distance to the goal) at the last evaluation."""
        return self.fabric.goal_distance()

    # ------------------------------------------------------------------ references

    def reference(
        self, q0: Sequence[float] | np.ndarray, tool_speed: ToolSpeed | None = None, *, time_scaling: bool | None = None
    ) -> Reference:
        """The fabric integrated from rest at ``q0`` by :attr:`integration` (the runner's reference): its
        :meth:`~fabricctl.sim.reference.Reference.at` gives ``(q_r, q̇_r, q̈_r, σ)`` at real times. With rated limits
        the clock keeps them (unless ``time_scaling=False``); ``tool_speed(q, q̇)`` bounds the tool's speed if the
        limits rate it (default: the ``tcp`` frame's by Pinocchio)."""
        q = _vector(q0, self.nq, "q0")
        integration = self.integration
        if time_scaling is not None and time_scaling != integration.time_scaling:
            integration = replace(integration, time_scaling=time_scaling)
        rated = integration.rated
        if tool_speed is None and self.robot is not None and rated is not None and rated.tool_speed is not None:
            tool_speed = _tcp_speed(self.robot)
        self.begin(q)
        return integration.start(self.fabric.accel, q, tool_speed, world=self.fabric)

    def stream(self, q0: Sequence[float] | np.ndarray, period: float = 0.001, *,
               time_scaling: bool | None = None) -> ReferenceStream:  # fmt: skip
        """The reference from rest at ``q0``, one control ``period`` (s) at a time (:class:`ReferenceStream`)."""
        if not period > 0:
            raise ValueError(f"period must be positive, got {period}")
        return ReferenceStream(self.reference(q0, time_scaling=time_scaling), float(period))


@dataclass
class ReferenceStream:
    """A reference's command (``Reference.command``: through the rated-limit filter) read at successive control
    ticks ``t_k = k · period``."""

    reference: Reference
    period: float
    ticks: int = 0
    sigma: np.ndarray = field(default_factory=lambda: np.ones(1), repr=False)
    """The clock ``σ = dτ/dt`` at the last step (1: the fabric runs at its own speed)."""

    @property
    def t(self) -> float:
        """Real time (s) of the last :meth:`step`."""
        return self.ticks * self.period

    def step(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_r, q̇_r, q̈_r)`` one period later."""
        self.ticks += 1
        q, v, a, self.sigma = self.reference.command(np.array([self.t]))
        return q[0], v[0], a[0]


# ---------------------------------------------------------------------------------------------- helpers


def _vector(value: Any, n: int, what: str) -> np.ndarray:
    """``value`` as a finite float vector of ``n`` entries, else a ``ValueError`` saying what is wrong."""
    try:
        if np.iscomplexobj(value):
            raise TypeError
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"{what}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = [int(i) for i in np.flatnonzero(~np.isfinite(arr))]
        raise ValueError(f"{what}: not finite at index {', '.join(map(str, bad))} ({arr.tolist()})")
    return arr


def _quaternion(value: Any) -> np.ndarray:
    """``value`` as a finite, non-zero quaternion ``wxyz`` (normalised where it is used)."""
    quat = _vector(value, 4, "orientation")
    if not np.linalg.norm(quat) > 0:
        raise ValueError("orientation: a quaternion (w, x, y, z) must not be zero")
    return quat


def behavior_config(behavior: BehaviorLike, sets: Sequence[str] = ()) -> BehaviorConfig:
    """``behavior`` as a validated model (a file with its ``--set`` overrides ``sets``)."""
    if isinstance(behavior, str | Path):
        return load_behavior(behavior, sets).config
    if sets:
        raise ValueError("sets (--set overrides) apply to a behaviour file; edit the model instead")
    if isinstance(behavior, LoadedBehavior):
        return behavior.config
    if isinstance(behavior, Mapping):
        try:
            behavior = BehaviorConfig.model_validate(dict(behavior))
        except ValidationError as exc:
            raise ValueError(f"behaviour: {exc}") from None
    if not isinstance(behavior, BehaviorConfig):
        raise TypeError(f"behavior: expected a file, a LoadedBehavior or a BehaviorConfig, got {type(behavior)}")
    if any(not isinstance(layer, LayerConfig) for layer in behavior.layers) or behavior.overrides:
        raise ValueError("a behaviour given as an object has inline layers and no overrides; load a file for those")
    return behavior


def _geometry(o: ObstacleLike, index: int) -> Box | Circle | Solid:
    if isinstance(o, Box | Circle | Solid):
        return o
    try:
        config = _OBSTACLE.validate_python(dict(o))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"obstacles[{index}]: {exc}") from None
    return obstacle_geometry(config, index, Path.cwd())


def _shape_change(old: Box | Circle | Solid, new: Box | Circle | Solid) -> str | None:
    """What differs between ``old`` and ``new`` but their poses, if anything."""
    if type(old) is not type(new):
        return f"a {type(new).__name__.lower()} where the world has a {type(old).__name__.lower()}"
    if isinstance(old, Box) and isinstance(new, Box):
        same = np.array_equal(old.size, new.size)
        return None if same else f"size {np.asarray(new.size).tolist()}, compiled {np.asarray(old.size).tolist()}"
    if isinstance(old, Circle) and isinstance(new, Circle):
        return None if old.radius == new.radius else f"radius {new.radius}, compiled {old.radius}"
    assert isinstance(old, Solid) and isinstance(new, Solid)
    for key in ("kind", "radius", "length", "convex"):
        if getattr(old, key) != getattr(new, key):
            return f"{key} {getattr(new, key)!r}, compiled {getattr(old, key)!r}"
    for key in ("vertices", "faces"):
        a, b = getattr(old, key), getattr(new, key)
        if a is not b and (a is None or b is None or not np.array_equal(a, b)):
            return f"other mesh {key}"
    return None


def _fabric_index(world: Sequence[Box | Circle | Solid], index: int) -> int:
    """The index ``compile_world`` gives obstacle ``index`` of ``world``: boxes, then solids, then circles."""
    order = [i for kind in (Box, Solid, Circle) for i, o in enumerate(world) if isinstance(o, kind)]
    return order.index(index)


def _moved(o: Box | Circle | Solid, center: np.ndarray, quat: tuple[float, ...] | None) -> Box | Circle | Solid:
    """``o`` at ``center`` (and orientation ``quat``, where its kind has one)."""
    changes: dict[str, Any] = {"center": center}
    if quat is not None and not isinstance(o, Circle):
        changes["quat"] = quat
    return replace(o, **changes)


def compile_world(
    config: BehaviorConfig,
    system: PointSystem | RobotSystem,
    goal: Goal,
    world: Sequence[Box | Circle | Solid],
    limits: tuple[np.ndarray, np.ndarray] | None = None,
    cubbies: Sequence[Any] = (),
    goal_cubby: Any = None,
    *,
    fast: bool = True,
) -> Fabric:
    """The fabric of ``config`` for one goal and world: what a problem sees, decided here for the library and the
    scenes (``SceneRuntime.compile``); ``fast`` also builds the flat plan :meth:`Fabric.accel` runs."""
    return compile_fabric(
        config,
        system,
        np.asarray(goal.position, dtype=float),
        [(np.array(o.center, dtype=float), o.radius) for o in world if isinstance(o, Circle)],
        limits,
        [o for o in world if isinstance(o, Box)],
        list(cubbies),
        goal_cubby,
        fast=fast,
        solids=[o for o in world if isinstance(o, Solid)],
        goal_frame=goal.frame,
        goal_rotation=None if goal.orientation is None else quat_matrix(goal.orientation),
    )


def _tcp_speed(robot: Robot) -> ToolSpeed:
    """``(q, q̇) ↦ ‖J_tcp(q) q̇‖`` by Pinocchio (on kinematics of its own)."""
    kin = robot.kinematics()

    def speed(q: np.ndarray, qd: np.ndarray) -> float:
        kin.update(q, qd)
        return float(np.linalg.norm(kin.point("tcp")[1] @ qd))

    return speed
