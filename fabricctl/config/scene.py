"""Schema of scene files: the system, its obstacles, problems, duration, integrator and success criteria."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from fabricctl.config.source import FiniteFloat, StrictModel

Vec = list[FiniteFloat]


class PointSystemConfig(StrictModel):
    """A point mass on slide joints (MuJoCo body with one slide joint per axis)."""

    type: Literal["point"]
    dim: int = Field(2, ge=1, le=3)
    radius: FiniteFloat = Field(0.01, gt=0, description="radius of the point's contact sphere")
    mass: FiniteFloat = Field(1.0, gt=0)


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


class CircleConfig(StrictModel):
    type: Literal["circle"]
    center: Vec
    radius: FiniteFloat = Field(gt=0)


class BoxConfig(StrictModel):
    type: Literal["box"]
    center: Vec = Field(min_length=3, max_length=3)
    size: Vec = Field(min_length=3, max_length=3, description="full extents (m)")
    yaw: FiniteFloat = 0.0


Obstacle = Annotated[CircleConfig | BoxConfig, Field(discriminator="type")]


class ProblemConfig(StrictModel):
    id: str = Field(min_length=1)
    start: Vec = Field(description="start configuration (at rest)")
    target: Vec = Field(description="target position of the point / tool frame")
    joint_limits: JointLimitsConfig | None = Field(None, description="limits of this problem (the system's if omitted)")
    obstacles: list[int] | None = Field(None, description="indices of the scene obstacles present (all if omitted)")
    goal_cubby: str | None = Field(None, description="the cubby the target lies in (cubby scenes)")


class CubbySetConfig(StrictModel):
    """A shelf of ``rows × cols`` cubbies whose opening is centred at ``opening`` and faces ``yaw``."""

    name: str = Field(min_length=1)
    rows: int = Field(ge=1, le=3)
    cols: int = Field(ge=1, le=3)
    opening: Vec = Field(min_length=3, max_length=3, description="centre of the shelf's opening (m)")
    yaw: FiniteFloat = Field(description="direction of the opening's outward normal (rad)")
    row_names: list[str] = Field(description="one name per row, top first")


class CubbiesConfig(StrictModel):
    size: FiniteFloat = Field(0.3, gt=0, description="inner size of every cubby (m)")
    wall: FiniteFloat = Field(0.02, gt=0, description="wall thickness (m)")
    sets: list[CubbySetConfig] = Field(min_length=1)
    default: list[tuple[str, str]] = Field(min_length=1, description="problems run by default: [from, to] pairs")
    start_frame_axis: bool = Field(True, description="start poses point the tool into their cubby")


class IntegratorConfig(StrictModel):
    method: Literal["euler", "rk4"] = "rk4"
    dt: FiniteFloat = Field(0.01, gt=0, le=0.1, description="fabric integration step (s)")


class TrackingConfig(StrictModel):
    """MuJoCo tracks the integrated fabric by computed torque ``τ = M(q)(q̈_r + kp e + kd ė) + c(q, q̇)``."""

    dt: FiniteFloat = Field(0.001, gt=0, le=0.01, description="MuJoCo time step (s)")
    kp: FiniteFloat = Field(400.0, ge=0)
    kd: FiniteFloat = Field(40.0, ge=0)


class SuccessConfig(StrictModel):
    tolerance: FiniteFloat = Field(0.05, gt=0, description="final distance to the target")
    rest_speed: FiniteFloat = Field(0.05, gt=0, description="joint speed below which the system is at rest")
    stop_at_rest: bool = Field(False, description="end the run once at the target and at rest")
    max_speed: FiniteFloat = Field(100.0, gt=0, description="joint speed above which a run has diverged")


class SceneConfig(StrictModel):
    name: str
    description: str | None = None
    system: System
    obstacles: list[Obstacle] = Field(default_factory=list)
    problems: list[ProblemConfig] = Field(default_factory=list)
    cubbies: CubbiesConfig | None = None
    duration: FiniteFloat = Field(gt=0, description="time limit of a problem (s)")
    integrator: IntegratorConfig = Field(default_factory=IntegratorConfig)
    tracking: TrackingConfig = Field(default_factory=TrackingConfig)
    success: SuccessConfig = Field(default_factory=SuccessConfig)
    behavior: str | None = Field(None, description="default behaviour file, relative to the scene file")
