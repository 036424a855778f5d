"""Path consistency across execution speeds (paper Sec. IX-C, Table I, Fig. 6).

For each target, the same task is run at every desired execution speed ``v_d`` (``execution.v_d``); the table
entry ``T[i, j]`` is the mean over targets of ``L(P_i, P_j)``, the arc-length integral in configuration space of
the path at speed ``i`` against the path at speed ``j`` (not symmetric; ``symmetric`` gives ``½(T + Tᵀ)``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fabricctl.config.behavior import Execution
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.config.scene import ProblemConfig
from fabricctl.experiments.metrics import mean_table
from fabricctl.experiments.runs import min_clearance
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.sim.runner import RunResult


def consistency_problems(runtime: SceneRuntime, targets: Sequence[str] | None) -> list[ProblemConfig]:
    """Cubby scenes: from the scene's consistency start to each named cubby; other scenes: problems by id."""
    cc = runtime.config.cubbies
    if cc is None:
        problems = runtime.problems()
        return problems if not targets else [runtime.problem(t) for t in targets]
    names = list(targets or cc.consistency_targets or runtime.cubbies)
    robot = runtime.system.robot
    start = list(cc.consistency_start or robot.default_configuration)
    out = []
    for name in names:
        if name not in runtime.cubbies:
            raise ValueError(f"unknown cubby {name!r}; known: {', '.join(runtime.cubbies)}")
        out.append(ProblemConfig(id=name, start=start, target=list(runtime.cubbies[name].target), goal_cubby=name))
    return out


_RUNTIME: dict[str, SceneRuntime] = {}


def _run_one(scene: str, behavior: str, sets: tuple[str, ...], v_d: float, problem: ProblemConfig) -> RunResult:
    if scene not in _RUNTIME:
        cfg, _ = load_scene(scene)
        _RUNTIME[scene] = SceneRuntime.build(cfg, Path(scene).resolve().parent)
    b = load_behavior(behavior, [*sets, f"execution.v_d={v_d}"])
    r = _RUNTIME[scene].run_problem(b.config, problem)
    keep = {k: r.trajectory[k] for k in ("t", "q", "point")}
    r.trajectory = keep
    return r


def peak_speed(r: RunResult) -> float:
    t, p = r.trajectory["t"], r.trajectory["point"]
    return float(np.max(np.linalg.norm(np.gradient(p, t, axis=0), axis=1)))


@dataclass
class Study:
    """One behaviour's runs ``(speed index, target) → result``."""

    behavior: str
    name: str
    execution: Execution
    """The behaviour's execution law (``v_d`` set per speed in its runs)."""
    speeds: list[float]
    targets: list[str]
    runs: dict[tuple[int, str], RunResult] = field(default_factory=dict)

    def table(self, symmetric: bool = False) -> tuple[np.ndarray, dict[str, list[list[float]]]]:
        n = len(self.speeds)
        return mean_table({t: [self.runs[(i, t)].trajectory["q"] for i in range(n)] for t in self.targets}, symmetric)

    def achieved_speed(self) -> dict[str, list[float]]:
        """Peak speed of the system point per desired speed, one value per target."""
        return {f"{v:g}": [peak_speed(self.runs[(i, t)]) for t in self.targets] for i, v in enumerate(self.speeds)}

    def document(self) -> dict:
        table, per = self.table()
        return {
            "behavior": self.behavior,
            "name": self.name,
            "table": table.tolist(),
            "table_symmetric": self.table(symmetric=True)[0].tolist(),
            "mean_offdiagonal": float(table[~np.eye(len(table), dtype=bool)].mean()) if len(table) > 1 else 0.0,
            "per_target": per,
            "achieved_speed": self.achieved_speed(),
            "min_clearance": min_clearance(list(self.runs.values())),
            "success": {f"{v:g}": [self.runs[(i, t)].success for t in self.targets] for i, v in enumerate(self.speeds)},
        }


def consistency_document(scene: str, studies: Sequence[Study]) -> dict:
    """The ``fabricctl consistency`` JSON: shared speeds and targets, one entry per behaviour. Tables are
    ``T[i, j] = L(P_i, P_j)`` (row = path, column = reference; not symmetrised)."""
    return {
        "scene": scene,
        "speeds": studies[0].speeds,
        "targets": studies[0].targets,
        "behaviors": [s.document() for s in studies],
    }


def run_study(scene: Path, behavior: Path, speeds: Sequence[float], targets: Sequence[str] | None,
              sets: Sequence[str] = (), workers: int = 1,
              on_result: Callable[[RunResult], None] | None = None, runtime: SceneRuntime | None = None) -> Study:
    """Run ``behavior`` towards every target at every speed; ``on_result`` is called as each run ends. ``runtime``
    is the scene already built (by the preflight), else it is built here."""
    if runtime is None:
        cfg, _ = load_scene(scene)
        runtime = SceneRuntime.build(cfg, scene.resolve().parent)
    problems = consistency_problems(runtime, targets)
    b = load_behavior(behavior, sets)
    study = Study(str(behavior), b.config.name or behavior.stem, b.config.execution, list(speeds),
                  [p.id for p in problems])
    jobs = [(i, v, p) for i, v in enumerate(speeds) for p in problems]
    args = (str(scene.resolve()), str(behavior.resolve()), tuple(sets))
    done = on_result or (lambda r: None)
    if workers <= 1:
        for i, v, p in jobs:
            study.runs[(i, p.id)] = r = _run_one(*args, v, p)
            done(r)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_run_one, *args, v, p): (i, p.id) for i, v, p in jobs}
            for fut in as_completed(futures):
                study.runs[futures[fut]] = r = fut.result()
                done(r)
    return study
