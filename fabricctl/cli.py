"""The ``fabricctl`` command line (typer). Thin: parsing, error reporting, and printing."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated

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
OutOpt = Annotated[
    Path | None,
    typer.Option("--out", help="directory for results.json, effective_config.json, trajectories/*.npz, paths.png, "
                 "speed.png (arm.png for planar arms; <id>.mp4 with --video)"),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="print exactly one JSON document on stdout")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override a behaviour parameter: key.path=value")]
ProblemOpt = Annotated[list[str] | None, typer.Option("--problem", "-p", help="run only these problem ids")]
WorkersOpt = Annotated[
    int | None, typer.Option("--workers", "-j", help="parallel workers (default: every core / Ray CPU)")
]
BackendOpt = Annotated[str, typer.Option("--backend", help="process (this machine) or ray")]
AddressOpt = Annotated[str | None, typer.Option("--address", help="Ray cluster address (default: local)")]
FailUnderOpt = Annotated[
    float | None,
    typer.Option("--fail-under", min=0.0, max=1.0, metavar="RATE", help="exit 1 if the success rate is below RATE"),
]


def user_errors(fn: Callable) -> Callable:
    """Report a user's mistake (bad file, bad option) as a message and exit code 2, never a traceback.

    Before the command runs, what its arguments name (``scene``, ``behavior``, ``--set``, ``--layers``,
    ``--from``/``--to``, ``--problem``) is checked by :func:`fabricctl.experiments.checks.preflight`, so every
    mistake is reported at its ``FILE:LINE:COL``, all at once; the scene it builds is the one the command runs on.
    Commands that load their files themselves opt out with ``fn.preflight = False``.
    """

    @wraps(fn)
    def wrapper(*args, **kwargs):
        from pydantic import ValidationError

        try:
            if kwargs.get("video"):
                import fabricctl.sim.video  # noqa: F401 - chooses MuJoCo's GL backend, before mujoco is imported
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
        finally:
            _CHECKED.clear()

    return wrapper


_CHECKED: dict[Path, object] = {}
"""The scene each preflight built, by path, for :func:`_runtime` (a scene is built once per command)."""


def _preflight(kw: dict) -> None:
    """Validate the files and names a command is given (see :func:`user_errors`)."""
    scene = kw.get("scene")
    if not isinstance(scene, Path):
        return
    from fabricctl.experiments.checks import preflight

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
    checked = preflight(scene, behaviors, sets, layers, cubbies, problems)
    if checked is not None:
        _CHECKED[scene] = checked


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _exit(success_rate: float, fail_under: float | None) -> None:
    """Exit 0 when the command ran; 1 when ``--fail-under`` is given and the success rate is below it."""
    raise typer.Exit(1 if fail_under is not None and success_rate < fail_under else 0)


def _progress(title: str, total: int):
    from fabricctl.report.progress import ProblemProgress

    return ProblemProgress(title, total)


def _checked(scene: Path):
    """The scene's :class:`~fabricctl.experiments.checks.Preflight`: the preflight's, else checked and built here."""
    checked = _CHECKED.pop(scene, None)
    if checked is None:
        from fabricctl.experiments.checks import Preflight, build_scene

        checked = Preflight(*build_scene(scene), {})
    return checked


def _runtime(scene: Path):
    """``(config, source, runtime)`` of the scene (:func:`_checked`)."""
    checked = _checked(scene)
    return checked.config, checked.source, checked.runtime


def _behavior(checked, path: Path, sets: list[str] | None, layers: list[int] | None):
    """The behaviour file ``path`` with ``sets`` and ``layers``: as the preflight loaded it, else loaded here."""
    from fabricctl.config.load import load_behavior, real_path

    loaded = checked.behaviors.get(real_path(path))
    return loaded if loaded is not None else load_behavior(path, sets or [], layers=layers)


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
    fail_under: FailUnderOpt = None,
) -> None:
    """Run a scene's problems with a behaviour in MuJoCo and report success, time, error and path length."""
    from fabricctl.experiments.runs import default_behavior_path, run_goal_sequence, run_problems
    from fabricctl.report.results import run_document, write_run
    from fabricctl.report.run_figures import run_figures, target_of
    from fabricctl.report.tables import console, results_table

    if video and out is None:
        raise ValueError("--video needs --out DIR")
    if bool(from_) != bool(to):
        raise ValueError("--from and --to go together (cubby names)")
    checked = _checked(scene)
    cfg, runtime = checked.config, checked.runtime
    bpath = behavior or default_behavior_path(cfg, scene)
    keep = [int(k) for k in layers.split(",")] if layers else None
    b = _behavior(checked, bpath, set_, keep)
    name = b.config.name or bpath.stem
    total = len(to.split(",")) if to else len(problem or runtime.problems())
    with _progress(f"{cfg.name} · {name}", total) as progress:
        done = lambda r: progress.update(r.summary())  # noqa: E731
        if from_:
            results = run_goal_sequence(runtime, b, from_, to.split(","), done)
        else:
            results = run_problems(runtime, b, problem, done)
    doc = run_document(str(scene), str(bpath), results)
    if out:
        effective = {"behavior": b.config.model_dump(), "scene": cfg.model_dump(), "set": set_ or [],
                     "layers": keep, "problems": problem, "from": from_, "to": to}  # fmt: skip
        write_run(out, doc, results, effective)
        run_figures(out, runtime, results, name, b.config.execution)
    if video:
        from fabricctl.sim.video import render_video

        for r in results:
            path = render_video(runtime.sim.model, r.trajectory, target_of(runtime, r.id)[1], out / f"{r.id}.mp4")
            _log(f"  video: {path}")
    if json_out:
        print(json.dumps(doc))
    else:
        console.print(results_table(f"{cfg.name} · {name}", results))
    _exit(doc["success_rate"], fail_under)


@app.command()
@user_errors
def compare(
    scene: SceneArg,
    behavior: Annotated[list[Path], typer.Option("--behavior", "-b", help="behaviours to compare")],
    speeds: Annotated[str | None, typer.Option(help="desired speeds v_d, e.g. 2,4")] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="directory for compare.json, paths.png, speed.png (arm.png for planar arms)"),
    ] = None,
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
    from fabricctl.experiments.compare import run_comparison
    from fabricctl.report.run_figures import compare_figures
    from fabricctl.report.tables import compare_table, console

    cfg, _, runtime = _runtime(scene)
    vs = [float(v) for v in speeds.split(",")] if speeds else None
    try:
        subsets = [[int(k) for k in ls.split(",")] for ls in layer_sets] if layer_sets else [None]
    except ValueError:
        raise ValueError(f"--layer-sets takes layer numbers like 1,2, not {layer_sets}") from None
    total = len(behavior) * len(subsets) * len(vs or [None]) * len(problem or runtime.problems())
    with _progress(f"compare · {cfg.name}", total) as progress:
        comparison = run_comparison(runtime, scene, behavior, vs, set_ or [], problem, subsets,
                                    lambda r: progress.update(r.summary()))
    doc = comparison.document()
    if out:
        out.mkdir(parents=True, exist_ok=True)
        (out / "compare.json").write_text(json.dumps(doc, indent=2))
        compare_figures(out, runtime, comparison)
    if json_out:
        print(json.dumps(doc))
    else:
        console.print(compare_table(doc))


@app.command()
@user_errors
def consistency(
    scene: SceneArg,
    speeds: Annotated[str, typer.Option(help="desired execution speeds v_d")] = "0.5,0.75,1.0,1.5,2.0",
    targets: Annotated[str | None, typer.Option(help="cubbies or problem ids; the scene's default")] = None,
    behavior: Annotated[list[Path] | None, typer.Option("--behavior", "-b", help="behaviours to compare")] = None,
    workers: Annotated[int, typer.Option(help="worker processes")] = 1,
    out: Annotated[
        Path | None, typer.Option("--out", help="directory for consistency.json, paths_speeds.png, speeds.png")
    ] = None,
    json_out: JsonOpt = False,
    set_: SetOpt = None,
) -> None:
    """Path consistency across execution speeds (Table I): the average arc-length integral in configuration
    space of each speed's path against each other speed's path, over the targets, for each behaviour."""
    from fabricctl.experiments.consistency import consistency_document, consistency_problems, run_study
    from fabricctl.experiments.runs import default_behavior_path
    from fabricctl.report.run_figures import consistency_figures
    from fabricctl.report.tables import consistency_tables, console

    cfg, _, runtime = _runtime(scene)
    paths = behavior or [default_behavior_path(cfg, scene)]
    vs = [float(v) for v in speeds.split(",")]
    tg = targets.split(",") if targets else None
    total = len(paths) * len(vs) * len(consistency_problems(runtime, tg))
    with _progress(f"consistency · {cfg.name}", total) as progress:
        studies = [run_study(scene, bpath, vs, tg, set_ or [], workers, lambda r: progress.update(r.summary()),
                             runtime) for bpath in paths]  # fmt: skip
    doc = consistency_document(str(scene), studies)
    if out:
        out.mkdir(parents=True, exist_ok=True)
        (out / "consistency.json").write_text(json.dumps(doc, indent=2))
        consistency_figures(out, runtime, studies)
    if json_out:
        print(json.dumps(doc))
    else:
        for table in consistency_tables(doc):
            console.print(table)


@app.command()
@user_errors
def sweep(
    scene: SceneArg,
    split: Annotated[str, typer.Option("--split", help="a split of the scene's `splits:` (e.g. validation)")],
    behavior: BehaviorOpt = None,
    layers: Annotated[str | None, typer.Option("--layers", help="behaviour layers to keep, e.g. 1,2")] = None,
    set_: SetOpt = None,
    workers: WorkersOpt = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="results directory (default runs/<scene>-<split>-<behaviour>)")
    ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="skip problems already in DIR/results.jsonl")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="discard the results already in DIR")] = False,
    json_out: JsonOpt = False,
    backend: BackendOpt = "process",
    address: AddressOpt = None,
    fail_under: FailUnderOpt = None,
) -> None:
    """Run every problem of a split in parallel: a progress bar, each result appended to DIR/results.jsonl as it
    ends, a summary (success rate, failures by reason, slowest problems) and DIR/success_matrix.png. Ctrl-C keeps
    the finished results; --resume continues."""
    from fabricctl.config.load import input_files
    from fabricctl.experiments.runs import default_behavior_path
    from fabricctl.experiments.splits import resolve_split
    from fabricctl.experiments.sweep import (
        SweepJob,
        effective_config,
        interrupt_once,
        make_backend,
        run_sweep,
        sweep_document,
    )
    from fabricctl.report.sweep_report import summary_tables
    from fabricctl.report.tables import console

    if resume and overwrite:
        raise ValueError("--resume and --overwrite exclude each other")
    checked = _checked(scene)  # the scene builds; its cubbies, in order
    cfg, src, runtime = checked.config, checked.source, checked.runtime
    bpath = behavior or default_behavior_path(cfg, scene)
    try:
        keep = [int(k) for k in layers.split(",")] if layers else None
    except ValueError:
        raise ValueError(f"--layers takes layer numbers like 1,2,3, not {layers!r}") from None
    b = _behavior(checked, bpath, set_, keep)
    base_dir = scene.resolve().parent
    problems = resolve_split(cfg, split, list(runtime.cubbies), src, str(scene))
    runner = make_backend(backend, workers, address)
    out = out or Path("runs") / f"{scene.stem}-{split}-{bpath.stem}"
    job = SweepJob(cfg, str(base_dir), b.config)
    effective = effective_config(
        scene_path=scene, scene=cfg, behavior_path=bpath, behavior=b.config, sets=set_ or [], layers=keep,
        split=split, problems=problems, inputs=input_files(checked.scene, b),
    )  # fmt: skip
    numbers = keep or range(1, len(b.config.layers) + 1)
    names = ", ".join(layer.name for layer in b.config.layers)
    title = f"{cfg.name} · {split} · {b.config.name or bpath.stem} · layers {','.join(map(str, numbers))} ({names})"
    with interrupt_once(ending=True):  # a second Ctrl-C does not stop results.json and the summary being written
        progress = _progress(title, len(problems))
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
            from fabricctl.report.heatmap import success_matrix_figure  # matplotlib: only for a matrix

            success_matrix_figure(outcome.records, list(runtime.cubbies), out / "success_matrix.png", title)
        _log(f"results: {out}/results.jsonl, results.json" + (", success_matrix.png" if matrix else ""))
        if json_out:
            print(json.dumps(doc))
        else:
            for table in summary_tables(doc, title):
                console.print(table)
        if outcome.interrupted:
            done = f"{len(outcome.records)} of {len(problems)} done"
            _log(f"interrupted: {done}; the same command with --resume continues")
            raise typer.Exit(130)
        _exit(doc["success_rate"], fail_under)


@app.command()
@user_errors
def tune(
    scene: SceneArg,
    split: Annotated[str, typer.Option("--split", help="split(s) to tune on, e.g. train or train,perturbed")],
    behavior: BehaviorOpt = None,
    param: Annotated[
        list[str] | None,
        typer.Option("--param", help="KEYPATH=LOW:HIGH[:log] (key paths as for --set); the behaviour's `tune:` block "
                     "if omitted"),
    ] = None,
    trials: Annotated[int, typer.Option("--trials", min=1, help="complete trials the study should hold")] = 30,
    workers: WorkersOpt = None,
    backend: BackendOpt = "process",
    address: AddressOpt = None,
    storage: Annotated[
        str | None, typer.Option("--storage", help="Optuna storage URL (default sqlite:///DIR/study.db)")
    ] = None,
    study: Annotated[str | None, typer.Option("--study", help="study name [<scene>-<behaviour>-<split>]")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="directory for the study, tune.json, tune.png")] = None,
    holdout: Annotated[
        str | None, typer.Option("--holdout", help="splits swept with the tuned overlay afterwards: validation,test")
    ] = None,
    weigh: Annotated[
        str, typer.Option("--weigh", help="weights in J: problems (each alike) or splits (each tuning split alike)")
    ] = "problems",
    sampler: Annotated[str, typer.Option("--sampler", help="tpe or cmaes")] = "tpe",
    seed: Annotated[int, typer.Option("--seed", help="the sampler's seed")] = 0,
    overlay: Annotated[
        Path | None, typer.Option("--overlay", help="the tuned overlay's path [DIR/<behaviour>_tuned.yaml]")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue the study (after Ctrl-C or a crash, or to join it)")
    ] = False,
    json_out: JsonOpt = False,
) -> None:
    """Tune a behaviour's constants on a split with Optuna: J = weighted outcome (a divergence or a rated-limit
    failure counts below a stall), ties broken by time to target and clearance. Writes the best constants as an
    `extends:` overlay; --holdout splits are swept with it afterwards, never during the search."""
    from fabricctl.experiments.tune import run_tune
    from fabricctl.report.progress import TrialProgress
    from fabricctl.report.tables import console
    from fabricctl.report.tune_report import best_trials_table, holdout_table, study_figure

    doc = run_tune(
        scene, behavior, split, param or [], trials, out=out, backend=backend, workers=workers, address=address,
        storage=storage, study_name=study, holdout=holdout, weigh=weigh, sampler=sampler, seed=seed,
        resume=resume, overlay=overlay, progress=TrialProgress, figure=study_figure, runtime=_runtime(scene)[2],
    )  # fmt: skip
    if json_out:
        print(json.dumps(doc))
    elif doc["best"] is not None:
        console.print(best_trials_table(doc))
        if doc["holdout"]:
            console.print(holdout_table(doc))
    if doc["overlay"]:
        _log(f"overlay: {doc['overlay']} (chosen on {doc['split']} only)")
    if doc["interrupted"]:
        _log(f"interrupted: {doc['complete_trials']} of {trials} trials complete; the same command with --resume "
             "continues")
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
    from fabricctl.experiments.checks import validate_file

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


@app.command("terms")
@user_errors
def terms_cmd(
    name: Annotated[str | None, typer.Argument(help="one term type or execution law; all if omitted")] = None,
) -> None:
    """Every term type and execution law with each parameter: type, range, default, unit and description."""
    from fabricctl.report.tables import console
    from fabricctl.report.terms_table import terms_tables

    for table in terms_tables(name):
        console.print(table)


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


# ------------------------------------------------------------------- import (issue 14)

import_app = typer.Typer(help="Convert external benchmark problems into a scene file.", no_args_is_help=True)
app.add_typer(import_app, name="import")


@import_app.command("robometrics")
@user_errors
def import_robometrics_cmd(
    file: Annotated[Path, typer.Argument(help="robometrics problem file (YAML: sets of problems)")],
    set_name: Annotated[
        str, typer.Option("--set", help="the problem set to import; several joined by commas, or all")
    ],
    out: Annotated[Path, typer.Option("--out", help="scene file to write")],
    limit: Annotated[int | None, typer.Option("--limit", min=1, help="only N problems")] = None,
    skip: Annotated[int, typer.Option("--skip", min=0, help="start after the first N problems of the set")] = 0,
    behavior: Annotated[
        Path | None, typer.Option("--behavior", "-b", help="default behaviour [behaviors/franka/generic.yaml]")
    ] = None,
    robot: Annotated[
        Path | None, typer.Option("--robot", help="robot file of the Panda [behaviors/robots/panda.yaml]")
    ] = None,
    orientation_tolerance: Annotated[
        float | None,
        typer.Option(
            "--orientation-tolerance",
            min=0.01,
            max=180.0,
            help="also require the hand within this many degrees of the goal orientation (15: MπNets' rule)",
        ),
    ] = None,
) -> None:
    """Robometrics sets as one scene: per-problem obstacles, pose goals of panda_hand, robometrics' success rule
    (hand within 1 cm, no collision, no joint limit crossed) and a split named after each set."""
    from fabricctl.experiments.robometrics import convert, write_scene

    shipped = Path(__file__).resolve().parents[1] / "behaviors"
    behavior = behavior or shipped / "franka/generic.yaml"
    robot = robot or shipped / "robots/panda.yaml"
    scene = convert(file, set_name, limit, out, robot, behavior, skip)
    if orientation_tolerance is not None:
        scene["success"]["orientation_tolerance_deg"] = orientation_tolerance
    write_scene(scene, out, file, set_name)
    splits = ", ".join(map(repr, scene["splits"]))
    _log(f"{out}: {len(scene['problems'])} problems, {len(scene['obstacles'])} obstacles, splits {splits}")


import_robometrics_cmd.__wrapped__.preflight = False


def main() -> None:  # pragma: no cover
    app()
