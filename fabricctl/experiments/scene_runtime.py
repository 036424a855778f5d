"""A loaded scene ready to run: its system, MuJoCo model, obstacles and run settings."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fabricctl.compile import PointSystem, RobotSystem, compile_fabric
from fabricctl.config.behavior import BehaviorConfig
from fabricctl.config.scene import CircleConfig, PointSystemConfig, ProblemConfig, SceneConfig
from fabricctl.sim.runner import RunResult, RunSettings, Simulation, run
from fabricctl.sim.scene_model import Box, Circle, add_obstacles, add_point, new_spec


@dataclass
class SceneRuntime:
    config: SceneConfig
    base_dir: Path
    system: PointSystem | RobotSystem
    sim: Simulation
    settings: RunSettings
    circles: list[tuple[np.ndarray, float]]
    obstacle_names: list[str]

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
        return SceneRuntime(config, base_dir, system, sim, settings, circles, names)

    def problem(self, problem_id: str) -> ProblemConfig:
        for p in self.config.problems:
            if p.id == problem_id:
                return p
        raise KeyError(problem_id)

    def run_problem(self, behavior: BehaviorConfig, problem: ProblemConfig) -> RunResult:
        target = np.array(problem.target, dtype=float)
        circles = self.circles if problem.obstacles is None else [self.circles[i] for i in problem.obstacles]
        limits = None
        settings = self.settings
        if problem.joint_limits is not None:
            limits = (np.array(problem.joint_limits.lower), np.array(problem.joint_limits.upper))
            settings = replace(settings, lower=limits[0], upper=limits[1])
        fabric = compile_fabric(behavior, self.system, target, circles, limits)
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
