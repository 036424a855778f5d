"""Schema of scene files: the system, its obstacles, problems, duration, integrator and success criteria."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from fabricctl.config.source import FiniteFloat, StrictModel
from fabricctl.geometry import Box, Circle, Solid, load_mesh, rpy_quat

Vec = list[FiniteFloat]


class PointSystemConfig(StrictModel):
    """A point mass on slide joints (MuJoCo body with one slide joint per axis)."""

    type: Literal["point"]
    dim: int = Field(2, ge=1, le=3)
    radius: FiniteFloat = Field(0.01, gt=0, le=10, description="radius of the point's contact sphere")
    mass: FiniteFloat = Field(1.0, gt=0, le=1e4)


class JointLimitsConfig(StrictModel):
    lower: Vec
    upper: Vec


class RobotSystemConfig(StrictModel):
    """An articulated robot described by a robot file (URDF + TCP + collision points)."""

    type: Literal["robot"]
    robot: str = Field(description="robot file, relative to the scene file")
    base_pose: Vec = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)
    joint_limits: JointLimitsConfig | None = None


System = Annotated[PointSystemConfig | RobotSystemConfig, Field(discriminator="type")]


class CirclePathConfig(StrictModel):
    """A circular path about ``around`` (the axis through it along ``axis``), starting at the obstacle's centre."""

    around: Vec = Field(description="a point on the circle's axis (m)")
    axis: Vec = Field(default_factory=lambda: [0.0, 0.0, 1.0], description="the axis (3-D; counter-clockwise about it)")
    speed: FiniteFloat = Field(gt=0, le=100, description="speed along the circle (m/s)")


class MotionConfig(StrictModel):
    """How an obstacle's centre moves during a run (its orientation is kept): exactly one of ``velocity`` (constant),
    ``waypoints`` (piecewise-linear) or ``circle``, after ``delay`` seconds at rest. MuJoCo moves it (a mocap body)
    and the fabric sees its pose and velocity every control period."""

    delay: FiniteFloat = Field(0.0, ge=0, le=3600, description="time at rest before the motion starts (s)")
    velocity: Vec | None = Field(None, description="constant velocity (m/s)")
    waypoints: list[Vec] | None = Field(
        None, min_length=1, description="[t, x, y(, z)] rows: positions at times t (s, increasing, > 0) after the "
        "start, from the centre at t = 0; held after the last"
    )
    circle: CirclePathConfig | None = None

    @model_validator(mode="after")
    def _one_kind(self):
        given = [k for k in ("velocity", "waypoints", "circle") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("a `motion` needs exactly one of `velocity`, `waypoints` or `circle`"
                             + (f", not {' and '.join(given)}" if given else ""))  # fmt: skip
        if self.waypoints is not None:
            times = [w[0] for w in self.waypoints]
            if times[0] <= 0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
                raise ValueError(f"`waypoints` times (first entries) must be positive and increasing, got {times}")
        if self.circle is not None and sum(v * v for v in self.circle.axis) == 0:
            raise ValueError("`circle.axis` must not be zero")
        return self

    def check_dim(self, dim: int) -> None:
        """Raises if the motion's vectors do not have the obstacle's ``dim`` coordinates."""
        rows = {"velocity": self.velocity, **{f"waypoints[{i}]": w[1:] for i, w in enumerate(self.waypoints or [])}}
        if self.circle is not None:
            if dim != 3:
                raise ValueError("a `circle` motion needs a 3-D obstacle")
            rows |= {"circle.around": self.circle.around, "circle.axis": self.circle.axis}
        for key, v in rows.items():
            if v is not None and len(v) != dim:
                raise ValueError(f"motion.{key}: expected {dim} coordinates (the obstacle's), got {len(v)}")


class _Moving(StrictModel):
    motion: MotionConfig | None = Field(None, description="how the obstacle moves during a run (static if omitted)")

    @model_validator(mode="after")
    def _motion_dim(self):
        if self.motion is not None:
            self.motion.check_dim(len(self.center))
        return self


class CircleConfig(_Moving):
    type: Literal["circle"]
    name: str | None = Field(None, min_length=1, description="name a problem's `obstacles` may list")
    center: Vec
    radius: FiniteFloat = Field(gt=0, le=100)


Quaternion = Annotated[list[FiniteFloat], Field(min_length=4, max_length=4)]
Rpy = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]


class _Posed(_Moving):
    """A 3-D obstacle at ``center``, oriented by ``orientation`` (unit quaternion ``wxyz``) or ``rpy``
    (roll, pitch, yaw in rad: ``R = R_z R_y R_x``); unrotated if neither is given."""

    name: str | None = Field(None, min_length=1, description="name a problem's `obstacles` may list")
    center: Vec = Field(min_length=3, max_length=3, description="position of the shape's centre (m)")
    orientation: Quaternion | None = Field(None, description="unit quaternion w, x, y, z")
    rpy: Rpy | None = Field(None, description="roll, pitch, yaw (rad), R = R_z(yaw) R_y(pitch) R_x(roll)")

    @model_validator(mode="after")
    def _one_orientation(self):
        given = [k for k in ("orientation", "rpy", "yaw") if getattr(self, k, None) not in (None, 0.0)]
        if len(given) > 1:
            raise ValueError(f"give one of `orientation`, `rpy` or `yaw`, not {' and '.join(given)}")
        if self.orientation is not None and not 0.9 < sum(v * v for v in self.orientation) ** 0.5 < 1.1:
            raise ValueError("`orientation` must be a unit quaternion [w, x, y, z] (its norm is far from 1)")
        return self

    def quat(self) -> tuple[float, float, float, float]:
        if self.orientation is not None:
            n = sum(v * v for v in self.orientation) ** 0.5
            return tuple(v / n for v in self.orientation)
        if self.rpy is not None:
            return rpy_quat(*self.rpy)
        yaw = getattr(self, "yaw", 0.0)
        return rpy_quat(0.0, 0.0, yaw)


class BoxConfig(_Posed):
    type: Literal["box"]
    size: Vec = Field(min_length=3, max_length=3, description="full extents (m)")
    yaw: FiniteFloat = Field(0.0, description="rotation about z (rad); or `orientation` / `rpy`")


class SphereConfig(_Posed):
    type: Literal["sphere"]
    radius: FiniteFloat = Field(gt=0, le=100)


class CylinderConfig(_Posed):
    """A cylinder along its local z axis."""

    type: Literal["cylinder"]
    radius: FiniteFloat = Field(gt=0, le=100)
    height: FiniteFloat = Field(gt=0, le=100, description="full length along the axis (m)")


class CapsuleConfig(_Posed):
    """A capsule: the points within ``radius`` of a segment of ``length`` along its local z axis."""

    type: Literal["capsule"]
    radius: FiniteFloat = Field(gt=0, le=100)
    length: FiniteFloat = Field(gt=0, le=100, description="length of the axis segment (m)")


class MeshConfig(_Posed):
    """A triangle mesh (STL or OBJ), its vertices scaled then placed at ``center`` with the orientation."""

    type: Literal["mesh"]
    file: str = Field(min_length=1, description="STL or OBJ file, relative to the scene file")
    scale: FiniteFloat = Field(1.0, gt=0, le=1000, description="factor on the file's coordinates (0.001: mm)")
    convex: bool = Field(
        False,
        description="true: the fabric sees the mesh's convex hull (signed distances inside); false: its surface",
    )


Obstacle = Annotated[
    CircleConfig | BoxConfig | SphereConfig | CylinderConfig | CapsuleConfig | MeshConfig,
    Field(discriminator="type"),
]


class PoseTargetConfig(StrictModel):
    """A pose goal: the robot frame ``frame`` at ``position`` with ``orientation`` (unit quaternion ``wxyz``)."""

    frame: str = Field(min_length=1, description="robot frame the goal is for (e.g. panda_hand)")
    position: Vec = Field(min_length=3, max_length=3, description="goal position of the frame's origin (m)")
    orientation: Quaternion | None = Field(None, description="goal orientation, unit quaternion w, x, y, z")

    @model_validator(mode="after")
    def _unit(self):
        if self.orientation is not None and not 0.9 < sum(v * v for v in self.orientation) ** 0.5 < 1.1:
            raise ValueError("`orientation` must be a unit quaternion [w, x, y, z] (its norm is far from 1)")
        return self


class GoalChangeConfig(StrictModel):
    """The goal moved during a run: at ``at`` seconds it starts to move from where it is to ``position``, reaching
    it ``over`` seconds later (``0``: a switch)."""

    at: FiniteFloat = Field(ge=0, le=3600, description="time of the change (s)")
    position: Vec = Field(description="the new goal position (of the target's frame)")
    over: FiniteFloat = Field(0.0, ge=0, le=3600, description="duration of the move (s); 0 switches")


class ProblemConfig(StrictModel):
    id: str = Field(min_length=1)
    start: Vec = Field(description="start configuration (at rest)")
    target: Vec | PoseTargetConfig = Field(
        description="target position of the point / tool frame, or a pose {frame, position, orientation}"
    )
    joint_limits: JointLimitsConfig | None = Field(None, description="limits of this problem (the system's if omitted)")
    obstacles: list[int | str] | None = Field(
        None,
        description="the scene obstacles present, by index in `obstacles` or by name (all if omitted); "
        "cubby walls are always present",
    )
    goal_changes: list[GoalChangeConfig] = Field(
        default_factory=list, description="the goal moved or switched during the run, in time order"
    )
    evadable: bool | None = Field(
        None, description="dynamic problems: whether a collision-free evasion exists by construction (reported "
        "separately: success where it does, contacts where it may not)"
    )

    @model_validator(mode="after")
    def _goal_changes(self):
        dim = len(self.position())
        times = [g.at for g in self.goal_changes]
        if any(b < a + g.over for a, b, g in zip(times, times[1:], self.goal_changes, strict=False)):
            raise ValueError(f"`goal_changes` must be in time order, each after the previous one ends, got at={times}")
        for i, g in enumerate(self.goal_changes):
            if len(g.position) != dim:
                raise ValueError(f"goal_changes[{i}].position: expected {dim} coordinates (the target's), got "
                                 f"{len(g.position)}")  # fmt: skip
        return self

    def position(self) -> list[float]:
        """The target position (of the pose's frame for a pose target)."""
        return list(self.target.position) if isinstance(self.target, PoseTargetConfig) else list(self.target)
    goal_cubby: str | None = Field(None, description="the cubby the target lies in (cubby scenes)")


class CubbySetConfig(StrictModel):
    """A shelf of ``rows × cols`` cubbies whose opening is centred at ``opening`` and faces ``yaw``."""

    name: str = Field(min_length=1)
    rows: int = Field(ge=1, le=3)
    cols: int = Field(ge=1, le=4)
    opening: Vec = Field(min_length=3, max_length=3, description="centre of the shelf's opening (m)")
    yaw: FiniteFloat = Field(ge=-10, le=10, description="direction of the opening's outward normal (rad)")
    row_names: list[str] = Field(description="one name per row, top first")
    posts: bool = Field(
        False, description="two vertical posts (4 cm square) from the floor to the set's top, 3 cm in front of its "
        "opening and 2 cm outside its sides"
    )


class CubbiesConfig(StrictModel):
    size: FiniteFloat = Field(0.3, gt=0, le=10, description="inner size of every cubby (m)")
    wall: FiniteFloat = Field(0.02, gt=0, le=1, description="wall thickness (m)")
    target_depth: FiniteFloat = Field(0.15, gt=0, le=10, description="target point depth behind the opening (m)")
    start_clearance: FiniteFloat = Field(
        0.03,
        ge=0,
        le=1,
        description="clearance (m) wanted between collision spheres and walls at an IK start; a start with less "
        "is reported with its problems",
    )
    sets: list[CubbySetConfig] = Field(min_length=1)
    default: list[tuple[str, str]] = Field(min_length=1, description="problems run by default: [from, to] pairs")
    consistency_targets: list[str] = Field(default_factory=list, description="targets of `fabricctl consistency`")
    consistency_start: list[FiniteFloat] | None = Field(
        None, description="start configuration of `fabricctl consistency` (the robot's default if omitted)"
    )


class IntegratorConfig(StrictModel):
    """The fabric's reference integrator. ``rk43`` (default): RK4 with an embedded third-order error estimate,
    steps rejected and shortened where the state is stiff, never longer than ``dt``; ``rk4``/``euler``: fixed
    steps of ``dt``."""

    method: Literal["rk43", "rk4", "euler"] = "rk43"
    dt: FiniteFloat = Field(0.01, gt=0, le=0.1, description="interval of the reference and longest step (s)")
    atol: FiniteFloat = Field(1e-4, gt=0, le=1.0, description="rk43: absolute error tolerance per step (rad, rad/s)")
    rtol: FiniteFloat = Field(1e-3, gt=0, le=1.0, description="rk43: relative error tolerance per step")
    min_dt: FiniteFloat = Field(
        1e-8, gt=0, le=0.01, description="rk43: a step this short ends the problem as stiff (s)"
    )


class TrackingConfig(StrictModel):
    """MuJoCo tracks the integrated fabric by computed torque ``τ = M(q)(q̈_r + kp e + kd ė) + c(q, q̇)``."""

    dt: FiniteFloat = Field(0.001, gt=0, le=0.01, description="MuJoCo time step (s)")
    kp: FiniteFloat = Field(400.0, ge=0, le=1e6, description="position gain (1/s²)")
    kd: FiniteFloat = Field(40.0, ge=0, le=1e4, description="velocity gain (1/s)")
    time_scaling: bool = Field(
        True, description="run the fabric on a slower clock where the robot's rated limits need it"
    )


class SuccessConfig(StrictModel):
    tolerance: FiniteFloat = Field(0.05, gt=0, le=10, description="final distance to the target")
    rest_speed: FiniteFloat = Field(0.05, gt=0, le=100, description="joint speed below which the system is at rest")
    stop_at_rest: bool = Field(False, description="end the run once at the target and at rest")
    max_speed: FiniteFloat = Field(100.0, gt=0, le=1e4, description="joint speed above which a run has diverged")
    clearance_range: FiniteFloat = Field(
        0.1,
        gt=0,
        le=10,
        description="distance (m) up to which MuJoCo measures the clearance between the system and the obstacles "
        "at every step; a larger clearance is reported as this value",
    )
    jerk_limit: bool = Field(
        True,
        description="robots with rated limits (their file rates jerk): also fail a run whose reference jerk exceeds "
        "the rated jerk (1 ms differences; reported in `peaks` either way; a reference acceleration over its rating "
        "always fails)",
    )
    orientation_tolerance_deg: FiniteFloat | None = Field(
        None,
        gt=0,
        le=180,
        description="pose goals: largest final orientation error of a success (deg), and a run is at its target "
        "(may stop at rest) only within it; unchecked if omitted",
    )


BaseOffset = tuple[FiniteFloat, FiniteFloat, FiniteFloat]


class OffsetGridConfig(StrictModel):
    """Every combination ``dx × dy × dtheta`` of base offsets (m, m, rad)."""

    dx: list[FiniteFloat] = Field(default_factory=lambda: [0.0], min_length=1)
    dy: list[FiniteFloat] = Field(default_factory=lambda: [0.0], min_length=1)
    dtheta: list[FiniteFloat] = Field(default_factory=lambda: [0.0], min_length=1)


Range = tuple[FiniteFloat, FiniteFloat]


class DynamicConfig(StrictModel):
    """A reactive-world family's moving parts (``experiments/dynamic.py``), drawn per problem: an obstacle (a box,
    sphere or cylinder) crossing the tool's way between the cubbies or aimed at the arm, at constant velocity, and
    the goal moved within its cubby."""

    kinds: list[Literal["box", "sphere", "cylinder"]] = Field(
        default_factory=lambda: ["box", "sphere", "cylinder"], min_length=1, description="obstacle shapes drawn from"
    )
    speed: Range = Field((0.1, 0.5), description="obstacle speed (m/s)")
    size: Range = Field((0.03, 0.08), description="obstacle radius / half extent (m)")
    cross: Range = Field((0.5, 2.0), description="time (s) the obstacle passes its aim point")
    aim_arm: FiniteFloat = Field(0.5, ge=0, le=1, description="chance it aims at the arm's start pose (else the way)")
    obstacle_probability: FiniteFloat = Field(0.85, ge=0, le=1, description="chance a problem has a moving obstacle")
    goal_probability: FiniteFloat = Field(0.4, ge=0, le=1, description="chance its goal moves (always, if no obstacle)")
    goal_shift: Range = Field((0.05, 0.3), description="goal displacement drawn (m), kept inside the goal cubby")
    goal_time: Range = Field((0.3, 1.5), description="time of the goal's move (s)")
    goal_over: Range = Field((0.2, 0.5), description="duration of the goal's move (s; 0: a switch)")
    min_dt: FiniteFloat = Field(
        1e-6, gt=0, le=0.01, description="the runs' integrator.min_dt (s): a collision the fabric cannot evade makes "
        "its barrier demand accelerations without bound, ended here as stiff"
    )


class FamilyConfig(StrictModel):
    """A stress family: ``variants`` cubby scenes drawn around the scene's own, each value uniform in its range
    (a seeded generator: the same seed, the same problems), with ``pairs`` cubby pairs drawn per variant (or a
    split's pairs on every variant)."""

    seed: int = Field(0, ge=0)
    variants: int = Field(100, ge=1, le=100000)
    pairs: int | str = Field(
        5, description="cubby pairs per variant: a number drawn at random, `all` (every ordered pair of the "
        "variant), or a split's name (its pairs, on every variant)"
    )
    size: Range = Field((0.3, 0.3), description="inner cubby size (m)")
    distance: Range = Field((0.0, 0.0), description="every shelf moved along its opening's normal (m, + away)")
    height: Range = Field((0.0, 0.0), description="every shelf moved up (m)")
    optional_sets: list[str] = Field(default_factory=list, description="cubby sets each variant may drop")
    keep_probability: FiniteFloat = Field(0.5, ge=0, le=1, description="chance an optional set is kept")
    dx: Range = Field((0.0, 0.0), description="base offset along x (m)")
    dy: Range = Field((0.0, 0.0), description="base offset along y (m)")
    dtheta: Range = Field((0.0, 0.0), description="base yaw offset (rad)")
    start_clearance: FiniteFloat | None = Field(
        None, ge=0, le=1, description="the variants' cubbies.start_clearance (0: tight starts)"
    )
    layouts: list[tuple[Annotated[int, Field(ge=1, le=3)], Annotated[int, Field(ge=1, le=4)]]] | None = Field(
        None, description="(rows, cols) of the first cubby set, one drawn per variant (rows 1-3, cols 1-4)"
    )
    posts_probability: FiniteFloat = Field(0.0, ge=0, le=1, description="chance the first set has posts")
    start_band: Range | None = Field(
        None,
        description="each problem's start moved in joint space until the smallest sphere-wall clearance is a value "
        "drawn in this range (m; may be negative: a sphere overlapping a wall, the real geometry still clear)",
    )
    joint_gap: Range | None = Field(
        None, description="with `joint_probability`, one joint of the start put this far (rad) from its nearer limit"
    )
    joint_probability: FiniteFloat = Field(0.0, ge=0, le=1, description="chance a start gets a `joint_gap`")
    dynamic: DynamicConfig | None = Field(None, description="a reactive world per problem: moving obstacle, goal")


class SplitConfig(StrictModel):
    """A named problem set: cubby ``pairs`` (cubby scenes) or scene ``problems`` (by id), optionally run with the
    robot base moved by ``(Δx, Δy, Δθ)`` — one ``base_offset`` for every problem, or every problem once per entry
    of ``base_offsets`` (a list of offsets or a ``{dx, dy, dtheta}`` grid). Offsets add to ``system.base_pose``."""

    description: str | None = None
    pairs: str | list[tuple[str, str]] | None = Field(
        None, description="`all` (every ordered pair of distinct cubbies), another split's name, or [from, to] pairs"
    )
    problems: str | list[str] | None = Field(
        None, description="`all` (the scene's listed problems), another split's name, or problem ids"
    )
    base_offset: BaseOffset | None = Field(None, description="(dx, dy, dtheta) added to the base pose")
    base_offsets: list[BaseOffset] | OffsetGridConfig | None = Field(
        None, description="run every problem once per offset: a list of (dx, dy, dtheta) or a {dx, dy, dtheta} grid"
    )
    family: FamilyConfig | None = Field(None, description="problems on drawn variants of the scene (cubby scenes)")

    @model_validator(mode="after")
    def _one_source(self) -> SplitConfig:
        sources = [k for k in ("pairs", "problems", "family") if getattr(self, k) is not None]
        if len(sources) != 1:
            raise ValueError(
                "a split needs exactly one of `pairs` (cubby scenes), `problems` (problem ids) or `family`"
                + (f", not both {' and '.join(sources)}" if sources else "")
            )
        if self.family is not None and (self.base_offset is not None or self.base_offsets is not None):
            raise ValueError("a `family` draws its own base offsets (dx, dy, dtheta): no `base_offset(s)`")
        if self.base_offset is not None and self.base_offsets is not None:
            raise ValueError("give `base_offset` (one offset) or `base_offsets` (several), not both")
        return self


class SceneConfig(StrictModel):
    name: str
    description: str | None = None
    system: System
    obstacles: list[Obstacle] = Field(default_factory=list)
    problems: list[ProblemConfig] = Field(default_factory=list)
    cubbies: CubbiesConfig | None = None
    duration: FiniteFloat = Field(gt=0, le=3600, description="time limit of a problem (s)")
    integrator: IntegratorConfig = Field(default_factory=IntegratorConfig)
    tracking: TrackingConfig = Field(default_factory=TrackingConfig)
    success: SuccessConfig = Field(default_factory=SuccessConfig)
    behavior: str | None = Field(None, description="default behaviour file, relative to the scene file")
    splits: dict[str, SplitConfig] = Field(
        default_factory=dict, description="named problem sets for `fabricctl sweep --split NAME`"
    )


def obstacle_geometry(o: CircleConfig | BoxConfig | SphereConfig | CylinderConfig | CapsuleConfig | MeshConfig,
                      index: int, base_dir: Path) -> Circle | Box | Solid:
    """The geometry of a scene's ``obstacles[index]`` (a mesh file read relative to ``base_dir``)."""
    name = o.name or f"obstacle{index}"
    moving = o.motion is not None
    if isinstance(o, CircleConfig):
        return Circle(np.array(o.center, dtype=float), o.radius, name)
    if isinstance(o, BoxConfig):
        quat = None if o.orientation is None and o.rpy is None else o.quat()
        return Box(np.array(o.center, dtype=float), np.array(o.size, dtype=float), o.yaw, name, quat, moving)
    center = np.array(o.center, dtype=float)
    if isinstance(o, MeshConfig):
        V, F = load_mesh(base_dir / o.file, o.scale)
        return Solid("mesh", center, o.quat(), vertices=V, faces=F, convex=o.convex, name=name, moving=moving)
    return Solid(o.type, center, o.quat(), o.radius, getattr(o, "height", getattr(o, "length", 0.0)), name=name,
                 moving=moving)  # fmt: skip
