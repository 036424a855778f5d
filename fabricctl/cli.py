"""The ``fabricctl`` command line (typer). Thin: parsing, error reporting, and printing."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from fabricctl.config.errors import ConfigError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Design reactive motion with geometric fabrics: compile YAML behaviours, run scenes in MuJoCo.",
)

SceneArg = Annotated[Path, typer.Argument(help="scene file (YAML)")]
BehaviorOpt = Annotated[
    Path | None, typer.Option("--behavior", "-b", help="behaviour file; the scene's default if omitted")
]
OutOpt = Annotated[Path | None, typer.Option("--out", help="directory for results.json, trajectories and figures")]
JsonOpt = Annotated[bool, typer.Option("--json", help="print exactly one JSON document on stdout")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override a behaviour parameter: key.path=value")]
ProblemOpt = Annotated[list[str] | None, typer.Option("--problem", "-p", help="run only these problem ids")]


def user_errors(fn: Callable) -> Callable:
    """Report a user's mistake (bad file, bad option) as a message and exit code 2, never a traceback."""

    @wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ConfigError as exc:
            typer.echo(str(exc), err=True)
            raise typer.Exit(2) from None
        except (ValueError, KeyError, FileNotFoundError) as exc:
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            typer.echo(f"error: {msg}", err=True)
            raise typer.Exit(2) from None

    return wrapper


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _runtime(scene: Path, sets: list[str] | None = None):
    from fabricctl.config.load import load_scene
    from fabricctl.experiments.scene_runtime import SceneRuntime

    cfg, _ = load_scene(scene)
    return cfg, SceneRuntime.build(cfg, scene.resolve().parent)


@app.command()
@user_errors
def run(
    scene: SceneArg,
    behavior: BehaviorOpt = None,
    out: OutOpt = None,
    json_out: JsonOpt = False,
    set_: SetOpt = None,
    problem: ProblemOpt = None,
    from_: Annotated[str | None, typer.Option("--from", help="start cubby (cubby scenes)")] = None,
    to: Annotated[str | None, typer.Option("--to", help="goal cubby, or a sequence A,B,C")] = None,
    layers: Annotated[str | None, typer.Option("--layers", help="behaviour layers to keep, e.g. 1,2")] = None,
) -> None:
    """Run a scene's problems with a behaviour in MuJoCo and report success, time, error and path length."""
    from fabricctl.config.load import load_behavior
    from fabricctl.experiments.runs import default_behavior_path, run_goal_sequence, run_problems
    from fabricctl.report.results import run_document, write_run
    from fabricctl.report.tables import console, results_table

    cfg, runtime = _runtime(scene)
    bpath = behavior or default_behavior_path(cfg, scene)
    keep = [int(k) for k in layers.split(",")] if layers else None
    b = load_behavior(bpath, set_ or [], layers=keep)
    log = lambda r: _log(f"  {r.id}: {'ok' if r.success else r.reason}")  # noqa: E731
    if from_ or to:
        if not (from_ and to):
            raise ValueError("--from and --to go together (cubby names)")
        results = run_goal_sequence(runtime, b, from_, to.split(","), log)
    else:
        results = run_problems(runtime, b, problem, log)
    doc = run_document(str(scene), str(bpath), results)
    if out:
        write_run(out, doc, results, {"behavior": b.config.model_dump(), "scene": cfg.model_dump(), "set": set_ or []})
        _run_figures(out, runtime, results, b.config.name or bpath.stem)
    if json_out:
        print(json.dumps(doc))
    else:
        console.print(results_table(f"{cfg.name} · {b.config.name or bpath.stem}", results))
    raise typer.Exit(0)


def _run_figures(out: Path, runtime, results, title: str) -> None:
    from fabricctl.experiments.runs import speed_profile
    from fabricctl.report.figures import Panel, paths_figure, speed_figure

    panel = Panel(
        title,
        {"paths": [r.trajectory["point"] for r in results]},
        runtime.circles,
        [np.array(p.target) for p in runtime.config.problems],
    )
    paths_figure([panel], out / "paths.png")
    speed_figure([(title, [speed_profile(r) for r in results])], out / "speed.png")


@app.command()
@user_errors
def compare(
    scene: SceneArg,
    behavior: Annotated[list[Path], typer.Option("--behavior", "-b", help="behaviours to compare")],
    speeds: Annotated[str | None, typer.Option(help="desired speeds v_d, e.g. 2,4")] = None,
    out: OutOpt = None,
    json_out: JsonOpt = False,
    set_: SetOpt = None,
    problem: ProblemOpt = None,
) -> None:
    """Run several behaviours (each at several speeds) side by side: success, path consistency across the
    speeds (arc-length integral in configuration space), speed statistics, and figures (Fig. 7 / Fig. 8)."""
    from fabricctl.experiments.runs import consistency, run_speeds, speed_profile
    from fabricctl.report.figures import Panel, paths_figure, speed_figure

    cfg, runtime = _runtime(scene)
    vs = [float(v) for v in speeds.split(",")] if speeds else None
    doc = {"scene": str(scene), "behaviors": []}
    panels, speed_panels, desired = [], [], []
    for bpath in behavior:
        name, runs = run_speeds(runtime, bpath, vs, set_ or [], problem)
        entry = {"behavior": str(bpath), "name": name, "runs": []}
        for sr in runs:
            profiles = [speed_profile(r) for r in sr.results]
            entry["runs"].append(
                {
                    "v_d": sr.speed,
                    "success_rate": sum(r.success for r in sr.results) / len(sr.results),
                    "n": len(sr.results),
                    "failures": {r.id: r.reason for r in sr.results if not r.success},
                    "speed": _speed_stats(profiles, sr.speed, runtime.settings.tolerance, sr.results),
                }
            )
        if len(runs) > 1:
            table, _ = consistency(runs)
            entry["consistency"] = {
                "speeds": [sr.speed for sr in runs],
                "table": table.tolist(),
                "mean_offdiagonal": float(table[~np.eye(len(runs), dtype=bool)].mean()),
            }
        doc["behaviors"].append(entry)
        panels.append(
            Panel(
                name,
                {f"v_d={sr.speed:g}": [r.trajectory["point"] for r in sr.results] for sr in runs},
                runtime.circles,
                [np.array(p.target) for p in runtime.config.problems],
            )
        )
        speed_panels.append((name, [speed_profile(r) for r in runs[0].results]))
        desired.append(runs[0].speed if np.isfinite(runs[0].speed) else None)
        _log(
            f"{name}: "
            + ", ".join(f"v_d={r['v_d']:g} {100 * r['success_rate']:.0f}%" for r in entry["runs"])
            + (f", consistency {entry['consistency']['mean_offdiagonal']:.4f}" if "consistency" in entry else "")
        )
    if out:
        out.mkdir(parents=True, exist_ok=True)
        (out / "compare.json").write_text(json.dumps(doc, indent=2))
        paths_figure(panels, out / "paths.png")
        speed_figure(speed_panels, out / "speed.png", desired=desired)
    if json_out:
        print(json.dumps(doc))
    else:
        _print_compare(doc)


def _speed_stats(profiles, v_d, tol, results) -> dict:
    """Speed statistics over the cruise phase: from 1 s after the start until the point is within 0.5 of
    its target (before the damping region); the time to first reach 90 % of ``v_d``."""
    stds, means, rise = [], [], []
    for (t, v), r in zip(profiles, results, strict=True):
        d = np.linalg.norm(r.trajectory["point"] - r.trajectory["point"][-1], axis=1)
        cruise = (t >= 1.0) & (d > 0.5)
        if cruise.sum() > 10:
            stds.append(float(np.std(v[cruise])))
            means.append(float(np.mean(v[cruise])))
        if np.isfinite(v_d):
            hit = np.flatnonzero(v >= 0.9 * v_d)
            rise.append(float(t[hit[0]]) if hit.size else float("nan"))
    out = {
        "cruise_mean": float(np.mean(means)) if means else None,
        "cruise_std": float(np.mean(stds)) if stds else None,
    }
    if rise:
        out["rise_time_90"] = float(np.nanmean(rise))
        if means:
            out["cruise_within_10pct"] = bool(abs(np.mean(means) - v_d) <= 0.1 * v_d)
    return out


def _print_compare(doc: dict) -> None:
    from rich.table import Table

    from fabricctl.report.tables import console

    t = Table(title=f"compare · {doc['scene']}", title_justify="left")
    for col in ("behaviour", "v_d", "success", "cruise speed", "cruise std", "consistency"):
        t.add_column(col)
    for e in doc["behaviors"]:
        for k, r in enumerate(e["runs"]):
            s = r["speed"]
            t.add_row(
                e["name"] if k == 0 else "",
                f"{r['v_d']:g}",
                f"{100 * r['success_rate']:.1f} %",
                "-" if s["cruise_mean"] is None else f"{s['cruise_mean']:.3f}",
                "-" if s["cruise_std"] is None else f"{s['cruise_std']:.3f}",
                f"{e['consistency']['mean_offdiagonal']:.4f}" if "consistency" in e and k == 0 else "",
            )
    console.print(t)


@app.command()
@user_errors
def consistency(
    scene: SceneArg,
    speeds: Annotated[str, typer.Option(help="desired execution speeds v_d")] = "0.5,0.75,1.0,1.5,2.0",
    targets: Annotated[str | None, typer.Option(help="cubbies or problem ids; the scene's default")] = None,
    behavior: Annotated[list[Path] | None, typer.Option("--behavior", "-b", help="behaviours to compare")] = None,
    workers: Annotated[int, typer.Option(help="worker processes")] = 1,
    out: OutOpt = None,
    json_out: JsonOpt = False,
    set_: SetOpt = None,
) -> None:
    """Path consistency across execution speeds (Table I): the average arc-length integral in configuration
    space of each speed's path against each other speed's path, over the targets."""
    from fabricctl.config.load import load_scene
    from fabricctl.experiments.consistency import run_study
    from fabricctl.experiments.runs import default_behavior_path

    cfg, _ = load_scene(scene)
    paths = behavior or [default_behavior_path(cfg, scene)]
    vs = [float(v) for v in speeds.split(",")]
    tg = targets.split(",") if targets else None
    studies = []
    for bpath in paths:
        _log(f"consistency: {bpath} at v_d = {vs}")
        studies.append(run_study(scene, bpath, vs, tg, set_ or [], workers))
    main = studies[0]
    table, per = main.table()
    doc = {
        "scene": str(scene),
        "behavior": main.behavior,
        "speeds": vs,
        "targets": main.targets,
        "table": table.tolist(),
        "symmetrised": False,
        "table_symmetric": main.table(symmetric=True)[0].tolist(),
        "per_target": per,
        "achieved_speed": main.achieved_speed(),
        "success": {f"{v:g}": [main.runs[(i, t)].success for t in main.targets] for i, v in enumerate(vs)},
        "comparison": {s.behavior: float(_offdiag(s.table()[0])) for s in studies},
    }
    if out:
        out.mkdir(parents=True, exist_ok=True)
        (out / "consistency.json").write_text(json.dumps(doc, indent=2))
        _consistency_figure(main, out / "paths_speeds.png")
    if json_out:
        print(json.dumps(doc))
    else:
        _print_consistency(doc)


def _offdiag(t: np.ndarray) -> float:
    return float(t[~np.eye(len(t), dtype=bool)].mean()) if len(t) > 1 else 0.0


def _consistency_figure(study, out: Path) -> None:
    from fabricctl.experiments.runs import speed_profile
    from fabricctl.report.figures import Panel, paths_figure, speed_figure

    groups = {
        f"v_d={v:g}": [study.runs[i, t].trajectory["point"] for t in study.targets] for i, v in enumerate(study.speeds)
    }
    paths_figure([Panel("tool paths (top view)", groups)], out)
    first = study.targets[0]
    profiles = [speed_profile(study.runs[(i, first)]) for i in range(len(study.speeds))]
    speed_figure([(f"tool speed, target {first}", profiles)], out.with_name("speeds.png"))


def _print_consistency(doc: dict) -> None:
    from rich.table import Table

    from fabricctl.report.tables import console

    t = Table(title=f"arc-length integrals in configuration space (rad), mean over {len(doc['targets'])} targets; "
              "row = path, column = reference path (not symmetrised)", title_justify="left")
    t.add_column("speed")
    for v in doc["speeds"]:
        t.add_column(f"{v:g}", justify="right")
    for v, row in zip(doc["speeds"], doc["table"], strict=True):
        t.add_row(f"{v:g}", *(f"{x:.4f}" for x in row))
    console.print(t)
    for b, m in doc["comparison"].items():
        console.print(f"  mean off-diagonal  {m:.4f}  {b}")
    for v, peaks in doc["achieved_speed"].items():
        console.print(f"  v_d={v}: peak speed {np.mean(peaks):.3f} (min {np.min(peaks):.3f}, max {np.max(peaks):.3f})")


def main() -> None:  # pragma: no cover
    app()
