"""Robot files: one YAML description -> a reduced Pinocchio model in world coordinates.

A robot file names a URDF, the joints to lock (removed from the model, welded at a value), a tool
centre point and the collision points (spheres on the links, each a named frame). :func:`load_robot`
builds the Pinocchio model

    full URDF model --lock joints--> reduced model (q ∈ R^nq) --add frames--> "tcp", collision points
                    --base pose-->   root placement  T_base = (Rz(θ), [x, y, 0])

so that every frame position the model reports is in world coordinates.
The MuJoCo model is built from the same URDF by :mod:`fabricctl.sim.robot_model`.
"""

from __future__ import annotations

import difflib
import functools
import importlib.resources
import importlib.util
import os
import site
import sysconfig
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pinocchio as pin
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from fabricctl.robots.kinematics import Kinematics, UnknownFrameError

__all__ = [
    "CollisionPoint",
    "CollisionPointConfig",
    "JointLimitsConfig",
    "Robot",
    "RobotFile",
    "TcpConfig",
    "load_robot",
    "package_dirs",
    "resolve_uri",
]

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]


# --------------------------------------------------------------------------------------------
# Robot file schema
# --------------------------------------------------------------------------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TcpConfig(_Strict):
    """Tool centre point: a frame named ``tcp`` at ``offset`` (metres) in the ``parent`` frame's axes."""

    parent: str
    offset: Vec3 = (0.0, 0.0, 0.0)


class CollisionPointConfig(_Strict):
    """A collision sphere: a frame ``name`` at ``offset`` in ``parent``, of radius ``radius`` (m)."""

    name: Annotated[str, Field(min_length=1)]
    parent: str
    offset: Vec3 = (0.0, 0.0, 0.0)
    radius: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)]


class JointLimitsConfig(_Strict):
    """Position limits that replace the URDF ones, one entry per model joint: ``lower ≤ upper``."""

    lower: list[Finite]
    upper: list[Finite]

    @model_validator(mode="after")
    def _check(self) -> JointLimitsConfig:
        if len(self.lower) != len(self.upper):
            raise ValueError(f"lower has {len(self.lower)} entries but upper has {len(self.upper)}")
        bad = [i for i, (lo, up) in enumerate(zip(self.lower, self.upper, strict=True)) if lo > up]
        if bad:
            raise ValueError(f"lower > upper for joint index(es) {bad}")
        return self


Positive = Annotated[float, Field(gt=0.0, le=1e6, allow_inf_nan=False)]


class RatedLimitsConfig(_Strict):
    """Rated limits, one entry per joint in the robot's order (the data sheet's, what a real controller accepts):
    the judge fails a run that exceeds them and the execution scales time to stay within them."""

    velocity: list[Positive] = Field(description="joint speed (rad/s; m/s for a prismatic joint)")
    acceleration: list[Positive] = Field(description="joint acceleration (rad/s²)")
    jerk: list[Positive] = Field(description="joint jerk (rad/s³)")
    effort: list[Positive] = Field(description="joint torque (N·m; N for a prismatic joint)")
    tool_speed: Positive | None = Field(None, description="Cartesian speed of the tcp (m/s)")

    @model_validator(mode="after")
    def _same_length(self) -> RatedLimitsConfig:
        sizes = {k: len(getattr(self, k)) for k in ("velocity", "acceleration", "jerk", "effort")}
        if len(set(sizes.values())) != 1:
            raise ValueError(f"every limit needs one entry per joint; got {sizes}")
        return self


@dataclass(frozen=True)
class RatedLimits:
    """:class:`RatedLimitsConfig` as arrays in the Pinocchio joint order."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    effort: np.ndarray
    tool_speed: float | None = None


class RobotFile(_Strict):
    """Schema of a robot file (``behaviors/robots/*.yaml``)."""

    name: Annotated[str, Field(min_length=1)]
    urdf: Annotated[str, Field(min_length=1)]
    locked_joints: dict[str, Finite] = Field(default_factory=dict)
    tcp: TcpConfig
    default_configuration: list[Finite]
    collision_points: list[CollisionPointConfig] = Field(default_factory=list)
    joint_limits: JointLimitsConfig | None = None
    limits: RatedLimitsConfig | None = Field(None, description="rated speed, acceleration, jerk and torque limits")
    planar: bool = False
    self_collision_pairs: list[tuple[str, str]] = Field(
        default_factory=list,
        description="pairs of collision points (by name) on links that can touch each other, for the "
        "self_collision term: neither the same nor adjacent links",
    )

    @field_validator("collision_points")
    @classmethod
    def _unique_names(cls, points: list[CollisionPointConfig]) -> list[CollisionPointConfig]:
        seen: set[str] = set()
        for p in points:
            if p.name == "tcp":
                raise ValueError("collision point name 'tcp' is reserved for the tool centre point")
            if p.name in seen:
                raise ValueError(f"duplicate collision point name {p.name!r}")
            seen.add(p.name)
        return points

    @field_validator("self_collision_pairs")
    @classmethod
    def _known_pairs(cls, pairs: list[tuple[str, str]], info: ValidationInfo) -> list[tuple[str, str]]:
        if "collision_points" not in info.data:
            return pairs  # the points themselves are invalid (reported)
        names = {p.name for p in info.data["collision_points"]}
        seen: set[frozenset[str]] = set()
        for i, (a, b) in enumerate(pairs):
            unknown = [n for n in (a, b) if n not in names]
            if unknown:
                raise ValueError(f"pair {i}: unknown collision point(s) {unknown}")
            if a == b:
                raise ValueError(f"pair {i}: a sphere paired with itself ({a!r})")
            key = frozenset((a, b))
            if key in seen:
                raise ValueError(f"pair {i}: duplicate pair ({a!r}, {b!r})")
            seen.add(key)
        return pairs


# --------------------------------------------------------------------------------------------
# package:// resolution (offline; never downloads)
# --------------------------------------------------------------------------------------------


@functools.cache
def _share_dirs() -> tuple[Path, ...]:
    """``<site-packages>/cmeel.prefix/share`` directories (where PyPI ``example-robot-data`` lives)."""
    found: list[Path] = []

    def add(p: Path) -> None:
        p = p.resolve()
        if p.is_dir() and p not in found:
            found.append(p)

    for module in ("pinocchio", "coal"):
        try:
            spec = importlib.util.find_spec(module)
        except (ImportError, ValueError):
            spec = None
        if spec is None or not spec.origin:
            continue
        for parent in Path(spec.origin).resolve().parents:
            if parent.name == "cmeel.prefix":
                add(parent / "share")
                break
    roots = [sysconfig.get_paths().get("purelib", ""), sysconfig.get_paths().get("platlib", "")]
    try:
        roots += site.getsitepackages()
    except AttributeError:  # pragma: no cover - virtualenv without site.getsitepackages
        pass
    roots.append(site.getusersitepackages())
    for root in roots:
        if root:
            add(Path(root) / "cmeel.prefix" / "share")
    return tuple(found)


@functools.cache
def _fabricctl_dir() -> Path:
    """Directory of the installed ``fabricctl`` package."""
    return Path(str(importlib.resources.files("fabricctl.robots"))).resolve().parent


def package_dirs() -> list[str]:
    """Directories that hold ROS-style packages, for Pinocchio's ``package_dirs`` argument."""
    return [str(p) for p in _share_dirs()] + [str(_fabricctl_dir().parent)]


def resolve_uri(uri: str, base_dir: str | os.PathLike[str] | None = None) -> Path:
    """Absolute path of ``uri``: ``package://pkg/rest``, ``file://path``, an absolute path, or a path
    relative to ``base_dir`` (default: the working directory). Raises ``FileNotFoundError``."""
    tried: list[Path] = []
    if uri.startswith("package://"):
        pkg, _, rest = uri[len("package://") :].partition("/")
        if pkg == "fabricctl":
            tried.append(_fabricctl_dir() / rest)
        else:
            for share in _share_dirs():
                tried.append(share / pkg / rest)
                if pkg == "example-robot-data":  # the PyPI layout keeps the robots under robots/
                    tried.append(share / pkg / "robots" / rest)
    else:
        path = Path(uri[len("file://") :] if uri.startswith("file://") else uri).expanduser()
        if not path.is_absolute():
            path = Path(base_dir if base_dir is not None else Path.cwd()) / path
        tried.append(path)
    for path in tried:
        if path.is_file():
            return path.resolve()
    raise FileNotFoundError(f"cannot resolve {uri!r}; tried: {', '.join(str(p) for p in tried) or 'nothing'}")


# --------------------------------------------------------------------------------------------
# The robot
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CollisionPoint:
    """A collision sphere on the robot: frame ``name`` at ``offset`` in ``parent``, radius ``radius``."""

    name: str
    parent: str
    offset: tuple[float, float, float]
    radius: float


@dataclass(frozen=True, eq=False)
class Robot:
    """A robot ready for task maps: reduced Pinocchio model in world coordinates plus its metadata.

    ``model`` has ``nq == nv`` joints (locked joints removed), the frames ``tcp`` and one frame per
    collision point, and the base pose folded into the placements of the root's children.
    """

    name: str
    model: pin.Model
    joint_names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    default_configuration: np.ndarray
    collision_points: list[CollisionPoint]
    tcp: CollisionPoint
    """The tool centre point as a frame ``tcp`` (its ``radius`` is 0)."""
    locked_joints: dict[str, float]
    base_pose: tuple[float, float, float]
    planar: bool
    urdf_path: Path
    package_dirs: list[str]
    description: RobotFile = field(repr=False)
    source_path: Path | None = None
    rated: RatedLimits | None = None
    """Rated joint limits (``None``: the robot file gives none; nothing is enforced)."""

    @property
    def nq(self) -> int:
        """Number of configuration coordinates (= number of actuated joints)."""
        return self.model.nq

    @property
    def frame_names(self) -> list[str]:
        """Every frame a task map can use: URDF links and joints, ``tcp``, collision points."""
        names: list[str] = []
        for frame in self.model.frames:
            if frame.name != "universe" and frame.name not in names:
                names.append(frame.name)
        return names

    @property
    def base_placement(self) -> pin.SE3:
        """``T_base = (Rz(θ), [x, y, 0])``: the robot root in the world."""
        return _planar_se3(*self.base_pose)

    def frame_id(self, name: str) -> int:
        """Index of frame ``name`` in ``model``; raises :class:`UnknownFrameError` if unknown."""
        if name == "universe" or not self.model.existFrame(name):
            raise UnknownFrameError(name, self.frame_names)
        return self.model.getFrameId(name)

    @property
    def moving_points(self) -> list[CollisionPoint]:
        """The collision spheres the joints move. A sphere on the fixed base keeps its distance to the world, so it
        takes part in ``self_collision_pairs`` only (world barriers and clearances skip it)."""
        m = self.model
        return [p for p in self.collision_points if m.frames[m.getFrameId(p.name)].parentJoint != 0]

    def kinematics(self) -> Kinematics:
        """A fresh :class:`Kinematics` (own ``pin.Data``) for this robot."""
        return Kinematics(self.model)


def _planar_se3(x: float, y: float, theta: float) -> pin.SE3:
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rot, np.array([x, y, 0.0]))


def _read_source(
    source: str | os.PathLike[str] | Mapping[str, Any] | RobotFile,
) -> tuple[RobotFile, Path | None]:
    if isinstance(source, RobotFile):
        return source, None
    if isinstance(source, Mapping):
        return RobotFile.model_validate(dict(source)), None
    path = Path(source).expanduser().resolve()
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: a robot file must be a YAML mapping, got {type(data).__name__}")
    return RobotFile.model_validate(data), path


def _as_limits(limits: Any) -> JointLimitsConfig:
    if isinstance(limits, JointLimitsConfig):
        return limits
    if isinstance(limits, Mapping):
        return JointLimitsConfig.model_validate(dict(limits))
    if isinstance(limits, tuple | list) and len(limits) == 2:
        lower, upper = limits
    else:
        lower, upper = limits.lower, limits.upper
    return JointLimitsConfig(lower=[float(v) for v in lower], upper=[float(v) for v in upper])


def _unknown(kind: str, name: str, known: list[str], context: str) -> ValueError:
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return ValueError(f"unknown {kind} {name!r} in {context}{hint} Known: {', '.join(known)}")


def load_robot(
    source: str | os.PathLike[str] | Mapping[str, Any] | RobotFile,
    *,
    base_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    joint_limits: JointLimitsConfig | Mapping[str, Any] | tuple[Any, Any] | None = None,
) -> Robot:
    """Load a robot file (path, already-parsed mapping, or :class:`RobotFile`).

    ``base_pose = (x, y, θ)`` places the robot root at ``(Rz(θ), [x, y, 0])`` in the world.
    ``joint_limits`` (``{lower: [...], upper: [...]}``, a ``(lower, upper)`` pair or any object with
    ``lower``/``upper`` attributes) overrides the file's and the URDF's limits.
    Raises ``pydantic.ValidationError`` for schema errors, ``ValueError`` for names or sizes that do
    not match the URDF (with a did-you-mean), ``FileNotFoundError`` for an unresolvable URDF.
    """
    desc, source_path = _read_source(source)
    base_dir = source_path.parent if source_path is not None else Path.cwd()
    urdf_path = resolve_uri(desc.urdf, base_dir)
    full = pin.buildModelFromUrdf(str(urdf_path))

    # Lock joints at their values.
    movable = [full.names[j] for j in range(1, full.njoints)]
    q_ref = pin.neutral(full)
    lock_ids: list[int] = []
    for jname, value in desc.locked_joints.items():
        if not full.existJointName(jname):
            raise _unknown("joint", jname, movable, "locked_joints")
        jid = full.getJointId(jname)
        idx, nqj = full.idx_qs[jid], full.nqs[jid]
        if nqj == 1:
            q_ref[idx] = value
        elif nqj == 2:  # continuous joint stored as (cos, sin)
            q_ref[idx : idx + 2] = (np.cos(value), np.sin(value))
        else:
            raise ValueError(f"locked_joints: joint {jname!r} has {nqj} coordinates; only 1-dof joints lock")
        lock_ids.append(jid)
    model = pin.buildReducedModel(full, sorted(lock_ids), q_ref)
    if model.nq != model.nv:
        raise ValueError(
            f"{urdf_path.name}: nq={model.nq} != nv={model.nv}; continuous/multi-dof joints are not supported"
        )
    joint_names = [model.names[j] for j in range(1, model.njoints)]

    # Position limits.
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    for origin, limits in (("robot file joint_limits", desc.joint_limits), ("joint_limits", joint_limits)):
        if limits is None:
            continue
        limits = _as_limits(limits)
        if len(limits.lower) != model.nq:
            raise ValueError(f"{origin}: {len(limits.lower)} entries, the robot has nq={model.nq}")
        lower, upper = np.array(limits.lower, dtype=float), np.array(limits.upper, dtype=float)
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper

    if len(desc.default_configuration) != model.nq:
        raise ValueError(
            f"default_configuration has {len(desc.default_configuration)} entries, the robot has nq={model.nq}"
        )

    # Frames: tcp and collision points, on URDF frames only.
    urdf_frames = [f.name for f in model.frames if f.name != "universe"]
    tcp = CollisionPoint("tcp", desc.tcp.parent, tuple(desc.tcp.offset), 0.0)
    points = [CollisionPoint(p.name, p.parent, tuple(p.offset), p.radius) for p in desc.collision_points]
    for i, point in enumerate([tcp, *points]):
        context = "tcp.parent" if i == 0 else f"collision_points[{i - 1}].parent"
        if point.parent not in urdf_frames:
            raise UnknownFrameError(point.parent, urdf_frames, context)
        if model.existFrame(point.name):
            raise ValueError(f"frame name {point.name!r} already exists in {urdf_path.name}")
        parent_id = model.getFrameId(point.parent)
        parent = model.frames[parent_id]
        placement = parent.placement * pin.SE3(np.eye(3), np.array(point.offset, dtype=float))
        model.addFrame(pin.Frame(point.name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME))

    # Self-collision pairs: spheres of different, non-adjacent bodies (a body: what one joint moves).
    for i, (a, b) in enumerate(desc.self_collision_pairs):
        ja, jb = (model.frames[model.getFrameId(nm)].parentJoint for nm in (a, b))
        if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
            raise ValueError(
                f"self_collision_pairs[{i}]: {a!r} and {b!r} are on the same or adjacent links "
                f"(joints {model.names[ja]!r}, {model.names[jb]!r}); such spheres always touch: leave the pair out"
            )

    # Base pose: prepend T_base to everything attached to the universe.
    base = _planar_se3(*base_pose)
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for frame in model.frames:
        if frame.parentJoint == 0 and frame.name != "universe":
            frame.placement = base * frame.placement

    def frozen(a: np.ndarray) -> np.ndarray:
        a = np.array(a, dtype=float)
        a.flags.writeable = False
        return a

    rated = None
    if desc.limits is not None:
        lim = desc.limits
        if len(lim.velocity) != model.nq:
            raise ValueError(f"limits: {len(lim.velocity)} entries per limit, the robot has nq={model.nq}")
        rated = RatedLimits(
            *(frozen(getattr(lim, k)) for k in ("velocity", "acceleration", "jerk", "effort")), lim.tool_speed
        )

    return Robot(
        name=desc.name,
        model=model,
        joint_names=joint_names,
        lower=frozen(lower),
        upper=frozen(upper),
        default_configuration=frozen(desc.default_configuration),
        collision_points=points,
        tcp=tcp,
        locked_joints=dict(desc.locked_joints),
        base_pose=(float(base_pose[0]), float(base_pose[1]), float(base_pose[2])),
        planar=desc.planar,
        urdf_path=urdf_path,
        package_dirs=package_dirs(),
        description=desc,
        source_path=source_path,
        rated=rated,
    )
