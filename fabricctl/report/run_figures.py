"""The figures of ``run``, ``compare`` and ``consistency``, built from a scene and its results: paths among
the scene's obstacles (top and front views for a robot in 3-D), speed profiles, and the arm (planar robots)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from fabricctl.config.behavior import Execution
from fabricctl.experiments.compare import Comparison
from fabricctl.experiments.consistency import Study
from fabricctl.experiments.runs import SpeedRuns, damping_radius, speed_profile
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.sweep import reason_kind
from fabricctl.report.arm_figure import arm_figure as draw
from fabricctl.report.figures import FRONT, TOP, Panel, PathGroup, SpeedSeries, View, paths_figure, speed_figure
from fabricctl.sim.runner import RunResult

FEW = 6
"""Up to this many problems get a colour each in a speed plot."""


def views(runtime: SceneRuntime) -> tuple[View, ...]:
    robot = getattr(runtime.system, "robot", None)
    return (TOP, FRONT) if robot is not None and not robot.planar else (TOP,)


def speed_label(runtime: SceneRuntime) -> str:
    return "tool speed (m/s)" if hasattr(runtime.system, "robot") else "speed (m/s)"


def target_of(runtime: SceneRuntime, problem_id: str) -> tuple[str, np.ndarray]:
    """``(name, point)`` of a result's target: its goal cubby (ids ``from->to``, ``@offset`` ignored), else its
    problem's."""
    goal = problem_id.split("@")[0].split("->")[-1]
    if goal in runtime.cubbies:
        return goal, runtime.cubbies[goal].target
    return problem_id, np.array(runtime.problem(problem_id).position(), dtype=float)


def targets(runtime: SceneRuntime, results: Sequence[RunResult]) -> list[tuple[str, np.ndarray]]:
    """Each distinct target of the results, named when one name goes to it (many particles share a target)."""
    found: dict[tuple, tuple[set[str], np.ndarray]] = {}
    for r in results:
        name, point = target_of(runtime, r.id)
        found.setdefault(tuple(np.round(point, 6)), (set(), point))[0].add(name)
    return [(next(iter(names)) if len(names) == 1 else "", point) for names, point in found.values()]


def group(label: str, results: Sequence[RunResult]) -> PathGroup:
    """The results' paths of the system point, each failure marked with its kind (contact, joint limit …)."""

    return PathGroup(label, [r.trajectory["point"] for r in results],
                     ["" if r.success else reason_kind(r.reason) for r in results])


def _panel(runtime: SceneRuntime, title: str, groups: list[PathGroup], results: Sequence[RunResult]) -> Panel:
    tracks = [(r.trajectory["mocap"][:, j, :], r.trajectory["point"]) for r in results if "mocap" in r.trajectory
              for j in range(r.trajectory["mocap"].shape[1])]  # fmt: skip
    return Panel(title, groups, runtime.circles, runtime.boxes, targets(runtime, results), tracks)


def speed_series(result: RunResult, label: str, v_d: float | None, execution: Execution) -> SpeedSeries:
    """``result``'s speed; it enters speed control's damping region when ``s_β > 0.1``: within
    ``r + 1.1/α_β + τ‖ẋ‖`` of its final position (``τ`` the braking horizon)."""
    t, v = speed_profile(result)
    radius, t_damp = damping_radius(execution), None
    if radius is not None:
        d = np.linalg.norm(result.trajectory["point"] - result.trajectory["point"][-1], axis=1)
        inside = np.flatnonzero(d - execution.brake_horizon * v < radius)
        t_damp = float(t[inside[0]]) if inside.size else None
    return SpeedSeries(label, t, v, v_d, t_damp)


def run_figures(out: Path, runtime: SceneRuntime, results: Sequence[RunResult], title: str,
                execution: Execution) -> None:
    """``paths.png``, ``speed.png`` and, for planar robots, ``arm.png`` of one behaviour's results."""
    runs = SpeedRuns(execution, list(results))
    paths = group(f"{title} · {runs.label}", results)
    paths_figure([_panel(runtime, title, [paths], results)], out / "paths.png", views=views(runtime))
    label = (lambda r: r.id) if len(results) <= FEW else (lambda r: f"{len(results)} problems · {runs.label}")
    series = [speed_series(r, label(r), runs.speed, execution) for r in results]
    speed_figure([(f"{title} · {runs.label}", series)], out / "speed.png", ylabel=speed_label(runtime))
    arm_figure(out, runtime, {title: list(results)})


def compare_figures(out: Path, runtime: SceneRuntime, comparison: Comparison) -> None:
    """One column per behaviour: its paths at every execution setting; its speed profiles, one colour per
    setting (per problem when the behaviour ran at one setting on a few problems)."""
    panels, speeds = [], []
    for e in comparison.entries:
        results = [r for sr in e.runs for r in sr.results]
        groups = [group(sr.label, sr.results) for sr in e.runs]
        panels.append(_panel(runtime, e.name, groups, results))
        by_problem = len(e.runs) == 1 and len(results) <= FEW
        series = [speed_series(r, f"{r.id} · {sr.label}" if by_problem else sr.label, sr.speed, sr.execution)
                  for sr in e.runs for r in sr.results]
        speeds.append((f"{e.name}: {speed_label(runtime)}", series))
    paths_figure(panels, out / "paths.png", views=views(runtime))
    speed_figure(speeds, out / "speed.png", ylabel=speed_label(runtime))
    arm_figure(out, runtime, {e.name: e.runs[0].results for e in comparison.entries})


def consistency_figures(out: Path, runtime: SceneRuntime, studies: Sequence[Study]) -> None:
    """``paths_speeds.png``: per behaviour, the paths to every target (named at its star), one colour per
    speed; ``speeds.png``: per behaviour, the speed towards the first target at every speed."""
    panels, speeds = [], []
    for s in studies:
        groups = [group(f"v_d={v:g} m/s", [s.runs[(i, t)] for t in s.targets]) for i, v in enumerate(s.speeds)]
        what = "targets" if runtime.cubbies else "problems"
        panels.append(_panel(runtime, f"{s.name}: {len(s.targets)} {what} × {len(s.speeds)} speeds", groups,
                             list(s.runs.values())))
        first = s.targets[0]
        series = [speed_series(s.runs[(i, first)], f"v_d={v:g} m/s", v, s.execution)
                  for i, v in enumerate(s.speeds)]
        speeds.append((f"{s.name}: {speed_label(runtime)}, {what[:-1]} {first}", series))
    paths_figure(panels, out / "paths_speeds.png", views=views(runtime))
    speed_figure(speeds, out / "speeds.png", ylabel=speed_label(runtime))


def arm_figure(out: Path, runtime: SceneRuntime, runs: Mapping[str, list[RunResult]]) -> None:
    """Fig. 3 for planar robots: the arm along its trajectories, one column per behaviour."""
    robot = getattr(runtime.system, "robot", None)
    if robot is not None and robot.planar:
        draw(runs, runtime, out / "arm.png")
