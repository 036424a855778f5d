"""Loading behaviour, scene and robot files into validated, fully resolved configurations.

- ``extends: base.yaml`` deep-merges a file over its base (mappings merge key by key; lists, scalars and
  mappings of a different ``law``/``type`` replace); cycles are errors.
- ``layers:`` entries that are strings are layer files, relative to the file that names them.
- ``--set key.path=value`` overrides apply to the merged behaviour before validation.
- ``disable:`` and ``overrides:`` address terms and layers by name; every term's ``params`` are validated
  against its type's parameter model. All problems of a file are reported together, each at its file:line.
- :func:`check_against_scene` checks a loaded behaviour against the system of a scene (robot frames,
  collision points, what the compiler needs) and reports every problem at the term that causes it.
- :func:`load_robot_file` and :func:`load_scene_runtime` validate robot and scene files with positions
  before building the Pinocchio / MuJoCo models from them.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from fabricctl.config.behavior import BehaviorConfig, LayerConfig, LayerFile, SpeedControlConfig, TermConfig
from fabricctl.config.errors import ConfigError, Issue, IssueCollector, KeyPath, format_keypath, unknown_name_hint
from fabricctl.config.overrides import with_overrides
from fabricctl.config.scene import PointSystemConfig, PoseTargetConfig, ProblemConfig, SceneConfig
from fabricctl.config.source import Source, file_problem, issues_from_validation_error, load_source, validate
from fabricctl.terms import REGISTRY


@dataclass
class MergedSource(Source):
    """A source assembled from a chain of ``extends``: positions come from the file that wrote each key."""

    owners: dict[KeyPath, Source] = field(default_factory=dict)

    def owner(self, keypath: KeyPath) -> Source:
        for n in range(len(keypath), -1, -1):
            src = self.owners.get(tuple(keypath[:n]))
            if src is not None:
                return src
        return self

    def locate(self, keypath, *, where="auto"):
        kp = tuple(keypath) if not isinstance(keypath, str) else keypath
        if self.origin_of(kp) is not None:
            return super().locate(kp, where=where)
        src = self.owner(kp if isinstance(kp, tuple) else ())
        return Source.locate(src, kp, where=where) if src is not self else super().locate(kp, where=where)


def _real(path: str | Path) -> Path:
    """``path`` with symlinks resolved as far as they go (a symlink loop stays as it is, for the reader to
    report: ``Path.resolve`` raises on one)."""
    return Path(os.path.realpath(path))


def _shown(path: Path) -> Path:
    """``path`` relative to the working directory when it lies below it (shorter messages)."""
    try:
        return _real(path).relative_to(Path.cwd())
    except ValueError:
        return path


def _check_named(src: Source, kp: KeyPath, path: Path, what: str, hint: str) -> None:
    """A file named at ``kp`` of ``src`` (``extends``, a layer, the robot, the behaviour) that cannot be read:
    reported there, before anything opens it."""
    problem = file_problem(path)
    if problem is not None:
        msg, why = problem
        text = f"{what} not found: {path}" if msg == "file not found" else f"{what} {path}: {msg}"
        raise ConfigError.at(src, kp, text, hint if msg == "file not found" else why)


def _kind(d: dict) -> Any:
    return d.get("law", d.get("type"))


def _overlay(base: Any, child: Any, kp: KeyPath, owners: dict, src: Source) -> Any:
    if isinstance(base, dict) and isinstance(child, dict) and _kind(child) in (None, _kind(base)):
        out = dict(base)
        for k, v in child.items():
            if k in base and isinstance(base[k], dict) and isinstance(v, dict):
                out[k] = _overlay(base[k], v, (*kp, k), owners, src)
            else:
                out[k] = v
                owners[(*kp, k)] = src
        return out
    owners[kp] = src
    return child


MAX_EXTENDS = 32
"""Longest ``extends`` chain."""


def load_behavior_source(path: Path, _chain: tuple[Path, ...] = ()) -> MergedSource:
    """The behaviour file with its ``extends`` chain merged."""
    src = load_source(path)
    here = _real(path)
    owners: dict[KeyPath, Source] = {(): src}
    data = src.data
    base_name = data.get("extends") if isinstance(data, dict) else None
    if base_name is not None:
        if not isinstance(base_name, str):
            raise ConfigError.at(src, ("extends",), "must be a file name", "e.g. `extends: base.yaml`")
        base_path = _real(here.parent / base_name)
        if base_path in (*_chain, here):
            cycle = " -> ".join(p.name for p in (*_chain, here, base_path))
            raise ConfigError.at(src, ("extends",), f"circular extends: {cycle}", "remove one of the extends")
        if len(_chain) >= MAX_EXTENDS:
            raise ConfigError.at(
                src, ("extends",), f"extends chain longer than {MAX_EXTENDS} files", "merge some of the files"
            )
        _check_named(src, ("extends",), base_path, "file", "paths are relative to this file")
        base = load_behavior_source(_shown(base_path), (*_chain, here))
        owners = dict(base.owners)
        child = {k: v for k, v in data.items() if k != "extends"}
        data = _overlay(base.data, child, (), owners, src)
    return MergedSource(
        src.path,
        data,
        src.text,
        src.key_positions,
        src.value_positions,
        src.collection_paths,
        dict(src.overridden),
        owners,
    )


@dataclass(frozen=True)
class LoadedBehavior:
    config: BehaviorConfig
    """With every layer inline, disabled entries removed, overrides applied and params validated."""
    path: Path
    layer_names: list[str]
    source: Source | None = field(default=None, repr=False, compare=False)
    """The behaviour file (its ``extends`` chain merged, ``--set`` applied)."""
    term_sources: dict[str, tuple[Source, KeyPath]] = field(default_factory=dict, repr=False, compare=False)
    """Term name -> (file, key path of the term's mapping) where the term is written (objective included)."""
    override_keys: dict[str, frozenset[str]] = field(default_factory=dict, repr=False, compare=False)
    """Term name -> the params set by the behaviour's ``overrides`` entry for it."""

    def terms(self) -> Iterator[tuple[str, TermConfig]]:
        """``(layer name, term)`` for every enabled term, the objective last (layer ``objective``)."""
        return _terms(self.config)

    def term_location(self, name: str) -> tuple[Source, KeyPath]:
        if name in self.term_sources:
            return self.term_sources[name]
        return (self.source, ()) if self.source is not None else (Source(self.path, {}), ())

    def param_location(self, name: str, key: str) -> tuple[Source, KeyPath]:
        """Where parameter ``key`` of term ``name`` is written: the ``overrides`` entry if it sets it."""
        if key in self.override_keys.get(name, ()) and self.source is not None:
            return self.source, ("overrides", name, key)
        src, kp = self.term_location(name)
        return src, (*kp, "params", key)


def _terms(cfg: BehaviorConfig) -> Iterator[tuple[str, TermConfig]]:
    for layer in cfg.layers:
        if isinstance(layer, LayerConfig) and layer.enabled:
            for t in layer.terms:
                if t.enabled:
                    yield layer.name, t
    if cfg.objective is not None:
        yield "objective", cfg.objective


def load_behavior(path: str | Path, sets: Sequence[str] = (), layers: Iterable[int] | None = None) -> LoadedBehavior:
    """Load, merge, override and validate a behaviour file; ``layers`` keeps only those (1-based) layers.

    Every problem found is collected and raised together in one :class:`ConfigError`.
    """
    path = Path(path)
    src = load_behavior_source(path)
    if sets:
        src = with_overrides(src, sets)
    issues = IssueCollector()
    try:
        cfg = validate(src, BehaviorConfig)
    except ConfigError as err:
        issues.extend(err)
        _raw_term_checks(src, issues)  # report the terms' problems too, not only the schema's
        raise ConfigError(_dedupe(issues.issues)) from None
    resolved: list[tuple[LayerConfig, Source, KeyPath]] = []
    for i, entry in enumerate(cfg.layers):
        if isinstance(entry, str):
            lf, lsrc = _load_layer_file(src, i, entry, issues)
            if lf is not None:
                resolved.append((LayerConfig(name=lf.name, description=lf.description, terms=lf.terms), lsrc, ()))
        else:
            resolved.append((entry, src, ("layers", i)))
    keep = None if layers is None else set(layers)
    if keep is not None and not issues:
        bad = sorted(k for k in keep if not 1 <= k <= len(resolved))
        if bad:
            raise ConfigError.simple(
                str(path),
                f"--layers {bad} out of range",
                f"this behaviour has layers 1..{len(resolved)}: " + ", ".join(layer.name for layer, _, _ in resolved),
            )
    names: dict[str, tuple[Source, KeyPath]] = {}
    layer_names = [layer.name for layer, _, _ in resolved]
    for layer, lsrc, lkp in resolved:
        for j, t in enumerate(layer.terms):
            kp = (*lkp, "terms", j, "name")
            if t.name in names:
                first, fkp = names[t.name]
                fline = first.locate((*fkp, "name"))
                issues.at(
                    lsrc,
                    kp,
                    f"duplicate term name {t.name!r}",
                    f"term names must be unique in a behaviour; {t.name!r} is also defined at "
                    f"{fline[0]}:{fline[1]}:{fline[2]}",
                )
                continue
            names[t.name] = (lsrc, (*lkp, "terms", j))
    if cfg.objective is not None:
        if cfg.objective.name in names:
            first, fkp = names[cfg.objective.name]
            fline = first.locate((*fkp, "name"))
            issues.at(
                src,
                ("objective", "name"),
                f"duplicate term name {cfg.objective.name!r}",
                f"the objective's name is also a term's, at {fline[0]}:{fline[1]}:{fline[2]}",
            )
        else:
            names[cfg.objective.name] = (src, ("objective",))
    for k, name in enumerate(cfg.disable):
        if name not in names and name not in layer_names:
            issues.at(
                src,
                ("disable", k),
                f"no term or layer named {name!r}",
                unknown_name_hint(name, [*names, *layer_names], what="terms and layers"),
            )
    for name in cfg.overrides:
        if name not in names:
            issues.at(
                src,
                ("overrides", name),
                f"no term named {name!r}",
                unknown_name_hint(name, list(names), what="terms"),
                where="key",
            )

    disabled = set(cfg.disable)

    def term(t: TermConfig, tsrc: Source, tkp: KeyPath) -> TermConfig:
        if t.type not in REGISTRY:
            issues.at(
                tsrc,
                (*tkp, "type"),
                f"unknown term type {t.type!r}",
                unknown_name_hint(t.type, sorted(REGISTRY), what="term types"),
            )
            return t
        over = cfg.overrides.get(t.name, {})
        params = {**t.params, **over}
        kind = REGISTRY[t.type]
        with issues.catch():
            _validate_params(kind.Params, params, tsrc, (*tkp, "params"), src, ("overrides", t.name), over)
        return t.model_copy(update={"params": params})

    layers_out = []
    for idx, (layer, lsrc, lkp) in enumerate(resolved, start=1):
        if (keep is not None and idx not in keep) or not layer.enabled or layer.name in disabled:
            continue
        terms = [
            term(t, lsrc, (*lkp, "terms", j)) for j, t in enumerate(layer.terms) if t.enabled and t.name not in disabled
        ]
        if terms:
            layers_out.append(layer.model_copy(update={"terms": terms}))
    objective = cfg.objective
    if objective is not None:
        objective = None if objective.name in disabled else term(objective, src, ("objective",))
    _raise_all(issues)
    out = cfg.model_copy(update={"layers": layers_out, "objective": objective, "disable": [], "overrides": {}})
    over_keys = {name: frozenset(v) for name, v in cfg.overrides.items()}
    return LoadedBehavior(out, path, layer_names, src, names, over_keys)


def _load_layer_file(src: MergedSource, i: int, entry: str, issues: IssueCollector) -> tuple[Any, Source | None]:
    owner = src.owner(("layers", i))
    lpath = _real(owner.path).parent / entry
    with issues.catch():
        _check_named(src, ("layers", i), lpath, "layer file", "layer paths are relative to the file that lists them")
        lsrc = load_source(_shown(lpath))
        if isinstance(lsrc.data, dict) and "layers" in lsrc.data and "terms" not in lsrc.data:
            raise ConfigError.at(
                src,
                ("layers", i),
                f"{entry} is a behaviour file, not a layer file",
                "a layer file has `name:` and `terms:`; to build on a behaviour use `extends:`",
            )
        try:
            return validate(lsrc, LayerFile), lsrc
        except ConfigError as err:
            _raw_layer_terms(lsrc, (), lsrc.data, issues)
            raise err from None
    return None, None


def _raw_term_checks(src: Source, issues: IssueCollector) -> None:
    """Term type / params checks on unvalidated data, so a schema error elsewhere does not hide them."""
    data = src.data if isinstance(src.data, dict) else {}
    layers = data.get("layers")
    if isinstance(layers, list):
        for i, layer in enumerate(layers):
            if isinstance(layer, dict):
                _raw_layer_terms(src, ("layers", i), layer, issues)
            elif isinstance(layer, str) and isinstance(src, MergedSource):
                _load_layer_file(src, i, layer, issues)
    if isinstance(data.get("objective"), dict):
        _raw_term(src, ("objective",), data["objective"], issues)


def _raw_layer_terms(src: Source, kp: KeyPath, layer: Any, issues: IssueCollector) -> None:
    terms = layer.get("terms") if isinstance(layer, dict) else None
    if isinstance(terms, list):
        for j, t in enumerate(terms):
            if isinstance(t, dict):
                _raw_term(src, (*kp, "terms", j), t, issues)


def _raw_term(src: Source, kp: KeyPath, t: dict, issues: IssueCollector) -> None:
    ttype, params = t.get("type"), t.get("params", {})
    if not isinstance(ttype, str):
        return
    if ttype not in REGISTRY:
        issues.at(
            src,
            (*kp, "type"),
            f"unknown term type {ttype!r}",
            unknown_name_hint(ttype, sorted(REGISTRY), what="term types"),
        )
    elif isinstance(params, dict):
        with issues.catch():
            _validate_params(REGISTRY[ttype].Params, params, src, (*kp, "params"), src, (*kp, "params"), {})


def _dedupe(issues: Iterable[Issue]) -> list[Issue]:
    """Issues without repeats, grouped by file (in order of first appearance), by position within a file."""
    seen: set[tuple[Any, ...]] = set()
    files: dict[str, int] = {}
    out = []
    for i in issues:
        k = (i.path, i.line, i.col, i.keypath, i.message)
        if k not in seen:
            seen.add(k)
            files.setdefault(i.path, len(files))
            out.append(i)
    return sorted(out, key=lambda i: (files[i.path], i.line, i.col))


def _raise_all(issues: IssueCollector) -> None:
    if issues:
        raise ConfigError(_dedupe(issues.issues))


def _validate_params(model, params: dict, tsrc: Source, tkp: KeyPath, osrc: Source, okp: KeyPath, over: dict):
    """Validate merged params; failures are reported where the offending keys were written (the term, or
    the behaviour's ``overrides`` entry when every offending key comes from there)."""
    try:
        model.model_validate(params)
    except ValidationError as exc:
        from_overrides = all(e["loc"] and e["loc"][0] in over for e in exc.errors())
        src, kp = (osrc, okp) if from_overrides else (tsrc, tkp)
        data = over if from_overrides else params
        raise ConfigError(issues_from_validation_error(src, model, exc, keypath_prefix=kp, data=data)) from None


def load_scene(path: str | Path, sets: Sequence[str] = ()) -> tuple[SceneConfig, Source]:
    src = load_source(path)
    if sets:
        src = with_overrides(src, sets)
    return validate(src, SceneConfig), src


# ============================================================================================ robot files


def load_robot_file(
    path: str | Path,
    *,
    base_pose: Sequence[float] = (0.0, 0.0, 0.0),
    joint_limits: Any = None,
    referenced_from: tuple[Source, KeyPath] | None = None,
) -> Any:
    """Validate a robot file with positions (schema, URDF, joint and frame names, sizes), then load it.

    Returns a :class:`fabricctl.robots.Robot`. ``referenced_from`` is where a scene names the file (for a
    missing file and for errors of the scene's ``joint_limits``).
    """
    import pinocchio as pin

    from fabricctl.robots import RobotFile, load_robot, resolve_uri

    path = _shown(Path(path))
    if referenced_from is not None:
        _check_named(*referenced_from, path, "robot file", "the robot file is relative to the scene")
    src = load_source(path)
    desc = validate(src, RobotFile)
    try:
        urdf = resolve_uri(desc.urdf, _real(path).parent)
    except FileNotFoundError as exc:
        raise ConfigError.at(
            src,
            ("urdf",),
            f"URDF not found: {exc}",
            "package://PKG/... is looked up in the installed packages (example-robot-data, fabricctl); "
            "other paths are relative to the robot file",
        ) from None
    _check_named(src, ("urdf",), urdf, "URDF", "")
    try:
        full = pin.buildModelFromUrdf(str(urdf))
    except Exception as exc:  # noqa: BLE001 - a broken URDF is the user's file
        raise ConfigError.at(src, ("urdf",), f"cannot read the URDF {urdf}: {exc}") from None
    _check_meshes(src, urdf)
    issues = IssueCollector()
    joints = [full.names[j] for j in range(1, full.njoints)]
    frames = [f.name for f in full.frames if f.name != "universe"]
    locked = 0
    for name in desc.locked_joints:
        if name not in joints:
            issues.at(
                src,
                ("locked_joints", name),
                f"unknown joint {name!r}",
                unknown_name_hint(name, joints, what="joints"),
                where="key",
            )
        else:
            locked += full.nqs[full.getJointId(name)]
    checks = [(("tcp", "parent"), desc.tcp.parent)]
    checks += [(("collision_points", i, "parent"), p.parent) for i, p in enumerate(desc.collision_points)]
    for kp, name in checks:
        if name not in frames:
            issues.at(src, kp, f"unknown frame {name!r}", unknown_name_hint(name, frames, what="URDF frames"))
    for i, p in enumerate(desc.collision_points):
        if p.name in frames:
            issues.at(
                src,
                ("collision_points", i, "name"),
                f"{p.name!r} is already a frame of {urdf.name}",
                "collision points add new frames: give it a name of its own",
            )
    nq = full.nq - locked
    if len(desc.default_configuration) != nq:
        issues.at(
            src,
            ("default_configuration",),
            f"expected {nq} values (one per joint), found {len(desc.default_configuration)}",
            f"the joints: {', '.join(j for j in joints if j not in desc.locked_joints)}",
        )
    if desc.joint_limits is not None and len(desc.joint_limits.lower) != nq:
        issues.at(
            src,
            ("joint_limits", "lower"),
            f"expected {nq} values (one per joint), found {len(desc.joint_limits.lower)}",
        )
    _raise_all(issues)
    try:
        return load_robot(path, base_pose=tuple(base_pose), joint_limits=joint_limits)
    except (ValueError, KeyError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        if referenced_from is not None and str(msg).startswith("joint_limits"):
            raise ConfigError.at(*referenced_from, str(msg)) from None
        raise ConfigError.at(src, (), f"cannot build the robot: {msg}") from None


def _collision_meshes(urdf: Path) -> list[tuple[str, str, Path | None]]:
    """``(link, filename as written, resolved path or None)`` of every collision mesh of the URDF."""
    import xml.etree.ElementTree as ET

    from fabricctl.robots import resolve_uri

    out = []
    for link in ET.parse(urdf).getroot().iter("link"):
        for mesh in link.findall("collision/geometry/mesh"):
            uri = mesh.get("filename", "")
            try:
                out.append((link.get("name", ""), uri, resolve_uri(uri, urdf.parent)))
            except FileNotFoundError:
                out.append((link.get("name", ""), uri, None))
    return out


def _check_meshes(src: Source, urdf: Path) -> None:
    """Every collision mesh of the URDF resolves to a regular file (what MuJoCo loads for a run)."""
    issues = IssueCollector()
    for link, uri, path in _collision_meshes(urdf):
        problem = file_problem(path) if path is not None else ("not found", _MESH_HINT)
        if problem is not None and not problem[0].startswith("file is"):  # meshes may be larger than YAML
            issues.at(src, ("urdf",), f"collision mesh {uri!r} of link {link!r}: {problem[0]}", problem[1])
    _raise_all(issues)


_MESH_HINT = "package://PKG/... is looked up in the installed packages; other paths are relative to the URDF"


def input_files(scene: str | Path, behavior: str | Path) -> list[Path]:
    """Every file a run of ``behavior`` on ``scene`` reads (real paths, no repeats): the scene, its mesh obstacles,
    the behaviour with its ``extends`` chain and layer files, and for a robot its robot file, URDF and collision
    meshes."""
    from fabricctl.robots import RobotFile, resolve_uri

    files = [_real(scene)]
    bsrc = load_behavior_source(Path(behavior))
    files += [_real(s.path) for s in (bsrc, *bsrc.owners.values())]
    for i, entry in enumerate(bsrc.data.get("layers") or []):
        if isinstance(entry, str):
            files.append(_real(_real(bsrc.owner(("layers", i)).path).parent / entry))
    cfg, _ = load_scene(scene)
    files += [_real(files[0].parent / o.file) for o in cfg.obstacles if o.type == "mesh"]
    if not isinstance(cfg.system, PointSystemConfig):
        robot = _real(files[0].parent / cfg.system.robot)
        urdf = resolve_uri(validate(load_source(robot), RobotFile).urdf, robot.parent)
        files += [robot, urdf] + [path for _, _, path in _collision_meshes(urdf) if path is not None]
    return list(dict.fromkeys(files))


# ============================================================================================ scenes


def flag_duplicates(
    issues: IssueCollector, src: Source, prefix: KeyPath, names: list[str], key: str, what: str
) -> None:
    """An issue at every repeated name of the list at ``prefix`` (each item's ``key``), naming the first one."""
    first: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in first:
            issues.at(
                src, (*prefix, i, key), f"duplicate {what} {name!r}", f"also {format_keypath((*prefix, first[name]))}"
            )
        first.setdefault(name, i)


def _check_mesh(src: Source, kp: KeyPath, path: Path, scale: float) -> None:
    """A mesh obstacle's file must be an STL or OBJ file with triangles (read by coal's loader)."""
    from fabricctl.geometry import load_mesh

    try:
        load_mesh(path, scale)
    except ValueError as exc:
        text = str(exc)
        why = text.split("message:", 1)[-1].strip().splitlines()
        raise ConfigError.at(
            src, kp, f"cannot read the mesh {path.name}: {' '.join(why[:2]) if why else text}",
            "an STL (binary or ASCII) or OBJ file of triangles",
        ) from None


def load_scene_runtime(path: str | Path, sets: Sequence[str] = ()) -> tuple[SceneConfig, Source, Any]:
    """Load and check a scene file (and its robot file) and build its runtime (``SceneRuntime``).

    Beyond the schema: problem sizes against the system, obstacle indices, cubby names, the default
    behaviour's file, the robot file (errors at their line in the robot file).
    """
    from fabricctl.experiments.scene_runtime import SceneRuntime

    path = Path(path)
    cfg, src = load_scene(path, sets)
    base = _real(path).parent
    issues = IssueCollector()
    sysc = cfg.system
    nq: int | None = None
    if isinstance(sysc, PointSystemConfig):
        nq, dim = sysc.dim, sysc.dim
    else:
        dim = 3
        robot = None
        with issues.catch():
            robot = load_robot_file(
                base / sysc.robot, base_pose=sysc.base_pose, referenced_from=(src, ("system", "robot"))
            )
        if robot is not None:
            nq = robot.nq
            if sysc.joint_limits is not None:
                _check_limits(src, ("system", "joint_limits"), sysc.joint_limits, nq, issues)
    n_obs = len(cfg.obstacles)
    obstacle_names = [o.name or f"obstacle{k}" for k, o in enumerate(cfg.obstacles)]
    flag_duplicates(issues, src, ("obstacles",), obstacle_names, "name", "obstacle name")
    for k, o in enumerate(cfg.obstacles):
        if o.type == "circle" and len(o.center) != dim:
            issues.at(
                src,
                ("obstacles", k, "center"),
                f"expected {dim} coordinates, found {len(o.center)}",
                f"positions in this scene are {dim}-D",
            )
        elif o.type != "circle" and isinstance(sysc, PointSystemConfig):
            issues.at(
                src, ("obstacles", k, "type"), f"a {o.type} needs a robot scene", "point scenes take `circle` obstacles"
            )
        if o.type == "mesh":
            with issues.catch():
                _check_named(
                    src, ("obstacles", k, "file"), _real(base / o.file), "mesh file", "relative to the scene file"
                )
                _check_mesh(src, ("obstacles", k, "file"), _real(base / o.file), o.scale)
    flag_duplicates(issues, src, ("problems",), [p.id for p in cfg.problems], "id", "problem id")
    for i, p in enumerate(cfg.problems):
        if nq is not None and len(p.start) != nq:
            what = "coordinates" if isinstance(sysc, PointSystemConfig) else "joint values"
            issues.at(src, ("problems", i, "start"), f"expected {nq} {what}, found {len(p.start)}")
        if isinstance(p.target, PoseTargetConfig):
            frames = robot.frame_names if not isinstance(sysc, PointSystemConfig) and robot is not None else []
            if isinstance(sysc, PointSystemConfig) or (frames and p.target.frame not in frames):
                issues.at(
                    src,
                    ("problems", i, "target", "frame"),
                    f"no robot frame {p.target.frame!r}",
                    unknown_name_hint(p.target.frame, frames, what="frames")
                    if frames
                    else "point scenes take positions",
                )
        elif len(p.target) != dim:
            issues.at(
                src,
                ("problems", i, "target"),
                f"expected {dim} coordinates, found {len(p.target)}",
                f"targets in this scene are {dim}-D positions",
            )
        for k, j in enumerate(p.obstacles or []):
            if isinstance(j, str):
                if j not in obstacle_names:
                    issues.at(
                        src,
                        ("problems", i, "obstacles", k),
                        f"no obstacle named {j!r}",
                        unknown_name_hint(j, obstacle_names, what="obstacles"),
                    )
            elif not 0 <= j < n_obs:
                issues.at(
                    src,
                    ("problems", i, "obstacles", k),
                    f"no obstacle {j}",
                    f"the scene has {n_obs} obstacle(s): indices 0..{n_obs - 1}"
                    if n_obs
                    else "the scene has no obstacles",
                )
        if p.joint_limits is not None and nq is not None:
            _check_limits(src, ("problems", i, "joint_limits"), p.joint_limits, nq, issues)
    if cfg.cubbies is not None:
        flag_duplicates(issues, src, ("cubbies", "sets"), [c.name for c in cfg.cubbies.sets], "name", "cubby set name")
        for k, s in enumerate(cfg.cubbies.sets):
            if len(s.row_names) != s.rows:
                issues.at(
                    src,
                    ("cubbies", "sets", k, "row_names"),
                    f"expected {s.rows} names (one per row), found {len(s.row_names)}",
                )
    if cfg.behavior is not None:
        with issues.catch():
            _check_named(
                src,
                ("behavior",),
                _real(base / cfg.behavior),
                "behaviour file",
                "the default behaviour is relative to the scene file",
            )
    _raise_all(issues)
    try:
        runtime = SceneRuntime.build(cfg, base)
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
    _raise_all(issues)
    return cfg, src, runtime


def _check_limits(src: Source, kp: KeyPath, limits: Any, nq: int, issues: IssueCollector) -> None:
    for side in ("lower", "upper"):
        values = getattr(limits, side)
        if len(values) != nq:
            issues.at(src, (*kp, side), f"expected {nq} values (one per joint), found {len(values)}")
    bad = [j for j, (lo, up) in enumerate(zip(limits.lower, limits.upper, strict=False)) if lo >= up]
    for j in bad:
        issues.at(src, (*kp, "lower", j), f"lower limit {limits.lower[j]} is not below the upper {limits.upper[j]}")


def check_cubby_names(runtime: Any, src: Source, option: str, names: Sequence[str]) -> None:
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
    _raise_all(issues)


# ============================================================================================ behaviour x scene


def _system_of(target: Any) -> tuple[Any, Any, Any]:
    """``(system, robot or None, runtime or None)`` of a SceneRuntime, Robot, RobotSystem or PointSystem."""
    from fabricctl.compile import PointSystem, RobotSystem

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
    spheres = [c.name for c in robot.collision_points] if robot is not None else []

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
    _raise_all(issues)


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


# ============================================================================================ whole commands

FILE_KINDS = ("behavior", "layer", "scene", "robot")
_MODELINE = re.compile(r"yaml-language-server:\s*\$schema=\S*?\b(behavior|layer|scene|robot)\.schema\.json")
_KIND_KEYS = {
    "robot": {"urdf", "tcp", "locked_joints", "collision_points", "default_configuration", "planar"},
    "scene": {"system", "problems", "duration", "obstacles", "cubbies", "integrator", "tracking", "success"},
    "behavior": {"layers", "objective", "execution", "extends", "fabric", "disable", "overrides"},
}


def detect_kind(src: Source) -> str | None:
    """``behavior``, ``layer``, ``scene`` or ``robot`` from the file's keys, else from its schema modeline."""
    keys = set(src.data) if isinstance(src.data, dict) else set()
    for kind, marks in _KIND_KEYS.items():
        if keys & marks:
            return kind
    if "terms" in keys:
        return "layer"
    m = _MODELINE.search("\n".join(src.text.splitlines()[:5]))
    return m.group(1) if m else None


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
        robot = load_robot_file(path)
        return f"robot {robot.name!r}: {robot.nq} joints, {len(robot.collision_points)} collision points"
    if kind == "layer":
        issues = IssueCollector()
        layer = None
        with issues.catch():
            layer = validate(src, LayerFile)
        _raw_layer_terms(src, (), src.data, issues)
        if layer is not None:
            flag_duplicates(issues, src, ("terms",), [t.name for t in layer.terms], "name", "term name")
        if issues:
            raise ConfigError(_dedupe(issues.issues))
        return f"layer {layer.name!r}: {len(layer.terms)} terms"
    if kind == "scene":
        issues = IssueCollector()
        cfg = runtime = None
        with issues.catch():
            cfg, _, runtime = load_scene_runtime(path)
        if cfg is None:
            cfg = validate(src, SceneConfig)  # schema passed: the problem is in the robot/semantics (raised above)
        n = len(cfg.problems) or (len(cfg.cubbies.default) if cfg.cubbies is not None else 0)
        summary = f"scene {cfg.name!r}: {n} problems"
        if cfg.behavior is not None and file_problem(_real(path).parent / cfg.behavior) is None:
            with issues.catch():
                lb = load_behavior(_real(path).parent / cfg.behavior, sets)
                if runtime is not None:
                    check_against_scene(lb, runtime)
                summary += f", default behaviour {cfg.behavior} ok"
        if issues:
            raise ConfigError(_dedupe(issues.issues))
        return summary
    lb = load_behavior(path, sets)
    n = sum(1 for _ in lb.terms())
    if scene is not None:
        _, _, runtime = load_scene_runtime(scene)
        check_against_scene(lb, runtime)
        return f"behaviour {lb.config.name or path.stem!r}: {n} terms, checked against {scene}"
    return f"behaviour {lb.config.name or path.stem!r}: {n} terms in {len(lb.config.layers)} layers"


def preflight(
    scene: str | Path | None = None,
    behaviors: Sequence[str | Path] = (),
    sets: Sequence[str] = (),
    layers: Iterable[int] | None = None,
    cubby_options: Sequence[tuple[str, Sequence[str]]] = (),
    problems: Sequence[str] = (),
) -> None:
    """Check everything a command is given before it runs: the scene (and its robot file), each behaviour
    (the scene's default if none) against the scene, ``--set``, ``--from``/``--to`` cubbies and
    ``--problem`` ids. Raises one :class:`ConfigError` with every problem."""
    issues = IssueCollector()
    cfg = src = runtime = None
    if scene is not None:
        with issues.catch():
            cfg, src, runtime = load_scene_runtime(scene)
    paths = [Path(b) for b in behaviors]
    if not paths and cfg is not None and cfg.behavior is not None:
        paths = [_real(Path(scene).parent / cfg.behavior)]
    for b in paths:
        with issues.catch():
            lb = load_behavior(b, sets, layers)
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
        raise ConfigError(_dedupe(issues.issues))
