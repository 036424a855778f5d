"""A loaded scene ready to run: its system, MuJoCo model, obstacles and run settings."""

from __future__ import annotations

from dataclasses import dataclass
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
        return SceneRuntime(config, base_dir, system, sim, settings, circles)

    def problem(self, problem_id: str) -> ProblemConfig:
        for p in self.config.problems:
            if p.id == problem_id:
                return p
        raise KeyError(problem_id)

    def run_problem(self, behavior: BehaviorConfig, problem: ProblemConfig) -> RunResult:
        target = np.array(problem.target, dtype=float)
        fabric = compile_fabric(behavior, self.system, target, self.circles)
        result = run(problem.id, fabric.accel, self.sim, np.array(problem.start), target, self.settings)
        result.min_clearance = self.min_circle_clearance(result.trajectory["point"]) if self.circles else None
        return result

    def min_circle_clearance(self, points: np.ndarray) -> float:
        """Smallest distance of the system point's path to a circular obstacle's boundary (MuJoCo states)."""
        dims = self.circles[0][0].shape[0]
        return float(
            min(np.min(np.linalg.norm(points[:, :dims] - c, axis=1)) - r for c, r in self.circles)
        )
