"""A loaded scene ready to run: its system, MuJoCo model, obstacles and run settings."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from fabricctl.compile import PointSystem, RobotSystem, compile_fabric
from fabricctl.config.behavior import BehaviorConfig
from fabricctl.config.scene import CircleConfig, PointSystemConfig, ProblemConfig, SceneConfig
from fabricctl.geometry import Box, Circle
from fabricctl.maps.cubbies import Cubby, CubbySet
from fabricctl.robots.ik import solve_ik
from fabricctl.sim.runner import RunResult, RunSettings, Simulation, run
from fabricctl.sim.scene_model import add_obstacles, add_point, new_spec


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
    cubbies: dict[str, Cubby] = field(default_factory=dict)
    _starts: dict[str, np.ndarray] = field(default_factory=dict)

    @staticmethod
    def build(config: SceneConfig, base_dir: Path) -> SceneRuntime:
        obstacles = [
            Circle(np.array(o.center), o.radius)
            if isinstance(o, CircleConfig)
            else Box(np.array(o.center), np.array(o.size), o.yaw)
            for o in config.obstacles
        ]
        sysc = config.system
        spec = new_spec(config.tracking.dt, gravity=not isinstance(sysc, PointSystemConfig))
        lower = upper = None
        if isinstance(sysc, PointSystemConfig):
            system = PointSystem(sysc.dim)
            add_point(spec, sysc.dim, sysc.radius, sysc.mass)
        else:
            from fabricctl.robots import load_robot
            from fabricctl.sim.robot_model import add_robot

            limits = None if sysc.joint_limits is None else (sysc.joint_limits.lower, sysc.joint_limits.upper)
            robot = load_robot(base_dir / sysc.robot, base_pose=tuple(sysc.base_pose), joint_limits=limits)
            system = RobotSystem(robot)
            add_robot(spec, robot)
            lower, upper = robot.lower, robot.upper
        cubbies: dict[str, Cubby] = {}
        if config.cubbies is not None:
            cc = config.cubbies
            for sc in cc.sets:
                cs = CubbySet(
                    sc.name, sc.rows, sc.cols, np.array(sc.opening), sc.yaw, tuple(sc.row_names), cc.size, cc.wall
                )
                obstacles.extend(cs.walls())
                cubbies.update({c.name: c for c in cs.cubbies()})
        names = add_obstacles(spec, obstacles)
        sim = Simulation(spec.compile(), names, sysc.dim if isinstance(sysc, PointSystemConfig) else 3)
        s = config.success
        settings = RunSettings(
            duration=config.duration,
            method=config.integrator.method,
            dt=config.integrator.dt,
            kp=config.tracking.kp,
            kd=config.tracking.kd,
            tolerance=s.tolerance,
            rest_speed=s.rest_speed,
            stop_at_rest=s.stop_at_rest,
            max_speed=s.max_speed,
            lower=lower,
            upper=upper,
        )
        circles = [(np.array(o.center, dtype=float), o.radius) for o in obstacles if isinstance(o, Circle)]
        boxes = [o for o in obstacles if isinstance(o, Box)]
        return SceneRuntime(config, base_dir, system, sim, settings, circles, names, boxes, cubbies)

    def problems(self) -> list[ProblemConfig]:
        """The scene's problems: listed ones, or its default cubby pairs."""
        if self.config.problems or self.config.cubbies is None:
            return list(self.config.problems)
        return [self.cubby_problem(a, b) for a, b in self.config.cubbies.default]

    def cubby_problem(self, start: str, goal: str) -> ProblemConfig:
        """Start at rest inside cubby ``start`` (IK, collision-free), target the centre of cubby ``goal``."""
        for name in (start, goal):
            if name not in self.cubbies:
                from fabricctl.config.errors import unknown_name_hint

                raise ValueError(
                    f"unknown cubby {name!r}; " + unknown_name_hint(name, list(self.cubbies), what="cubbies")
                )
        return ProblemConfig(
            id=f"{start}->{goal}",
            start=list(self.start_configuration(start)),
            target=list(self.cubbies[goal].center),
            goal_cubby=goal,
        )

    def start_configuration(self, cubby: str) -> np.ndarray:
        """A collision-free configuration with the tool at the cubby's centre, pointing into it."""
        if cubby not in self._starts:
            self._starts[cubby] = self._reach(self.cubbies[cubby])
        return self._starts[cubby]

    def _reach(self, c: Cubby) -> np.ndarray:
        """IK from seeds facing the cubby, the tool along ``−n`` or tilted down by 20° / 35°."""
        robot = self.system.robot
        x, y, yaw = robot.base_pose
        base_yaw = float(np.arctan2(c.center[1] - y, c.center[0] - x) - yaw)
        best = (np.inf, None)
        for tilt in (0.0, 0.35, 0.6):
            approach = -c.normal * np.cos(tilt) - np.array([0.0, 0.0, np.sin(tilt)])
            for lift in (0.3, 0.0, 0.6):
                seed = np.array([base_yaw, lift, 0.0, -2.0, 0.0, 2.3, 0.78])
                q, err = solve_ik(robot, "tcp", c.center, approach, seed)
                self.sim.reset(q)
                hit = self.sim.contact_now()
                if err < 1e-3 and hit is None:
                    return q
                best = min(best, (err, hit), key=lambda b: b[0])
        raise ValueError(
            f"cubby {c.name!r}: no collision-free configuration reaches its centre {c.center.round(3).tolist()} "
            f"(best IK error {best[0]:.3f} m, contact {best[1]}); move the shelf or the base pose"
        )

    def run_problem(self, behavior: BehaviorConfig, problem: ProblemConfig) -> RunResult:
        target = np.array(problem.target, dtype=float)
        circles = self.circles if problem.obstacles is None else [self.circles[i] for i in problem.obstacles]
        limits = None
        settings = self.settings
        if problem.joint_limits is not None:
            limits = (np.array(problem.joint_limits.lower), np.array(problem.joint_limits.upper))
            settings = replace(settings, lower=limits[0], upper=limits[1])
        fabric = compile_fabric(
            behavior,
            self.system,
            target,
            circles,
            limits,
            self.boxes,
            list(self.cubbies.values()),
            self.cubbies.get(problem.goal_cubby) if problem.goal_cubby else None,
        )
        self.sim.enable_obstacles(
            None if problem.obstacles is None else [self.obstacle_names[i] for i in problem.obstacles]
        )
        result = run(problem.id, fabric.accel, self.sim, np.array(problem.start), target, settings)
        if circles and isinstance(self.system, PointSystem):
            result.min_clearance = min_circle_clearance(result.trajectory["point"], circles)
        return result


def min_circle_clearance(points: np.ndarray, circles: list[tuple[np.ndarray, float]]) -> float:
    """Smallest distance of the point's path (MuJoCo states) to a circular obstacle's boundary."""
    dims = circles[0][0].shape[0]
    return float(min(np.min(np.linalg.norm(points[:, :dims] - c, axis=1)) - r for c, r in circles))
