"""Checks of whole commands, on the application side: a scene built into its runtime, a behaviour against a
scene (every term compiled for each problem), ``--from``/``--to`` and ``--problem`` names, ``fabricctl validate``
and the preflight every command runs. ``config/`` reads and validates the files; these need a compiled fabric or a
built scene. Every problem is reported at its ``FILE:LINE:COL``, all at once, in one :class:`ConfigError`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fabricctl.compile import PointSystem, RobotSystem
from fabricctl.config.behavior import BehaviorConfig, LayerConfig, LayerFile, SpeedControlConfig, TermConfig
from fabricctl.config.errors import ConfigError, IssueCollector, KeyPath, unknown_name_hint
from fabricctl.config.load import (
    CheckedScene,
    LoadedBehavior,
    check_layer_terms,
    check_scene,
    detect_kind,
    flag_duplicates,
    load_behavior,
    load_robot_file,
    raise_all,
    real_path,
)
from fabricctl.config.scene import ProblemConfig, SceneConfig
from fabricctl.config.source import Source, file_problem, load_source, validate
from fabricctl.experiments.scene_runtime import SceneRuntime


def load_scene_runtime(path: str | Path, sets: Sequence[str] = ()) -> tuple[SceneConfig, Source, SceneRuntime]:
    """``(config, source, runtime)`` of :func:`build_scene`."""
    checked, runtime = build_scene(path, sets)
    return checked.config, checked.source, runtime


def build_scene(
    path: str | Path, sets: Sequence[str] = (), source: Source | None = None
) -> tuple[CheckedScene, SceneRuntime]:
    """:func:`~fabricctl.config.load.check_scene` (``source``: the file, if already read), then the scene built
    into its runtime (its robot loaded once) and the names that need it (cubbies) checked."""
    checked = check_scene(path, sets, source)
    cfg, src, base = checked.config, checked.source, checked.base_dir
    issues = IssueCollector()
    try:
        runtime = SceneRuntime.build(cfg, base, robot=checked.robot)
    except ConfigError:
        raise
    except (ValueError, KeyError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise ConfigError.at(src, ("system",), f"cannot build the scene: {msg}") from None
    if cfg.cubbies is not None:
        names = list(runtime.cubbies)
        for i, pair in enumerate(cfg.cubbies.default):
            for k, name in enumerate(pair):
                if name not in runtime.cubbies:
                    issues.at(
                        src,
                        ("cubbies", "default", i, k),
                        f"unknown cubby {name!r}",
                        unknown_name_hint(name, names, what="cubbies"),
                    )
        for i, p in enumerate(cfg.problems):
            if p.goal_cubby is not None and p.goal_cubby not in runtime.cubbies:
                issues.at(
                    src,
                    ("problems", i, "goal_cubby"),
                    f"unknown cubby {p.goal_cubby!r}",
                    unknown_name_hint(p.goal_cubby, names, what="cubbies"),
                )
    else:
        for i, p in enumerate(cfg.problems):
            if p.goal_cubby is not None:
                issues.at(
                    src,
                    ("problems", i, "goal_cubby"),
                    "the scene has no cubbies",
                    "remove goal_cubby or add `cubbies:`",
                )
    raise_all(issues)
    return checked, runtime




def check_cubby_names(runtime: SceneRuntime, src: Source, option: str, names: Sequence[str]) -> None:
    """``--from`` / ``--to`` cubby names against the scene's cubbies, reported at the scene's ``cubbies``."""
    issues = IssueCollector()
    cubbies = list(getattr(runtime, "cubbies", {}) or {})
    for name in names:
        if not cubbies:
            issues.at(src, (), f"{option} {name!r}: the scene has no cubbies", "--from/--to need a cubby scene")
        elif name not in cubbies:
            issues.at(
                src,
                ("cubbies", "sets"),
                f"unknown cubby {name!r} given to {option}",
                unknown_name_hint(name, cubbies, what="cubbies"),
                where="key",
            )
    raise_all(issues)



def _system_of(target: Any) -> tuple[Any, Any, Any]:
    """``(system, robot or None, runtime or None)`` of a SceneRuntime, Robot, RobotSystem or PointSystem."""
    if hasattr(target, "system") and hasattr(target, "config"):  # SceneRuntime
        system = target.system
        return system, getattr(system, "robot", None), target
    if isinstance(target, RobotSystem):
        return target, target.robot, None
    if isinstance(target, PointSystem):
        return target, None, None
    if hasattr(target, "frame_names") and hasattr(target, "model"):  # Robot
        return RobotSystem(target), target, None
    raise TypeError(f"check_against_scene: expected a SceneRuntime, Robot or system, got {type(target).__name__}")


def check_against_scene(loaded: LoadedBehavior, target: Any) -> None:
    """Check a loaded behaviour against a scene's system; raise a :class:`ConfigError` with every problem.

    ``target`` is a ``SceneRuntime`` (full check: frames, collision points, and every term compiled for
    each problem of the scene), or a ``Robot`` / ``RobotSystem`` / ``PointSystem`` (frames only).
    Each problem is reported where the offending parameter is written (the term's file, its
    ``overrides`` entry, or ``--set``).
    """
    _, robot, runtime = _system_of(target)
    issues = IssueCollector()
    flagged: set[str] = set()
    frames = list(robot.frame_names) if robot is not None else []
    spheres = [c.name for c in robot.moving_points] if robot is not None else []

    def bad_name(term: str, key: tuple, name: Any, known: list[str], what: str) -> None:
        src, kp = loaded.param_location(term, key[0])
        kp = (*kp, *key[1:])
        flagged.add(term)
        if robot is None:
            issues.at(
                src,
                kp,
                f"the scene's system is a point: it has no frame {name!r}",
                "omit it: the term acts on the point itself",
            )
        else:
            issues.at(
                src,
                kp,
                f"unknown {what} {name!r} of robot {robot.name!r}",
                unknown_name_hint(str(name), known, what=what + "s", limit=60),
            )

    for _, t in loaded.terms():
        frame = t.params.get("frame")
        if frame is not None and frame not in frames:
            bad_name(t.name, ("frame",), frame, frames, "frame")
        points = t.params.get("points")
        if isinstance(points, list):
            known, what = (spheres, "collision point") if t.type == "box_collision" else (frames, "frame")
            for k, name in enumerate(points):
                if name not in known:
                    bad_name(t.name, ("points", k), name, known, what)
    ex = loaded.config.execution
    if (
        isinstance(ex, SpeedControlConfig)
        and ex.frame is not None
        and ex.frame not in frames
        and loaded.source is not None
    ):
        if robot is None:
            issues.at(
                loaded.source,
                ("execution", "frame"),
                f"the scene's system is a point: it has no frame {ex.frame!r}",
                "omit it: the execution energy is the point's",
            )
        else:
            issues.at(
                loaded.source,
                ("execution", "frame"),
                f"unknown frame {ex.frame!r} of robot {robot.name!r}",
                unknown_name_hint(ex.frame, frames, what="frames", limit=60),
            )
    if runtime is not None:
        for problem in light_problems(runtime):
            for layer, t in loaded.terms():
                if t.name in flagged:
                    continue
                msg = _compile_term(runtime, problem, loaded.config, layer, t)
                if msg is not None:
                    flagged.add(t.name)
                    src, kp = _locate_message(loaded, t, msg)
                    where = f" (problem {problem.id})" if len(runtime.config.problems) > 1 else ""
                    issues.at(
                        src,
                        kp,
                        f"cannot build term {t.name!r} ({t.type}) for scene {runtime.config.name!r}{where}: {msg}",
                    )
    raise_all(issues)


def light_problems(runtime: Any) -> list[ProblemConfig]:
    """The scene's problems, cubby pairs without their (IK) start configurations: enough to compile."""
    cfg = runtime.config
    if cfg.problems or cfg.cubbies is None:
        return list(cfg.problems)
    out = []
    for a, b in cfg.cubbies.default:
        c = runtime.cubbies.get(b)
        if c is None:
            continue
        target = getattr(c, "target", c.center)
        out.append(ProblemConfig(id=f"{a}->{b}", start=[0.0] * runtime.system.nq, target=list(target), goal_cubby=b))
    return out


def _compile_term(
    runtime: Any, problem: ProblemConfig, behavior: BehaviorConfig, layer: str, t: TermConfig
) -> str | None:
    """Compile one term for one problem the way ``SceneRuntime.run_problem`` does; the error text or None.
    Obstacle indices out of range are the scene's error (reported there), not the term's: they are dropped."""
    if problem.obstacles is not None:
        names = runtime.obstacle_names[: len(runtime.config.obstacles)]
        keep = [o for o in problem.obstacles if (o in names if isinstance(o, str) else 0 <= o < len(names))]
        problem = problem.model_copy(update={"obstacles": keep})
    one = BehaviorConfig(fabric=behavior.fabric, layers=[LayerConfig(name=layer, terms=[t])])
    try:
        runtime.compile(one, problem, fast=False)
    except (ValueError, KeyError, IndexError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and not isinstance(exc, ValueError) and exc.args else str(exc)
        return str(msg)
    return None


def _locate_message(loaded: LoadedBehavior, t: TermConfig, msg: str) -> tuple[Source, KeyPath]:
    """The parameter an error message is about (named at its start, or whose value it names), else the term."""
    for key in t.params:
        if re.match(rf"{re.escape(key)}\b", msg):
            return loaded.param_location(t.name, key)
    for key, value in t.params.items():
        if isinstance(value, str) and repr(value) in msg:
            return loaded.param_location(t.name, key)
    src, kp = loaded.term_location(t.name)
    return src, (*kp, "type")


def validate_file(path: str | Path, *, sets: Sequence[str] = (), scene: str | Path | None = None) -> str:
    """Validate one file of any kind without running anything; returns a one-line summary.

    A scene is checked with its robot file and its default behaviour; a behaviour, against ``scene`` if
    given. Raises :class:`ConfigError` with every problem found.
    """
    path = Path(path)
    src = load_source(path)
    kind = detect_kind(src)
    if kind is None:
        raise ConfigError.at(
            src,
            (),
            "cannot tell what kind of file this is",
            "a behaviour has layers/objective/execution, a layer file name/terms, a scene system/problems, "
            "a robot file urdf/tcp; or start the file with the schema modeline, e.g. "
            "`# yaml-language-server: $schema=../schemas/behavior.schema.json`",
            where="key",
        )
    if kind == "robot":
        robot = load_robot_file(path, source=src)
        return f"robot {robot.name!r}: {robot.nq} joints, {len(robot.collision_points)} collision points"
    if kind == "layer":
        issues = IssueCollector()
        layer = None
        with issues.catch():
            layer = validate(src, LayerFile)
        check_layer_terms(src, (), src.data, issues)
        if layer is not None:
            flag_duplicates(issues, src, ("terms",), [t.name for t in layer.terms], "name", "term name")
        if issues:
            raise_all(issues)
        return f"layer {layer.name!r}: {len(layer.terms)} terms"
    if kind == "scene":
        issues = IssueCollector()
        cfg = runtime = None
        with issues.catch():
            checked, runtime = build_scene(path, source=src)
            cfg = checked.config
        if cfg is None:
            cfg = validate(src, SceneConfig)  # schema passed: the problem is in the robot/semantics (raised above)
        n = len(cfg.problems) or (len(cfg.cubbies.default) if cfg.cubbies is not None else 0)
        summary = f"scene {cfg.name!r}: {n} problems"
        if cfg.behavior is not None and file_problem(real_path(path).parent / cfg.behavior) is None:
            with issues.catch():
                lb = load_behavior(real_path(path).parent / cfg.behavior, sets)
                if runtime is not None:
                    check_against_scene(lb, runtime)
                summary += f", default behaviour {cfg.behavior} ok"
        if issues:
            raise_all(issues)
        return summary
    lb = load_behavior(path, sets, source=src)
    n = sum(1 for _ in lb.terms())
    if scene is not None:
        _, _, runtime = load_scene_runtime(scene)
        check_against_scene(lb, runtime)
        return f"behaviour {lb.config.name or path.stem!r}: {n} terms, checked against {scene}"
    return f"behaviour {lb.config.name or path.stem!r}: {n} terms in {len(lb.config.layers)} layers"


@dataclass(frozen=True)
class Preflight:
    """The scene a :func:`preflight` checked and built, and the behaviours it loaded (by real path)."""

    scene: CheckedScene
    runtime: SceneRuntime
    behaviors: dict[Path, LoadedBehavior]

    @property
    def config(self) -> SceneConfig:
        return self.scene.config

    @property
    def source(self) -> Source:
        return self.scene.source


def preflight(
    scene: str | Path | None = None,
    behaviors: Sequence[str | Path] = (),
    sets: Sequence[str] = (),
    layers: Iterable[int] | None = None,
    cubby_options: Sequence[tuple[str, Sequence[str]]] = (),
    problems: Sequence[str] = (),
) -> Preflight | None:
    """Check everything a command is given before it runs: the scene (and its robot file), each behaviour
    (the scene's default if none) against the scene, ``--set``, ``--from``/``--to`` cubbies and
    ``--problem`` ids. Raises one :class:`ConfigError` with every problem; returns the scene it built (for the
    command to run on, not to build again), ``None`` without a scene."""
    issues = IssueCollector()
    checked = cfg = src = runtime = None
    if scene is not None:
        with issues.catch():
            checked, runtime = build_scene(scene)
            cfg, src = checked.config, checked.source
    paths = [Path(b) for b in behaviors]
    if not paths and cfg is not None and cfg.behavior is not None:
        paths = [real_path(Path(scene).parent / cfg.behavior)]
    loaded: dict[Path, LoadedBehavior] = {}
    for b in paths:
        with issues.catch():
            lb = loaded[real_path(b)] = load_behavior(b, sets, layers)
            if runtime is not None:
                check_against_scene(lb, runtime)
    if runtime is not None:
        for option, names in cubby_options:
            with issues.catch():
                check_cubby_names(runtime, src, option, names)
        ids = [p.id for p in cfg.problems]
        for pid in problems:
            if ids and pid not in ids:
                issues.at(
                    src,
                    ("problems",),
                    f"no problem {pid!r} (given to --problem)",
                    unknown_name_hint(pid, ids, what="problem ids"),
                    where="key",
                )
    if issues:
        raise_all(issues)
    return None if runtime is None else Preflight(checked, runtime, loaded)
