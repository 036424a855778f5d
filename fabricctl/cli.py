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
    """Report a user's mistake (bad file, bad option) as a message and exit code 2, never a traceback.

    Before the command runs, what its arguments name (``scene``, ``behavior``, ``--set``, ``--layers``,
    ``--from``/``--to``, ``--problem``) is checked by :func:`fabricctl.config.load.preflight`, so every mistake
    is reported at its ``FILE:LINE:COL``, all at once. Commands that load their files themselves opt out with
    ``fn.preflight = False``.
    """

    @wraps(fn)
    def wrapper(*args, **kwargs):
        from pydantic import ValidationError

        try:
            if getattr(fn, "preflight", True):
                _preflight(kwargs)
            return fn(*args, **kwargs)
        except ConfigError as exc:
            typer.echo(str(exc), err=True)
            raise typer.Exit(2) from None
        except ValidationError as exc:
            for e in exc.errors(include_url=False):
                where = ".".join(str(p) for p in e["loc"])
                typer.echo(f"error: {where}: {e['msg']}" if where else f"error: {e['msg']}", err=True)
            raise typer.Exit(2) from None
        except (ValueError, KeyError, OSError) as exc:
            msg = exc.args[0] if isinstance(exc, KeyError) and not isinstance(exc, ValueError) and exc.args else exc
            typer.echo(f"error: {msg}", err=True)
            raise typer.Exit(2) from None

    return wrapper


def _preflight(kw: dict) -> None:
    """Validate the files and names a command is given (see :func:`user_errors`)."""
    scene = kw.get("scene")
    if not isinstance(scene, Path):
        return
    from fabricctl.config.load import preflight

    b = kw.get("behavior")
    behaviors = [b] if isinstance(b, Path) else [p for p in (b or []) if isinstance(p, Path)]
    layers = None
    text = kw.get("layers")
    if isinstance(text, str) and text:
        try:
            layers = [int(k) for k in text.split(",")]
        except ValueError:
            hint = "e.g. --layers 1,2"
            raise ConfigError.simple("--layers", f"expected layer numbers, got {text!r}", hint, line=1, col=1) from None
    cubbies = []
    for option, key in (("--from", "from_"), ("--to", "to")):
        if isinstance(kw.get(key), str) and kw[key]:
            cubbies.append((option, kw[key].split(",")))
    problems = [p for p in (kw.get("problem") or []) if isinstance(p, str)]
    sets = [x for x in (kw.get("set_") or []) if isinstance(x, str)]
    preflight(scene, behaviors, sets, layers, cubbies, problems)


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
    video: Annotated[bool, typer.Option("--video", help="also render an MP4 of each problem into --out")] = False,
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
    if video:
        from fabricctl.sim.video import render_video

        if out is None:
            raise ValueError("--video needs --out DIR")
        for r in results:
            path = render_video(runtime.sim.model, r.trajectory["t"], r.trajectory["q"], out / f"{r.id}.mp4")
            _log(f"  video: {path}")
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
    _arm_figure(out, runtime, {title: results})


def _arm_figure(out: Path, runtime, runs: dict) -> None:
    """Fig. 3 for planar robots: the arm along its trajectories, one column per behaviour."""
    robot = getattr(runtime.system, "robot", None)
    if robot is not None and robot.planar:
        from fabricctl.report.arm_figure import arm_figure

        arm_figure(runs, runtime, out / "arm.png")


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
    layer_sets: Annotated[
        list[str] | None, typer.Option("--layer-sets", help="layer subsets to compare: --layer-sets 1 --layer-sets 1,2")
    ] = None,
) -> None:
    """Run several behaviours (each at several speeds, or on several layer subsets) side by side: success,
    path consistency across the speeds (arc-length integral in configuration space), speed statistics, and
    figures (Fig. 3 / 5 / 7 / 8)."""
    from fabricctl.config.behavior import SpeedControlConfig
    from fabricctl.config.load import load_behavior
    from fabricctl.experiments.runs import consistency, run_speeds, speed_profile
    from fabricctl.report.figures import Panel, paths_figure, speed_figure

    cfg, runtime = _runtime(scene)
    vs = [float(v) for v in speeds.split(",")] if speeds else None
    laws = [load_behavior(b, set_ or []).config.execution for b in behavior]
    # the cruise phase ends where speed control's damping switch s_β reaches 0.1, the same for every behaviour
    brake = max([x.r + 1.1 / x.alpha_beta for x in laws if isinstance(x, SpeedControlConfig)], default=0.5)
    doc = {"scene": str(scene), "behaviors": [], "cruise_until_distance": brake}
    panels, speed_panels, desired, arm_runs = [], [], [], {}
    subsets = [None] if not layer_sets else [[int(k) for k in ls.split(",")] for ls in layer_sets]
    targets = [np.array(p.target) for p in (runtime.problem(i) for i in problem)] if problem else [
        np.array(p.target) for p in runtime.problems()
    ]
    for bpath, keep in ((b, k) for b in behavior for k in subsets):
        name, runs = run_speeds(runtime, bpath, vs, set_ or [], problem, layers=keep)
        if keep is not None:
            name = f"{name} · layers {','.join(map(str, keep))}"
        entry = {"behavior": str(bpath), "name": name, "runs": []}
        for sr in runs:
            profiles = [speed_profile(r) for r in sr.results]
            entry["runs"].append(
                {
                    "v_d": sr.speed,
                    "success_rate": sum(r.success for r in sr.results) / len(sr.results),
                    "n": len(sr.results),
                    "failures": {r.id: r.reason for r in sr.results if not r.success},
                    "speed": _speed_stats(profiles, sr.speed, brake, sr.results),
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
                targets,
                boxes=runtime.boxes,
            )
        )
        speed_panels.append((name, [speed_profile(r) for r in runs[0].results]))
        arm_runs[name] = runs[0].results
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
        _arm_figure(out, runtime, arm_runs)
    if json_out:
        print(json.dumps(doc))
    else:
        _print_compare(doc)


def _speed_stats(profiles, v_d, brake, results) -> dict:
    """Speed statistics over the cruise phase: from 1 s after the start until the point is within ``brake`` of
    its final position (the damping region); the time to first reach 90 % of ``v_d``."""
    stds, means, rise = [], [], []
    for (t, v), r in zip(profiles, results, strict=True):
        d = np.linalg.norm(r.trajectory["point"] - r.trajectory["point"][-1], axis=1)
        cruise = (t >= 1.0) & (d > brake)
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


@app.command()
@user_errors
def sweep(
    scene: SceneArg,
    split: Annotated[str, typer.Option("--split", help="a split of the scene's `splits:` (e.g. validation)")],
    behavior: BehaviorOpt = None,
    layers: Annotated[str | None, typer.Option("--layers", help="behaviour layers to keep, e.g. 1,2")] = None,
    set_: SetOpt = None,
    workers: Annotated[
        int | None, typer.Option("--workers", "-j", help="parallel workers (default: every core / Ray CPU)")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="results directory (default runs/<scene>-<split>-<behaviour>)")
    ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="skip problems already in DIR/results.jsonl")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="discard the results already in DIR")] = False,
    json_out: JsonOpt = False,
    backend: Annotated[str, typer.Option("--backend", help="process (this machine) or ray")] = "process",
    address: Annotated[str | None, typer.Option("--address", help="Ray cluster address (default: local)")] = None,
) -> None:
    """Run every problem of a split in parallel: a progress bar, each result appended to DIR/results.jsonl as it
    ends, a summary (success rate, failures by reason, slowest problems) and DIR/success_matrix.png. Ctrl-C keeps
    the finished results; --resume continues."""
    from fabricctl.config.load import load_behavior, load_scene
    from fabricctl.experiments.runs import default_behavior_path
    from fabricctl.experiments.scene_runtime import SceneRuntime
    from fabricctl.experiments.splits import resolve_split
    from fabricctl.experiments.sweep import SweepJob, effective_config, make_backend, run_sweep, sweep_document
    from fabricctl.report.heatmap import success_matrix_figure
    from fabricctl.report.sweep_report import SweepProgress, summary_tables
    from fabricctl.report.tables import console

    if resume and overwrite:
        raise ValueError("--resume and --overwrite exclude each other")
    cfg, src = load_scene(scene)
    bpath = behavior or default_behavior_path(cfg, scene)
    try:
        keep = [int(k) for k in layers.split(",")] if layers else None
    except ValueError:
        raise ValueError(f"--layers takes layer numbers like 1,2,3, not {layers!r}") from None
    b = load_behavior(bpath, set_ or [], layers=keep)
    base_dir = scene.resolve().parent
    runtime = SceneRuntime.build(cfg, base_dir)  # the scene builds; its cubbies, in order
    problems = resolve_split(cfg, split, list(runtime.cubbies), src, str(scene))
    runner = make_backend(backend, workers, address)
    out = out or Path("runs") / f"{scene.stem}-{split}-{bpath.stem}"
    job = SweepJob(cfg, str(base_dir), b.config)
    effective = effective_config(
        scene_path=scene, scene=cfg, behavior_path=bpath, behavior=b.config, sets=set_ or [], layers=keep,
        split=split, problems=problems,
    )  # fmt: skip
    title = f"{cfg.name} · {split} · {b.config.name or bpath.stem}"
    progress = SweepProgress(title, len(problems))
    try:
        outcome = run_sweep(
            job, problems, out, backend=runner, effective=effective, resume=resume, overwrite=overwrite,
            on_result=progress.update, on_plan=lambda n, earlier: progress.start(earlier, n),
        )  # fmt: skip
    finally:
        progress.stop()
    doc = sweep_document(str(scene), str(bpath), split, outcome, backend, getattr(runner, "used_workers", workers))
    (out / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    matrix = any(p.start_cubby for p in problems) and bool(outcome.records)
    if matrix:
        success_matrix_figure(outcome.records, list(runtime.cubbies), out / "success_matrix.png", title)
    for table in summary_tables(doc, title):
        console.print(table)
    _log(f"results: {out}/results.jsonl, results.json" + (", success_matrix.png" if matrix else ""))
    if json_out:
        print(json.dumps(doc))
    if outcome.interrupted:
        _log(f"interrupted: {len(outcome.records)} of {len(problems)} done; the same command with --resume continues")
        raise typer.Exit(130)


# ------------------------------------------------------------------- validate, schema, tree, check (issue 7)


@app.command("validate")
@user_errors
def validate_cmd(
    files: Annotated[list[Path], typer.Argument(help="behaviour, layer, scene or robot files (kind from content)")],
    scene: Annotated[Path | None, typer.Option("--scene", help="also check behaviours against this scene")] = None,
    set_: SetOpt = None,
) -> None:
    """Check files without running anything: "ok" per file, or every problem and exit code 2."""
    from fabricctl.config.load import validate_file

    failed = False
    for f in files:
        try:
            typer.echo(f"{f}: ok ({validate_file(f, sets=set_ or [], scene=scene)})")
        except ConfigError as exc:
            typer.echo(str(exc), err=True)
            failed = True
    raise typer.Exit(2 if failed else 0)


validate_cmd.__wrapped__.preflight = False


@app.command("schema")
@user_errors
def schema_cmd(
    out: Annotated[Path | None, typer.Option("--out", help="write <kind>.schema.json files into DIR")] = None,
    kind: Annotated[str | None, typer.Option("--kind", help="print one: behavior, layer, scene or robot")] = None,
) -> None:
    """JSON Schemas of behaviour, layer, scene and robot files (for an editor's YAML language server)."""
    from fabricctl.config.schema import all_schemas, dumps, write_schemas

    if out is not None:
        for path in write_schemas(out):
            typer.echo(str(path))
        return
    schemas = all_schemas()
    if kind is not None and kind not in schemas:
        raise ValueError(f"unknown kind {kind!r}; one of {', '.join(schemas)}")
    print(dumps(schemas[kind] if kind else schemas), end="")


@app.command("tree")
@user_errors
def tree_cmd(
    scene: SceneArg,
    behavior: BehaviorOpt = None,
    set_: SetOpt = None,
    problem: Annotated[str | None, typer.Option("--problem", "-p", help="problem id; the first if omitted")] = None,
) -> None:
    """The compiled transform tree of a problem: spaces, maps and dimensions, terms with layer and channel."""
    from fabricctl.experiments.design_check import load_for_scene
    from fabricctl.report.tables import console
    from fabricctl.report.tree_view import render_tree

    loaded, runtime, fabric, prob = load_for_scene(scene, behavior, set_ or [], problem)
    console.print(render_tree(fabric.tree, loaded, title=f"{runtime.config.name} · problem {prob.id}"))


tree_cmd.__wrapped__.preflight = False


@app.command("check")
@user_errors
def check_cmd(
    behavior: Annotated[Path, typer.Argument(help="behaviour file")],
    scene: Annotated[Path, typer.Option("--scene", "-s", help="scene whose states the terms are evaluated on")],
    samples: Annotated[int, typer.Option(help="random states per term", min=1)] = 20,
    seed: Annotated[int, typer.Option(help="random seed")] = 0,
    set_: SetOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Design linter: per term, geometry HD2, metric HD0 and positive semi-definite, forcing a gradient field,
    energized geometry energy-conserving, on random states of the scene. Exit 1 on any failure."""
    from fabricctl.experiments.design_check import check_table, run_check
    from fabricctl.report.tables import console

    report = run_check(behavior, scene, samples=samples, seed=seed, sets=set_ or [])
    if json_out:
        print(json.dumps(report.to_dict()))
    else:
        console.print(check_table(report))
    raise typer.Exit(0 if report.ok else 1)


check_cmd.__wrapped__.preflight = False


def main() -> None:  # pragma: no cover
    app()
