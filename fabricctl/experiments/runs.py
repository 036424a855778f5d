"""Running a behaviour on a scene's problems, and grids of behaviours × speeds (comparisons, consistency)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabricctl.config.behavior import DampingConfig, Execution, SpeedControlConfig
from fabricctl.config.load import LoadedBehavior, load_behavior
from fabricctl.config.scene import SceneConfig
from fabricctl.experiments.metrics import mean_table
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.sim.runner import RunResult


def default_behavior_path(scene: SceneConfig, scene_path: Path) -> Path:
    if scene.behavior is None:
        raise ValueError("the scene names no default behaviour; pass --behavior FILE")
    return (scene_path.parent / scene.behavior).resolve()


def run_problems(
    runtime: SceneRuntime,
    behavior: LoadedBehavior,
    problem_ids: Sequence[str] | None = None,
    progress: Callable[[RunResult], None] | None = None,
) -> list[RunResult]:
    problems = runtime.problems() if not problem_ids else [runtime.problem(p) for p in problem_ids]
    results = []
    for p in problems:
        r = runtime.run_problem(behavior.config, p)
        results.append(r)
        if progress:
            progress(r)
    return results


def run_goal_sequence(
    runtime: SceneRuntime,
    behavior: LoadedBehavior,
    start: str,
    goals: Sequence[str],
    progress: Callable[[RunResult], None] | None = None,
) -> list[RunResult]:
    """Cubby ``start`` → ``goals[0]`` → ``goals[1]`` …: the goal changes when each is reached (at rest);
    each leg starts from the MuJoCo state the previous one ended in. Stops at the first failed leg."""
    results = []
    problem = runtime.cubby_problem(start, goals[0])
    for k, goal in enumerate(goals):
        if k > 0:
            q = results[-1].trajectory["q"][-1]
            problem = problem.model_copy(
                update={
                    "id": f"{goals[k - 1]}->{goal}",
                    "start": list(q),
                    "target": list(runtime.cubbies[goal].target),
                    "goal_cubby": goal,
                }
            )
        r = runtime.run_problem(behavior.config, problem)
        results.append(r)
        if progress:
            progress(r)
        if not r.success:
            break
    return results


@dataclass
class SpeedRuns:
    """One behaviour's results under one execution law (``execution.v_d`` set per speed)."""

    execution: Execution
    results: list[RunResult]

    @property
    def speed(self) -> float | None:
        """The desired speed ``v_d``; ``None`` for laws without one (damping)."""
        return getattr(self.execution, "v_d", None)

    @property
    def label(self) -> str:
        """``v_d=2 m/s`` for speed control, ``damping β=4`` for basic damping, the law's name otherwise."""
        if self.speed is not None:
            return f"v_d={self.speed:g} m/s"
        if isinstance(self.execution, DampingConfig):
            return f"damping β={self.execution.beta:g}"
        return self.execution.law


def min_clearance(results: Sequence[RunResult]) -> float | None:
    """The smallest clearance to the scene's obstacles over the runs, ``None`` if none was measured."""
    gaps = [r.min_clearance for r in results if r.min_clearance is not None]
    return min(gaps) if gaps else None


def damping_radius(execution: Execution) -> float | None:
    """Distance to the target inside which speed control's damping switch ``s_β`` (Eq. 8) exceeds 0.1:
    ``r + 1.1/α_β``; ``None`` for other laws."""
    if isinstance(execution, SpeedControlConfig):
        return execution.r + 1.1 / execution.alpha_beta
    return None


def run_speeds(
    runtime: SceneRuntime,
    behavior_path: Path,
    speeds: Sequence[float] | None,
    sets: Sequence[str],
    problem_ids: Sequence[str] | None,
    progress: Callable[[RunResult], None] | None = None,
    layers: Sequence[int] | None = None,
) -> tuple[str, list[SpeedRuns]]:
    """Run one behaviour (optionally a subset of its layers) at each desired execution speed
    (``execution.v_d``), or at its own if none."""
    out = []
    name = ""
    for v in speeds or [None]:
        extra = [] if v is None else [f"execution.v_d={v}"]
        b = load_behavior(behavior_path, [*sets, *extra], layers=layers)
        name = b.config.name or behavior_path.stem
        out.append(SpeedRuns(b.config.execution, run_problems(runtime, b, problem_ids, progress)))
    return name, out


def consistency(runs: list[SpeedRuns], space: str = "q") -> tuple[np.ndarray, dict[str, list[list[float]]]]:
    """Mean over problems of ``L(P_speed_i, P_speed_j)`` in configuration space, and per-problem tables."""
    return mean_table({r.id: [sr.results[k].trajectory[space] for sr in runs] for k, r in enumerate(runs[0].results)})


def speed_profile(result: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """Speed of the system point (particle / tool frame) over time, from MuJoCo's recorded positions."""
    t, p = result.trajectory["t"], result.trajectory["point"]
    return t, np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
