"""Tuning a behaviour's constants on a split with Optuna (``fabricctl tune``); hold-out splits only afterwards.

Parameters
    ``KEYPATH=LOW:HIGH[:log]``: a ``--set`` key path made of mapping keys (``overrides.goal.k``,
    ``execution.brake_horizon``), so that the best values can be written as an ``extends:`` overlay. A behaviour may
    declare them in its ``tune: {params: {KEYPATH: {low, high, log}}}`` block; ``--param`` options replace the block.

Objective (maximised) over the ``n`` problems of the tuning splits, each judged by MuJoCo::

    J = Σᵢ wᵢ sᵢ + w_min (1 − T̄/D + min(c̄/c₀, 1)) / 4

``sᵢ = 1`` for a success, ``0`` for an ordinary failure (a stall, a contact), ``−1`` for a fragile one (a
divergence, or a run over a rated limit: ``sweep.fragile``), so a behaviour that stalls once beats one that blows
up once; weights ``wᵢ = 1/n`` (``weigh="problems"``), or ``1/(k nₛ)`` for a problem of split ``s`` of ``k``
(``weigh="splits"``: each tuning split, e.g. each family of worlds, counts alike, however many problems it has).
``T̄`` the mean time to target of the successful problems (s), ``D`` the scene's ``duration``, ``c̄`` their mean
minimum clearance (m), ``c₀ = 0.1 m``; the last term only where some problem succeeds. It lies in
``[0, w_min/2]``, below any one problem's weight: ``J`` orders trials by weighted outcome, then, among equal
outcomes, by shorter time and larger clearance.

Study
    Trials run one after another; a trial's problems run in parallel on a kept sweep backend (``process`` or
    ``ray``, the workers keep their built scene between trials). The study lives in an Optuna storage (SQLite under
    ``DIR`` by default; any storage URL shares one study between machines under the same ``--study``). A trial cut
    by Ctrl-C is marked failed and its parameters queued again; one left running by a killed process of this host
    is found on ``--resume`` and queued again too.

Honesty
    Hold-out splits are resolved (checked) before the search and run only after it, with the written overlay, in
    ``DIR/holdout/<split>/``; nothing about them reaches the study. A hold-out family must draw other worlds than
    every tuning family: another seed and at least one of its world ranges (cubby size, shelf distance and height,
    base offsets, layouts) disjoint from the tuning family's; else it is refused (:func:`check_holdouts`). A
    hold-out sharing problems with the tuning splits is named with their number in ``tune.json`` and the report.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import socket
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml

from fabricctl._version import __version__
from fabricctl.config.errors import ConfigError, Issue, KeyPath, KeyPathSyntaxError, as_keypath, format_keypath
from fabricctl.config.load import LoadedBehavior, check_scene, input_files, load_behavior
from fabricctl.experiments.runs import default_behavior_path
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import SplitProblem, resolve_split
from fabricctl.experiments.sweep import (
    COMPARED_KEYS,
    Record,
    SweepJob,
    config_differences,
    effective_config,
    fragile,
    interrupt_once,
    make_backend,
    run_sweep,
    sweep_document,
    sweep_lock,
)

CLEARANCE_SCALE = 0.1
"""c₀ (m): a mean clearance beyond it earns no more."""


# --------------------------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class Param:
    """One tuned constant: its key path and range, and where it was given (for errors)."""

    keypath: KeyPath
    low: float
    high: float
    log: bool = False
    origin: Issue | None = field(default=None, compare=False)

    @property
    def name(self) -> str:
        return format_keypath(self.keypath)

    def spec(self) -> str:
        return f"{self.name}={self.low:g}:{self.high:g}" + (":log" if self.log else "")


def _fail(where: Issue, message: str, hint: str | None) -> ConfigError:
    return ConfigError(Issue(where.path, where.line, where.col, where.keypath, message, hint))


def _check_range(kp: KeyPath, low: float, high: float, log: bool, where: Issue) -> None:
    if not low < high:
        raise _fail(where, f"LOW {low:g} is not below HIGH {high:g}", f"write LOW:HIGH, e.g. {format_keypath(kp)}=5:60")
    if log and low <= 0:
        raise _fail(where, f"a log range needs LOW > 0, got {low:g}", "drop :log or give a positive LOW")
    if any(isinstance(k, int) and not isinstance(k, bool) for k in kp):
        raise _fail(
            where,
            "a list item cannot be written in an overlay",
            "name the term instead: overrides.TERM.PARAM (or execution.PARAM)",
        )


def parse_param(text: str, n: int = 1) -> Param:
    """``overrides.goal.k=5:60:log`` (the ``n``-th ``--param``) -> :class:`Param`; errors at ``--param:N``."""
    where = Issue("--param", n, 1, "", "", None)
    key, eq, rng = text.partition("=")
    hint = "e.g. --param overrides.goal.k=5:60:log"
    if not eq or not key.strip():
        raise _fail(where, f"expected KEYPATH=LOW:HIGH[:log], got {text!r}", hint)
    try:
        kp = as_keypath(key.strip())
    except KeyPathSyntaxError as exc:
        raise _fail(where, f"bad key path {key.strip()!r}: {exc}", "dots for keys, e.g. overrides.goal.k") from None
    where = Issue("--param", n, 1, format_keypath(kp), "", None)
    parts = rng.split(":")
    log = len(parts) == 3 and parts[2].strip() == "log"
    if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
        raise _fail(where, f"expected LOW:HIGH or LOW:HIGH:log, got {rng!r}", hint)
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise _fail(where, f"LOW and HIGH must be numbers, got {rng!r}", hint) from None
    _check_range(kp, low, high, log, where)
    return Param(kp, low, high, log, where)


def block_params(loaded: LoadedBehavior) -> list[Param]:
    """The behaviour's ``tune.params`` block, each positioned in the file that writes it."""
    tune = loaded.config.tune
    if tune is None:
        return []
    out = []
    for key, r in tune.params.items():
        path, line, col = loaded.source.locate(("tune", "params", key), where="key")
        where = Issue(path, line, col, f"tune.params.{key}", "", None)
        try:
            kp = as_keypath(key)
        except KeyPathSyntaxError as exc:
            raise _fail(where, f"bad key path: {exc}", "dots for keys, e.g. overrides.goal.k") from None
        _check_range(kp, r.low, r.high, r.log, where)
        out.append(Param(kp, r.low, r.high, r.log, where))
    return out


def check_params(behavior: Path, params: Sequence[Param]) -> None:
    """Each key path takes both ends of its range (the loader validates term names, parameter names and physical
    ranges); a failure is reported at the parameter, with the loader's message and hint."""
    if not params:
        raise ConfigError.simple(
            "--param", "nothing to tune", f"give --param KEYPATH=LOW:HIGH[:log] or a `tune: {{params: ...}}` block "
            f"in {behavior}",
        )
    seen: set[KeyPath] = set()
    for p in params:
        if p.keypath in seen:
            raise _fail(p.origin, "given twice", "give each key path once")
        seen.add(p.keypath)
        for v in (p.low, p.high):
            try:
                load_behavior(behavior, [(p.keypath, v)])
            except ConfigError as err:
                first = err.issues[0]
                at = "" if first.keypath in ("", p.name) else f" (at {first.keypath})"
                raise _fail(p.origin, f"{first.message}{at}", first.hint) from None


def assign(params: Sequence[Param], values: dict[str, float]) -> list[tuple[KeyPath, float]]:
    return [(p.keypath, float(values[p.name])) for p in params]


# --------------------------------------------------------------------------------------------- the objective


def score(
    records: Sequence[Record],
    problems: Sequence[SplitProblem],
    duration: float,
    weights: dict[str, float] | None = None,
    groups: dict[str, str] | None = None,
) -> dict[str, Any]:
    """``J`` (module docstring) and what it is made of, ``weights`` by problem id (``1/n`` each if omitted);
    ``by_split``: successes, fragile failures and problems per tuning split (``groups``: problem id → split);
    ``digest``: SHA-1 over the problems' trajectory digests in split order (equal digests, bit-equal runs)."""
    by_id = {r["id"]: r for r in records}
    recs = [by_id[p.id] for p in problems]
    n = len(recs)
    w = [weights[p.id] for p in problems] if weights else [1.0 / n] * n
    ok = [r for r in recs if r["success"]]
    mean_t = sum(r["duration_s"] for r in ok) / len(ok) if ok else None
    mean_c = sum(max(0.0, r.get("min_clearance") or 0.0) for r in ok) / len(ok) if ok else None
    outcome = [1 if r["success"] else -1 if fragile(r["reason"]) else 0 for r in recs]
    j = sum(wi * si for wi, si in zip(w, outcome, strict=True))
    if ok:
        j += min(w) * (1.0 - min(mean_t / duration, 1.0) + min(mean_c / CLEARANCE_SCALE, 1.0)) / 4
    h = hashlib.sha1()
    for r in recs:
        h.update(f"{r['id']}:{r.get('trajectory_sha1')};".encode())
    return {
        "objective": j,
        "successes": len(ok),
        "fragile": outcome.count(-1),
        "n": n,
        "by_split": _by_split(recs, outcome, groups or {}),
        "mean_time_s": mean_t,
        "mean_clearance_m": mean_c,
        "failures": [f"{r['id']}: {r['reason']}" for r in recs if not r["success"]][:20],
        "digest": h.hexdigest(),
    }


def _by_split(recs: Sequence[Record], outcome: Sequence[int], groups: dict[str, str]) -> dict[str, list[int]]:
    """``{split: [successes, fragile failures, problems]}`` from each problem's outcome (1, 0, −1)."""
    out: dict[str, list[int]] = {}
    for r, s in zip(recs, outcome, strict=True):
        row = out.setdefault(groups.get(r["id"], "-"), [0, 0, 0])
        row[0] += s == 1
        row[1] += s == -1
        row[2] += 1
    return out


@dataclass
class Evaluator:
    """Runs one behaviour (the input with a trial's values) on the tuning problems through a kept backend."""

    scene: Any
    base_dir: str
    behavior: Path
    problems: list[SplitProblem]
    backend: Any
    on_problem: Callable[[Record], None] | None = None
    runs: int = 0
    weights: dict[str, float] | None = None
    groups: dict[str, str] | None = None

    def behavior_for(self, params: Sequence[Param], values: dict[str, float]) -> LoadedBehavior:
        return load_behavior(self.behavior, assign(params, values))

    def __call__(self, config, problems: Sequence[SplitProblem] | None = None) -> dict[str, Any]:
        problems = list(problems or self.problems)
        records: list[Record] = []

        def got(rec: Record) -> None:
            records.append(rec)
            self.runs += 1
            if self.on_problem is not None:
                self.on_problem(rec)

        self.backend.run(SweepJob(self.scene, self.base_dir, config), problems, got)
        return score(records, problems, self.scene.duration, self.weights, self.groups)


# --------------------------------------------------------------------------------------------- the study


def storage_url(out: Path, storage: str | None) -> str:
    return storage or f"sqlite:///{(Path(out) / 'study.db').resolve()}"


def make_sampler(name: str, seed: int):
    import optuna

    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=8, multivariate=True)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    raise ValueError(f"unknown sampler {name!r}; choose tpe or cmaes")


def distributions(params: Sequence[Param]) -> dict:
    from optuna.distributions import FloatDistribution

    return {p.name: FloatDistribution(p.low, p.high, log=p.log) for p in params}


def fingerprint(doc: dict) -> str:
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def open_study(url: str, name: str, sampler, definition: dict, resume: bool):
    """The study ``name`` at ``url``: created (with ``definition`` — what its trials depend on — as a user attribute),
    or, with ``resume``, loaded and checked against ``definition``."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(storage=url, study_name=name, direction="maximize", sampler=sampler,
                                load_if_exists=True)  # fmt: skip
    old = study.user_attrs.get("definition")
    if old is None:
        if study.trials and not resume:
            raise ValueError(f"study {name!r} at {url} has trials; --resume to continue it or choose another --study")
        study.set_user_attr("definition", definition)
        study.set_user_attr("created", _now())
        return study, False
    if not resume:
        done = sum(t.state.name == "COMPLETE" for t in study.trials)
        raise ValueError(
            f"study {name!r} at {url} already exists ({done} complete trials); --resume to continue it, "
            "or choose another --study or --out"
        )
    diffs = config_differences(old, definition)
    if diffs:
        raise ValueError(
            f"cannot resume study {name!r}: it was made with a different configuration:\n  " + "\n  ".join(diffs)
            + "\nrun with the same scene, behaviour, files, split and parameters, or choose another --study"
        )
    return study, True


def requeue_stale(study, local: bool) -> int:
    """Trials left RUNNING by a killed process: failed, and their parameters queued again. A trial's owner is
    ``host:pid``; it is stale if that process of this host is gone, or — in a ``local`` study (its storage under the
    locked ``DIR``) — if it has no owner yet (killed inside ``ask``: nothing was evaluated, nothing to queue)."""
    from optuna.trial import TrialState

    host = socket.gethostname()
    n = 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        h, _, pid = t.user_attrs.get("owner", "").rpartition(":")
        ours = h == host and pid.isdigit() and not _alive(int(pid))
        if ours or (local and "owner" not in t.user_attrs):
            study.tell(t.number, state=TrialState.FAIL)
            if ours:
                study.enqueue_trial(t.params, user_attrs={"requeued_from": t.number})
            n += 1
    return n


@contextmanager
def _signals_held():
    """SIGINT and SIGTERM wait (blocked) until the block ends; then they are delivered."""
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def complete_trials(study) -> list:
    from optuna.trial import TrialState

    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


@dataclass
class SearchOutcome:
    interrupted: bool
    ran_trials: int
    wall_s: float


def search(
    study,
    params: Sequence[Param],
    evaluate: Evaluator,
    trials: int,
    on_trial: Callable[[Any], None] | None = None,
    start_values: dict[str, float] | None = None,
) -> SearchOutcome:
    """Ask, evaluate and tell until the study holds ``trials`` complete trials (all machines together). The first
    trial of a new study is ``start_values`` (the input behaviour's own constants) when they lie in the ranges. A
    Ctrl-C inside a trial fails it and queues its parameters again; the caller's :func:`interrupt_once` decides
    what a second one does."""
    from optuna.trial import TrialState

    dists = distributions(params)
    if start_values is not None and not study.trials:
        study.enqueue_trial(start_values, user_attrs={"start": True})
    owner = f"{socket.gethostname()}:{os.getpid()}"
    ran, t0 = 0, time.perf_counter()
    trial = None
    try:
        while len(complete_trials(study)) < trials:
            with _signals_held():  # a Ctrl-C lands after the bookkeeping, with `trial` known
                trial = study.ask(dists)
                trial.set_user_attr("owner", owner)
            values = {p.name: trial.params[p.name] for p in params}
            res = evaluate(evaluate.behavior_for(params, values).config)
            with _signals_held():
                for k, v in res.items():
                    if k != "objective":
                        trial.set_user_attr(k, v)
                frozen = study.tell(trial, res["objective"])
                trial = None
            ran += 1
            if on_trial is not None:
                on_trial(frozen)
    except KeyboardInterrupt:
        if trial is not None:
            study.tell(trial, state=TrialState.FAIL)
            study.enqueue_trial(dict(trial.params), user_attrs={"requeued_from": trial.number})
        return SearchOutcome(True, ran, time.perf_counter() - t0)
    except BaseException:  # not left running: failed, and the error goes on
        if trial is not None:
            study.tell(trial, state=TrialState.FAIL)
        raise
    return SearchOutcome(False, ran, time.perf_counter() - t0)


def start_values(loaded: LoadedBehavior, params: Sequence[Param]) -> dict[str, float] | None:
    """The input behaviour's value of each key path (as loaded: overrides folded into the terms), if every one is
    a number inside its range; else ``None``."""
    cfg = loaded.config
    out = {}
    for p in params:
        v = _value_at(cfg, p.keypath)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not p.low <= v <= p.high:
            return None
        out[p.name] = float(v)
    return out


def _value_at(cfg, kp: KeyPath) -> Any:
    if kp[0] == "overrides" and len(kp) == 3:
        for _, t in _all_terms(cfg):
            if t.name == kp[1]:
                return t.params.get(kp[2])
        return None
    cur: Any = cfg.model_dump()
    for k in kp:
        if not isinstance(cur, dict) or k not in cur:
            return None
        cur = cur[k]
    return cur


def _all_terms(cfg):
    for layer in cfg.layers:
        for t in getattr(layer, "terms", []):
            yield layer, t
    if cfg.objective is not None:
        yield None, cfg.objective


# --------------------------------------------------------------------------------------------- the overlay


def overlay_text(
    behavior: Path, overlay: Path, params: Sequence[Param], values: dict[str, float], meta: dict[str, Any]
) -> str:
    """A behaviour file that ``extends:`` the input (relative to the overlay's directory when they share a directory
    below the root) and sets only the tuned key paths (an ``execution`` block also names the input's ``law``, which
    the schema needs), with the input's schema modeline and how the values were chosen in its header comment."""
    here = Path(overlay).resolve().parent
    doc: dict[str, Any] = {"name": meta["name"], "extends": _path_from(here, Path(behavior))}
    for p in params:
        cur = doc
        for k in p.keypath[:-1]:
            cur = cur.setdefault(k, {"law": meta["law"]} if (cur is doc and k == "execution") else {})
        cur[p.keypath[-1]] = float(values[p.name])
    head = [
        f"Tuned by `fabricctl tune` on {meta['date']}: study {meta['study']!r} ({meta['storage']}), sampler "
        f"{meta['sampler']}, best of {meta['trials']} complete trials (trial {meta['trial']}).",
        f"Chosen on split {meta['split']!r} of {meta['scene']} ({meta['n']} problems) only; objective "
        f"J = {meta['objective']:.6f}: {meta['successes']}/{meta['n']} succeeded.",
        "J = S + (1 - T/D + min(c/0.1 m, 1)) / (4n): success rate S, mean time to target T of the successes, scene "
        "duration D, their mean minimum clearance c.",
        f"Hold-out splits ({meta['holdout'] or 'none'}) were never evaluated during the search.",
    ]
    first = Path(behavior).read_text(encoding="utf-8").partition("\n")[0]
    m = re.fullmatch(r"# yaml-language-server: \$schema=(\S+)", first)
    modeline = f"# yaml-language-server: $schema={_path_from(here, Path(behavior).parent / m.group(1))}\n" if m else ""
    return modeline + "".join(f"# {line}\n" for line in head) + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


def _path_from(here: Path, target: Path) -> str:
    """``target`` relative to directory ``here`` when they share a directory below the root (a repository), else
    absolute."""
    target = target.resolve()
    near = os.path.commonpath([target, here]) != os.path.sep
    return Path(os.path.relpath(target, here)).as_posix() if near else target.as_posix()


def trial_row(t) -> dict[str, Any]:
    a = t.user_attrs
    return {
        "trial": t.number,
        "objective": t.value,
        "successes": a.get("successes"),
        "fragile": a.get("fragile"),
        "by_split": a.get("by_split"),
        "n": a.get("n"),
        "mean_time_s": a.get("mean_time_s"),
        "mean_clearance_m": a.get("mean_clearance_m"),
        "params": dict(t.params),
        "failures": a.get("failures", []),
        "digest": a.get("digest"),
        "start": bool(a.get("start")),
    }


# --------------------------------------------------------------------------------------------- the command


def _split_names(text: str | Sequence[str] | None) -> list[str]:
    if text is None:
        return []
    items = text.split(",") if isinstance(text, str) else list(text)
    return [x.strip() for x in items if x.strip()]


_WORLD_RANGES = ("size", "distance", "height", "dx", "dy", "dtheta")


def check_holdouts(cfg, splits: Sequence[str], held: Sequence[str]) -> None:
    """Refuse a hold-out family that draws the worlds of a tuning family: the same seed, or every world range
    (``_WORLD_RANGES``, and the layouts) overlapping that family's (module docstring)."""
    family = {name: sp.family for name, sp in (cfg.splits or {}).items() if sp.family is not None}
    for h in held:
        for t in splits:
            fh, ft = family.get(h), family.get(t)
            if fh is None or ft is None:
                continue
            if fh.seed == ft.seed:
                raise ValueError(
                    f"--holdout {h}: family seed {fh.seed} is the seed of the tuning family {t!r}, so it draws the "
                    f"same worlds; give the hold-out family another seed and other ranges"
                )
            apart = [k for k in _WORLD_RANGES if getattr(fh, k)[1] < getattr(ft, k)[0] or getattr(ft, k)[1] <
                     getattr(fh, k)[0]]  # fmt: skip
            if not set(_layouts(cfg, fh)) & set(_layouts(cfg, ft)):
                apart.append("layouts")
            if not apart:
                ranges = ", ".join(f"{k} {list(getattr(fh, k))} vs {list(getattr(ft, k))}" for k in _WORLD_RANGES)
                raise ValueError(
                    f"--holdout {h}: every world range of the family overlaps the tuning family {t!r}'s ({ranges}); "
                    f"a hold-out must be other worlds: draw at least one range apart (e.g. size, or dtheta)"
                )


def _layouts(cfg, family) -> list[tuple[int, int]]:
    """The (rows, cols) a family draws its first cubby set with (the scene's own without ``layouts``)."""
    if family.layouts:
        return [tuple(lay) for lay in family.layouts]
    first = cfg.cubbies.sets[0] if cfg.cubbies is not None else None
    return [(first.rows, first.cols)] if first is not None else []


def run_tune(
    scene: Path,
    behavior: Path | None,
    split: str,
    param_texts: Sequence[str],
    trials: int,
    *,
    out: Path | None = None,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    storage: str | None = None,
    study_name: str | None = None,
    holdout: str | Sequence[str] | None = None,
    weigh: str = "problems",
    sampler: str = "tpe",
    seed: int = 0,
    resume: bool = False,
    overlay: Path | None = None,
    progress: Callable[[str, int, int], Any] | None = None,
    backend_obj: Any = None,
    figure: Callable[..., Path] | None = None,
    runtime: SceneRuntime | None = None,
) -> dict[str, Any]:
    """The whole command: check everything, search, write the overlay, sweep the hold-outs; returns ``tune.json``.

    ``split`` may name several splits (``train,perturbed``: their problems together; ``weigh="splits"`` gives each
    the same weight in ``J``). ``backend_obj`` replaces the
    backend made from ``backend``/``workers``/``address`` (kept open by the caller). ``figure`` draws the study
    (``report.tune_report.study_figure``: trials, importances, path, title) into ``DIR/tune.png``. ``runtime`` is
    the scene already built (by the preflight), else it is built here."""

    checked = check_scene(scene)
    cfg, src = checked.config, checked.source
    bpath = Path(behavior or default_behavior_path(cfg, scene))
    loaded = load_behavior(bpath)
    params = [parse_param(t, i) for i, t in enumerate(param_texts, start=1)] or block_params(loaded)
    check_params(bpath, params)
    if sampler not in ("tpe", "cmaes"):
        raise ValueError(f"--sampler {sampler!r}: choose tpe or cmaes")
    splits, held = _split_names(split), _split_names(holdout)
    if not splits:
        raise ValueError("--split: name the split to tune on, e.g. --split train")
    for h in held:
        if h in splits:
            raise ValueError(
                f"--holdout {h}: {h!r} is the split being tuned on; hold out others, e.g. --holdout validation,test"
            )
    if weigh not in ("problems", "splits"):
        raise ValueError(f"--weigh {weigh!r}: choose problems (each problem alike) or splits (each split alike)")
    check_holdouts(cfg, splits, held)
    base_dir = scene.resolve().parent
    cubbies = list((runtime or SceneRuntime.build(cfg, base_dir)).cubbies)
    problems: dict[str, SplitProblem] = {}
    split_of: dict[str, str] = {}
    for name in splits:
        for p in resolve_split(cfg, name, cubbies, src, str(scene)):
            if p.id not in problems:
                problems[p.id], split_of[p.id] = p, name
    problems = list(problems.values())
    weights = None
    if weigh == "splits":
        sizes = {name: sum(v == name for v in split_of.values()) for name in splits}
        used = [name for name in splits if sizes[name]]
        weights = {i: 1.0 / (len(used) * sizes[name]) for i, name in split_of.items()}
    held_problems = {h: resolve_split(cfg, h, cubbies, src, str(scene)) for h in held}  # checked now, run at the end
    split_label = ",".join(splits)
    out = Path(out or Path("runs") / f"tune-{scene.stem}-{split_label.replace(',', '+')}-{bpath.stem}")
    study_name = study_name or f"{scene.stem}-{bpath.stem}-{split_label}"
    overlay = Path(overlay or out / f"{bpath.stem}_tuned.yaml")
    out.mkdir(parents=True, exist_ok=True)
    url = storage_url(out, storage)

    eff = effective_config(scene_path=scene, scene=cfg, behavior_path=bpath, behavior=loaded.config, sets=[],
                           layers=None, split=split_label, problems=problems,
                           inputs=input_files(checked, loaded))  # fmt: skip
    definition = {k: eff[k] for k in COMPARED_KEYS if k != "inputs"}
    definition["inputs"] = sorted(eff["inputs"].values())  # contents, not paths: the same study on other machines
    definition["params"] = [p.spec() for p in params]
    definition["objective"] = (f"sum w_i s_i (s: 1 success, 0 failure, -1 fragile; w by {weigh}) "
                               f"+ w_min (1 - T/D + min(c/{CLEARANCE_SCALE}, 1)) / 4")  # fmt: skip
    definition["fabricctl"] = __version__

    t0 = time.perf_counter()
    runner = backend_obj or make_backend(backend, workers, address, keep=True)
    with sweep_lock(out), interrupt_once(ending=True):
        study, resumed = open_study(url, study_name, make_sampler(sampler, seed), definition, resume)
        requeued = requeue_stale(study, local=storage is None) if resumed else 0
        done = complete_trials(study)
        bar = progress(f"tune · {cfg.name} · {split_label}", trials, len(problems)) if progress else None
        evaluate = Evaluator(cfg, str(base_dir), bpath, problems, runner, bar.problem if bar else None,
                             weights=weights, groups=split_of)  # fmt: skip
        try:
            if bar:
                bar.start(done, max(0, trials - len(done)))
            try:
                found = search(study, params, evaluate, trials, bar.trial if bar else None,
                               start_values(loaded, params))  # fmt: skip
            finally:
                if bar:
                    bar.stop()
            doc = _document(study, url, study_name, scene, bpath, split_label, problems, params, sampler, seed,
                            found, evaluate.runs, requeued)  # fmt: skip
            if found.interrupted or not complete_trials(study):
                doc["wall_s"] = round(time.perf_counter() - t0, 1)
                (out / "tune.json").write_text(json.dumps(doc, indent=2) + "\n")
                return doc
            best = study.best_trial
            values = {p.name: best.params[p.name] for p in params}
            meta = {"name": f"{loaded.config.name or bpath.stem}_tuned", "date": _now(), "study": study_name,
                    "storage": storage or f"{out.as_posix()}/study.db", "sampler": f"{sampler} (seed {seed})",
                    "trials": doc["complete_trials"],
                    "trial": best.number, "split": split_label, "scene": scene.as_posix(), "n": len(problems),
                    "objective": best.value, "successes": best.user_attrs.get("successes"),
                    "holdout": ", ".join(held),
                    "law": getattr(loaded.config.execution, "law", None)}  # fmt: skip
            overlay.parent.mkdir(parents=True, exist_ok=True)
            overlay.write_text(overlay_text(bpath, overlay, params, values, meta))
            tuned = load_behavior(overlay)
            unnamed = {"name": None}
            if tuned.config.model_copy(update=unnamed) != evaluate.behavior_for(params, values).config.model_copy(
                update=unnamed
            ):  # pragma: no cover - a bug of the overlay writer
                raise RuntimeError(f"{overlay} does not load as the best trial's behaviour")
            doc["overlay"] = str(overlay)
            doc["holdout"] = []
            for h, hp in held_problems.items():
                hdir = out / "holdout" / h
                heff = effective_config(scene_path=scene, scene=cfg, behavior_path=overlay, behavior=tuned.config,
                                        sets=[], layers=None, split=h, problems=hp,
                                        inputs=input_files(checked, tuned))  # fmt: skip
                outcome = run_sweep(SweepJob(cfg, str(base_dir), tuned.config), hp, hdir, backend=runner,
                                    effective=heff, overwrite=True)  # fmt: skip
                hdoc = sweep_document(str(scene), str(overlay), h, outcome, runner.name, runner.used_workers)
                hdoc["held_out"] = True
                (hdir / "results.json").write_text(json.dumps(hdoc, indent=2) + "\n")
                ids = {p.id for p in problems}
                doc["holdout"].append({
                    "split": h, "held_out": True, "n": hdoc["n"], "n_total": hdoc["n_total"],
                    "successes": sum(bool(r["success"]) for r in hdoc["problems"]),
                    "success_rate": hdoc["success_rate"], "failures": hdoc["failures"],
                    "shared_with_tuning": sum(p.id in ids for p in hp), "wall_s": hdoc["wall_s"],
                    "results": str(hdir / "results.json"),
                })  # fmt: skip
                if outcome.interrupted:
                    doc["interrupted"] = True
                    break
        finally:
            if backend_obj is None:
                runner.close()
    doc["wall_s"] = round(time.perf_counter() - t0, 1)
    doc["figure"] = None
    if figure is not None:
        doc["figure"] = str(figure(complete_trials(study), importances(study), out / "tune.png",
                                   f"{study_name}: J on {split_label} ({len(problems)} problems)"))  # fmt: skip
    (out / "tune.json").write_text(json.dumps(doc, indent=2) + "\n")
    return doc


def importances(study) -> dict[str, float] | None:
    """Optuna's fANOVA importances, or ``None`` where they are undefined (too few trials, a constant J)."""
    import optuna

    trials = complete_trials(study)
    if len(trials) < 3 or len({t.value for t in trials}) < 2:
        return None
    try:
        return optuna.importance.get_param_importances(study)
    except (RuntimeError, ValueError, ZeroDivisionError):
        return None


def _document(study, url, name, scene, bpath, split, problems, params, sampler, seed, found, runs, requeued):
    trials = complete_trials(study)
    rows = sorted((trial_row(t) for t in trials), key=lambda r: -r["objective"])
    return {
        "study": name,
        "storage": url,
        "scene": str(scene),
        "behavior": str(bpath),
        "split": split,
        "n_problems": len(problems),
        "problems": [p.id for p in problems],
        "params": [{"keypath": p.name, "low": p.low, "high": p.high, "log": p.log} for p in params],
        "sampler": sampler,
        "seed": seed,
        "objective": f"J = S + (1 - T/D + min(c/{CLEARANCE_SCALE} m, 1)) / (4n)",
        "complete_trials": len(trials),
        "trials_this_run": found.ran_trials,
        "requeued": requeued,
        "problem_runs_this_run": runs,
        "problem_runs_study": sum(r["n"] or 0 for r in rows),
        "search_wall_s": round(found.wall_s, 1),
        "interrupted": found.interrupted,
        "best_trials": rows,
        "best": rows[0] if rows else None,
        "overlay": None,
        "holdout": [],
    }
