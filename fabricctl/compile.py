"""The compiler: a behaviour (layers of terms, objective, execution law) and a scene problem become a
transform tree of task maps carrying fabric terms, wrapped as a ``Fabric``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fabricctl.fabric import BasicDamping, EnergizedGeometry, Fabric, SpeedControl, TransformTree
from fabricctl.fabric.execution import ExecutionEnergy, ExecutionLaw
from fabricctl.fabric.inputs import GoalWriter, Inputs, PoseWriter, StartWriter
from fabricctl.fabric.tree import TaskMap
from fabricctl.maps.frame import FramePoint
from fabricctl.terms import REGISTRY
from fabricctl.terms.base import Placement

if TYPE_CHECKING:  # the file models (config/) are the compiler's input, read by duck typing: config imports compile
    from fabricctl.config.behavior import BehaviorConfig, TermConfig


class PointSystem:
    """A point in ``R^dim``: the configuration is the position; it is its own (only) collision point."""

    def __init__(self, dim: int):
        self.nq = dim
        self.prepare = None

    def frame_space(self, tree: TransformTree, frame: str | None) -> str:
        if frame is not None:
            raise ValueError(f"a point system has no frame {frame!r}; omit `frame`")
        return "root"

    def collision_points(self) -> list[str | None]:
        return [None]

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        raise ValueError("a point system has no joint limits")


class RobotSystem:
    """An articulated robot: frame positions come from one Pinocchio pass per step."""

    default_frame = "tcp"

    def __init__(self, robot: Any):
        self.robot = robot
        self.nq = robot.nq
        self.kinematics = robot.kinematics()
        self.prepare = self.kinematics.update

    def frame_space(self, tree: TransformTree, frame: str | None) -> str:
        frame = frame or self.default_frame
        name = f"frame:{frame}"
        if not tree.has_space(name):
            self.kinematics.frame_id(frame)  # raises with the known frames
            tree.add_space(name, "root", FramePoint(self.kinematics, frame))
        return name

    def collision_points(self) -> list[str | None]:
        return [c.name for c in self.robot.moving_points]

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.robot.lower, self.robot.upper


@dataclass
class CompileContext:
    """The ``BuildContext`` term types see: the tree under construction, the system and the problem."""

    tree: TransformTree
    system: PointSystem | RobotSystem
    target: np.ndarray
    obstacles: list[tuple[np.ndarray, float]] = field(default_factory=list)
    limits: tuple[np.ndarray, np.ndarray] | None = None
    walls: list[Any] = field(default_factory=list)
    shelves: list[Any] = field(default_factory=list)
    target_cubby: Any = None
    obstacle_solids: list[Any] = field(default_factory=list)
    target_frame: str | None = None
    target_rotation: np.ndarray | None = None
    inputs: Inputs | None = None

    def __post_init__(self):
        if self.inputs is None:
            self.inputs = Inputs(np.array(self.target, dtype=float), self.target_rotation)
            for o in [*self.walls, *self.obstacle_solids]:
                self.inputs.add_obstacle(o.center, o.rotation())
            for center, _ in self.obstacles:
                self.inputs.add_obstacle(center, np.eye(3))

    def on_goal(self, writer: GoalWriter, *changes: object) -> None:
        """``writer(p*, R*)`` runs at every goal update (``Fabric.set_goal``), rewriting ``changes``
        (``Inputs.on_goal``)."""
        self.inputs.on_goal(writer, *changes)

    def on_start(self, writer: StartWriter) -> None:
        """``writer(q₀)`` runs when a reference starts from ``q₀`` (``Fabric.begin``)."""
        self.inputs.on_start(writer)

    def on_box_pose(self, i: int, writer: PoseWriter) -> None:
        """``writer(centre, rotation)`` runs when box ``i`` of :meth:`boxes` moves."""
        self.inputs.on_pose(i, writer)

    def on_solid_pose(self, i: int, writer: PoseWriter) -> None:
        """``writer(centre, rotation)`` runs when solid ``i`` of :meth:`solids` moves."""
        self.inputs.on_pose(len(self.walls) + i, writer)

    def on_circle_pose(self, i: int, writer: PoseWriter) -> None:
        """``writer(centre, rotation)`` runs when circle ``i`` of :meth:`circles` moves."""
        self.inputs.on_pose(len(self.walls) + len(self.obstacle_solids) + i, writer)

    @property
    def nq(self) -> int:
        return self.system.nq

    def point_space(self, frame: str | None) -> str:
        return self.system.frame_space(self.tree, frame)

    def add_space(self, name: str, parent: str, task_map: TaskMap) -> str:
        if not self.tree.has_space(name):
            self.tree.add_space(name, parent, task_map)
        return name

    def goal(self) -> np.ndarray:
        return self.target

    def circles(self) -> list[tuple[np.ndarray, float]]:
        return self.obstacles

    def collision_points(self) -> list[str | None]:
        return self.system.collision_points()

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.limits if self.limits is not None else self.system.joint_limits()

    def boxes(self) -> list[Any]:
        return self.walls

    def solids(self) -> list[Any]:
        """Obstacles other than boxes and circles (spheres, cylinders, capsules, meshes)."""
        return self.obstacle_solids

    def goal_frame(self) -> str | None:
        """The frame a pose target is for (``None`` for a position target)."""
        return self.target_frame

    def goal_rotation(self) -> np.ndarray | None:
        """The goal orientation of a pose target (world axes of the goal frame, as columns); ``None`` without."""
        return self.target_rotation

    def cubbies(self) -> list[Any]:
        return self.shelves

    def goal_cubby(self) -> Any:
        if self.target_cubby is None:
            raise ValueError("this term needs a target cubby: the scene has no cubbies or the goal is not one")
        return self.target_cubby

    def collision_spheres(self, *, fixed: bool = False) -> list[Any]:
        """The robot's moving collision spheres; with ``fixed`` also those on its fixed base (self-collision)."""
        if not isinstance(self.system, RobotSystem):
            raise ValueError("collision spheres need a robot system")
        robot = self.system.robot
        return robot.collision_points if fixed else robot.moving_points

    def self_collision_pairs(self) -> list[tuple[str, str]]:
        """The robot file's ``self_collision_pairs`` (collision sphere names)."""
        if not isinstance(self.system, RobotSystem):
            raise ValueError("self-collision pairs need a robot system")
        return [tuple(pr) for pr in self.system.robot.description.self_collision_pairs]

    def kinematics(self) -> Any:
        if not isinstance(self.system, RobotSystem):
            raise ValueError("this term needs a robot system (its kinematics); the scene's system is a point")
        return self.system.kinematics


def place_term(ctx: CompileContext, cfg: TermConfig, layer: str, fabric_kind: str) -> list[Placement]:
    """Instantiate one term from its config (params validated against its type's model)."""
    kind = REGISTRY[cfg.type]()
    params = kind.Params.model_validate(cfg.params)
    placements = kind.place(params, ctx, cfg.name, layer, cfg.role or kind.role, cfg.form or fabric_kind)
    for p in placements:
        ctx.tree.add_term(p.space, p.term)
    return placements


def execution_law(cfg: Any, joint_speed_limits: np.ndarray | None = None) -> ExecutionLaw:
    """The law of a behaviour's ``execution`` block (``speed_control``, ``damping``, else the energized geometry)."""
    law = getattr(cfg, "law", None)
    if law == "speed_control":
        limits = None if joint_speed_limits is None else tuple(float(v) for v in joint_speed_limits)
        return SpeedControl(**cfg.model_dump(exclude={"law", "frame"}), joint_speed_limits=limits)
    if law == "damping":
        return BasicDamping(cfg.beta)
    return EnergizedGeometry()


def compile_fabric(
    behavior: BehaviorConfig,
    system: PointSystem | RobotSystem,
    target: np.ndarray,
    obstacles: list[tuple[np.ndarray, float]] = (),
    limits: tuple[np.ndarray, np.ndarray] | None = None,
    boxes: list[Any] = (),
    cubbies: list[Any] = (),
    target_cubby: Any = None,
    fast: bool = False,
    solids: list[Any] = (),
    goal_frame: str | None = None,
    goal_rotation: np.ndarray | None = None,
) -> Fabric:
    """Build the transform tree of ``behavior`` for one problem (layers already resolved to inline layers);
    with ``fast`` also its flat evaluation plan, which :meth:`Fabric.accel` then runs.

    The goal (``target``, with ``goal_rotation`` for a pose goal) and the obstacles stay inputs of the result:
    :meth:`Fabric.set_goal`, and :meth:`Fabric.set_obstacle_pose` with the index of an obstacle among
    ``boxes``, then ``solids``, then ``obstacles`` (circles), in that order."""
    tree = TransformTree(system.nq, system.prepare)
    ctx = CompileContext(
        tree,
        system,
        np.asarray(target, dtype=float),
        list(obstacles),
        limits,
        list(boxes),
        list(cubbies),
        target_cubby,
        list(solids),
        goal_frame,
        goal_rotation,
    )
    disabled = set(behavior.disable)
    for layer in behavior.layers:
        if not layer.enabled or layer.name in disabled:
            continue
        for term in layer.terms:
            if term.enabled and term.name not in disabled:
                place_term(ctx, term, layer.name, behavior.fabric)
    goal_space = "root"
    if behavior.objective is not None and behavior.objective.name not in disabled:
        goal_space = place_term(ctx, behavior.objective, "objective", behavior.fabric)[0].space
    tree.add_term(system.frame_space(tree, getattr(behavior.execution, "frame", None)), ExecutionEnergy())
    rated = system.robot.rated if isinstance(system, RobotSystem) else None
    law = execution_law(behavior.execution, None if rated is None else rated.velocity)
    plan = None
    if fast:
        from fabricctl.fabric.plan import NotPlannable, build_plan

        try:
            plan = build_plan(tree, law, goal_space, ctx.inputs.goal_changes)
        except NotPlannable:
            plan = None
    return Fabric(tree, law, goal_space, plan, ctx.inputs)
