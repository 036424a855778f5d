"""Loading behaviour, scene and robot files into validated, fully resolved configurations.

- ``extends: base.yaml`` deep-merges a file over its base (mappings merge key by key; lists, scalars and
  mappings of a different ``law``/``type`` replace); cycles are errors.
- ``layers:`` entries that are strings are layer files, relative to the file that names them.
- ``--set key.path=value`` overrides apply to the merged behaviour before validation.
- ``disable:`` and ``overrides:`` address terms and layers by name; every term's ``params`` are validated
  against its type's parameter model. All problems of a file are reported together, each at its file:line.
- :func:`load_robot_file` and :func:`check_scene` validate robot and scene files with positions (the robot's
  Pinocchio model is built to check its frames and joints).

Checks that need a built scene or a compiled fabric (a behaviour against a scene, ``validate``, the preflight)
are the application's: ``fabricctl/experiments/checks.py``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

from pydantic import ValidationError

from fabricctl.config.behavior import BehaviorConfig, LayerConfig, LayerFile, TermConfig
from fabricctl.config.errors import ConfigError, Issue, IssueCollector, KeyPath, format_keypath, unknown_name_hint
from fabricctl.config.overrides import with_overrides
from fabricctl.config.scene import PointSystemConfig, PoseTargetConfig, SceneConfig
from fabricctl.config.source import (
    Named,
    Override,
    Source,
    check_file,
    file_problem,
    issues_from_validation_error,
    load_source,
    validate,
)
from fabricctl.geometry import load_mesh
from fabricctl.robots import RobotFile, load_robot, resolve_uri
from fabricctl.terms import REGISTRY


def real_path(path: str | Path) -> Path:
    """``path`` with symlinks resolved as far as they go (a symlink loop stays as it is, for the reader to
    report: ``Path.resolve`` raises on one)."""
    return Path(os.path.realpath(path))


def _shown(path: Path) -> Path:
    """``path`` relative to the working directory when it lies below it (shorter messages)."""
    try:
        return real_path(path).relative_to(Path.cwd())
    except ValueError:
        return path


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
                owners[kp + (k,)] = src
        return out
    owners[kp] = src
    return child


MAX_EXTENDS = 32
"""Longest ``extends`` chain."""


def load_behavior_source(
    path: Path, _chain: tuple[Path, ...] = (), source: Source | None = None, named: Named | None = None
) -> Source:
    """The behaviour file (``source`` if already read; ``named``: where a child names it) with its ``extends``
    chain merged."""
    src = source or load_source(path, named)
    here = real_path(path)
    owners: dict[KeyPath, Source | Override] = {(): src}
    data = src.data
    base_name = data.get("extends") if isinstance(data, dict) else None
    if base_name is not None:
        if not isinstance(base_name, str):
            raise ConfigError.at(src, ("extends",), "must be a file name", "e.g. `extends: base.yaml`")
        base_path = real_path(here.parent / base_name)
        if base_path in (*_chain, here):
            cycle = " -> ".join(p.name for p in (*_chain, here, base_path))
            raise ConfigError.at(src, ("extends",), f"circular extends: {cycle}", "remove one of the extends")
        if len(_chain) >= MAX_EXTENDS:
            raise ConfigError.at(
                src, ("extends",), f"extends chain longer than {MAX_EXTENDS} files", "merge some of the files"
            )
        named = (src, ("extends",), "file", "paths are relative to this file")
        base = load_behavior_source(_shown(base_path), (*_chain, here), named=named)
        owners = dict(base.owners)
        child = {k: v for k, v in data.items() if k != "extends"}
        data = _overlay(base.data, child, (), owners, src)
    return replace(src, data=data, owners=owners)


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
    files: tuple[Path, ...] = field(default=(), repr=False, compare=False)
    """Every file read (real paths): the behaviour, its ``extends`` chain, its layer files."""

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


def load_behavior(
    path: str | Path, sets: Sequence[str] = (), layers: Iterable[int] | None = None, *, source: Source | None = None
) -> LoadedBehavior:
    """Load (``source``: the file, if already read), merge, override and validate a behaviour file; ``layers``
    keeps only those (1-based) layers.

    Every problem found is collected and raised together in one :class:`ConfigError`.
    """
    path = Path(path)
    src = load_behavior_source(path, source=source)
    if sets:
        src = with_overrides(src, sets)
    issues = IssueCollector()
    try:
        cfg = validate(src, BehaviorConfig)
    except ConfigError as err:
        issues.extend(err)
        _raw_term_checks(src, issues)  # report the terms' problems too, not only the schema's
        raise_all(issues)
    resolved: list[tuple[LayerConfig, Source, KeyPath]] = []
    files = [real_path(s.path) for s in (src, *src.owners.values()) if isinstance(s, Source)]
    for i, entry in enumerate(cfg.layers):
        if isinstance(entry, str):
            lf, lsrc = _load_layer_file(src, i, entry, issues)
            if lf is not None and lsrc is not None:
                files.append(real_path(lsrc.path))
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
    written = [(t, lsrc, (*lkp, "terms", j)) for layer, lsrc, lkp in resolved for j, t in enumerate(layer.terms)]
    if cfg.objective is not None:
        written.append((cfg.objective, src, ("objective",)))
    for t, tsrc, tkp in written:
        if t.name not in names:
            names[t.name] = (tsrc, tkp)
            continue
        first, fkp = names[t.name]
        at = ":".join(map(str, first.locate((*fkp, "name"))))
        hint = (f"the objective's name is also a term's, at {at}" if tkp == ("objective",) else
                f"term names must be unique in a behaviour; {t.name!r} is also defined at {at}")  # fmt: skip
        issues.at(tsrc, (*tkp, "name"), f"duplicate term name {t.name!r}", hint)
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
        over = cfg.overrides.get(t.name, {})
        params = {**t.params, **over}
        _check_term(tsrc, tkp, t.type, params, issues, (src, ("overrides", t.name), over))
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
    raise_all(issues)
    out = cfg.model_copy(update={"layers": layers_out, "objective": objective, "disable": [], "overrides": {}})
    over_keys = {name: frozenset(v) for name, v in cfg.overrides.items()}
    return LoadedBehavior(out, path, layer_names, src, names, over_keys, tuple(dict.fromkeys(files)))


def _load_layer_file(src: Source, i: int, entry: str, issues: IssueCollector) -> tuple[Any, Source | None]:
    owner = src.owner(("layers", i), Source)
    lpath = real_path(owner.path).parent / entry
    with issues.catch():
        lsrc = load_source(_shown(lpath), (src, ("layers", i), "layer file", "layer paths are relative to the file "
                                                                              "that lists them"))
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
            check_layer_terms(lsrc, (), lsrc.data, issues)
            raise err from None
    return None, None


def _raw_term_checks(src: Source, issues: IssueCollector) -> None:
    """Term type / params checks on unvalidated data, so a schema error elsewhere does not hide them."""
    data = src.data if isinstance(src.data, dict) else {}
    layers = data.get("layers")
    if isinstance(layers, list):
        for i, layer in enumerate(layers):
            if isinstance(layer, dict):
                check_layer_terms(src, ("layers", i), layer, issues)
            elif isinstance(layer, str):
                _load_layer_file(src, i, layer, issues)
    if isinstance(obj := data.get("objective"), dict):
        _check_term(src, ("objective",), obj.get("type"), obj.get("params", {}), issues)


def check_layer_terms(src: Source, kp: KeyPath, layer: Any, issues: IssueCollector) -> None:
    """Each term of the (raw) layer at ``kp``: a known type, its params valid for it (issues at their lines)."""
    terms = layer.get("terms") if isinstance(layer, dict) else None
    for j, t in enumerate(terms if isinstance(terms, list) else []):
        if isinstance(t, dict):
            _check_term(src, (*kp, "terms", j), t.get("type"), t.get("params", {}), issues)


def _check_term(src: Source, kp: KeyPath, ttype: Any, params: Any, issues: IssueCollector,
                overrides: tuple[Source, KeyPath, dict] | None = None) -> None:  # fmt: skip
    """The term at ``kp``: a known type, its ``params`` valid for it. ``overrides``: where the behaviour's
    ``overrides`` entry for it is written, and what it sets; the params' errors are reported there when every
    offending key comes from it."""
    if not isinstance(ttype, str):
        return
    if ttype not in REGISTRY:
        hint = unknown_name_hint(ttype, sorted(REGISTRY), what="term types")
        issues.at(src, (*kp, "type"), f"unknown term type {ttype!r}", hint)
        return
    model = REGISTRY[ttype].Params
    try:
        if isinstance(params, dict):
            model.model_validate(params)
    except ValidationError as exc:
        osrc, okp, over = overrides or (src, (*kp, "params"), {})
        if not all(e["loc"] and e["loc"][0] in over for e in exc.errors()):
            osrc, okp, over = src, (*kp, "params"), params
        issues.extend(issues_from_validation_error(osrc, model, exc, keypath_prefix=okp, data=over))


def dedupe(issues: Iterable[Issue]) -> list[Issue]:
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


def raise_all(issues: IssueCollector) -> None:
    """One :class:`ConfigError` with every collected issue (:func:`dedupe`d), if there are any."""
    if issues:
        raise ConfigError(dedupe(issues.issues))


def load_scene(path: str | Path, sets: Sequence[str] = (), source: Source | None = None) -> tuple[SceneConfig, Source]:
    """The scene file (``source``, if already read) with ``sets`` applied, validated by the schema."""
    src = source or load_source(path)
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
    source: Source | None = None,
) -> Any:
    """Validate a robot file with positions (schema, URDF, joint and frame names, sizes), then load it.

    Returns a :class:`fabricctl.robots.Robot`. ``referenced_from`` is where a scene names the file (for a
    missing file and for errors of the scene's ``joint_limits``); ``source``, the file if already read.
    """
    return _robot_file(path, base_pose, joint_limits, referenced_from, source)[0]


def _robot_file(
    path: str | Path, base_pose: Sequence[float], joint_limits: Any, referenced_from: tuple[Source, KeyPath] | None,
    source: Source | None = None,
) -> tuple[Any, list[Path]]:
    """:func:`load_robot_file` and the files it read: the robot file, its URDF, the URDF's collision meshes."""
    import pinocchio as pin

    path = _shown(Path(path))
    hint = "the robot file is relative to the scene"
    src = source or load_source(path, referenced_from and (*referenced_from, "robot file", hint))
    desc = validate(src, RobotFile)
    try:
        urdf = resolve_uri(desc.urdf, real_path(path).parent)
    except FileNotFoundError as exc:
        raise ConfigError.at(
            src,
            ("urdf",),
            f"URDF not found: {exc}",
            "package://PKG/... is looked up in the installed packages (example-robot-data, fabricctl); "
            "other paths are relative to the robot file",
        ) from None
    check_file(urdf, (src, ("urdf",), "URDF", ""))
    try:
        full = pin.buildModelFromUrdf(str(urdf))
    except Exception as exc:  # noqa: BLE001 - a broken URDF is the user's file
        raise ConfigError.at(src, ("urdf",), f"cannot read the URDF {urdf}: {exc}") from None
    meshes = _check_meshes(src, urdf)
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
    checks: list[tuple[KeyPath, str]] = [(("tcp", "parent"), desc.tcp.parent)]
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
    raise_all(issues)
    try:  # from the validated description: the file is not read again
        pose = cast(tuple[float, float, float], tuple(base_pose))
        robot = load_robot(desc.model_copy(update={"urdf": str(urdf)}), base_pose=pose, joint_limits=joint_limits)
        robot = replace(robot, source_path=Path(path).expanduser().resolve())
    except (ValueError, KeyError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        if referenced_from is not None and str(msg).startswith("joint_limits"):
            raise ConfigError.at(*referenced_from, str(msg)) from None
        raise ConfigError.at(src, (), f"cannot build the robot: {msg}") from None
    return robot, [real_path(path), real_path(urdf), *meshes]


def _collision_meshes(urdf: Path) -> list[tuple[str, str, Path | None]]:
    """``(link, filename as written, resolved path or None)`` of every collision mesh of the URDF."""
    import xml.etree.ElementTree as ET

    out: list[tuple[str, str, Path | None]] = []
    for link in ET.parse(urdf).getroot().iter("link"):
        for mesh in link.findall("collision/geometry/mesh"):
            uri = mesh.get("filename", "")
            try:
                out.append((link.get("name", ""), uri, resolve_uri(uri, urdf.parent)))
            except FileNotFoundError:
                out.append((link.get("name", ""), uri, None))
    return out


def _check_meshes(src: Source, urdf: Path) -> list[Path]:
    """Every collision mesh of the URDF resolves to a regular file (what MuJoCo loads for a run): their paths."""
    issues = IssueCollector()
    meshes = _collision_meshes(urdf)
    for link, uri, path in meshes:
        problem = file_problem(path) if path is not None else ("not found", _MESH_HINT)
        if problem is not None and not problem[0].startswith("file is"):  # meshes may be larger than YAML
            issues.at(src, ("urdf",), f"collision mesh {uri!r} of link {link!r}: {problem[0]}", problem[1])
    raise_all(issues)
    return [real_path(path) for _, _, path in meshes if path is not None]


_MESH_HINT = "package://PKG/... is looked up in the installed packages; other paths are relative to the URDF"


def input_files(scene: CheckedScene, behavior: LoadedBehavior) -> list[Path]:
    """Every file a run of ``behavior`` on ``scene`` reads (real paths, no repeats), as they were loaded: the scene,
    its mesh obstacles, its robot file, URDF and collision meshes, the behaviour with its ``extends`` chain and
    layer files."""
    return list(dict.fromkeys((*scene.files, *behavior.files)))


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
    try:
        load_mesh(path, scale)
    except ValueError as exc:
        text = str(exc)
        why = text.split("message:", 1)[-1].strip().splitlines()
        raise ConfigError.at(
            src, kp, f"cannot read the mesh {path.name}: {' '.join(why[:2]) if why else text}",
            "an STL (binary or ASCII) or OBJ file of triangles",
        ) from None


@dataclass(frozen=True)
class CheckedScene:
    """A scene file read and checked by :func:`check_scene`: its configuration, its source (for positions) and,
    for a robot scene, the robot it names (loaded once, for the runtime to reuse)."""

    config: SceneConfig
    source: Source
    base_dir: Path
    robot: Any = None
    files: tuple[Path, ...] = ()
    """Every file read (real paths): the scene, its mesh obstacles, its robot file, URDF and collision meshes."""


def check_scene(path: str | Path, sets: Sequence[str] = (), source: Source | None = None) -> CheckedScene:
    """Load and check a scene file and its robot file, every problem at its ``FILE:LINE:COL``.

    Beyond the schema: problem sizes against the system, obstacle indices and names, mesh files, pose-goal
    frames, joint limits, the default behaviour's file, the robot file (errors at their line in the robot file).
    What needs the built scene (cubby names) is checked by ``experiments.checks.build_scene``. ``source``: the
    file, if already read.
    """
    path = Path(path)
    cfg, src = load_scene(path, sets, source)
    base = real_path(path).parent
    issues = IssueCollector()
    sysc = cfg.system
    nq: int | None = None
    files = [real_path(path)]
    if isinstance(sysc, PointSystemConfig):
        nq, dim = sysc.dim, sysc.dim
    else:
        dim = 3
        robot = None
        with issues.catch():
            robot, read = _robot_file(base / sysc.robot, sysc.base_pose, None, (src, ("system", "robot")))
            files += read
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
            mesh, kp = real_path(base / o.file), ("obstacles", k, "file")
            with issues.catch():
                check_file(mesh, (src, kp, "mesh file", "relative to the scene file"))
                _check_mesh(src, kp, mesh, o.scale)
            files.append(mesh)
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
            hint = "the default behaviour is relative to the scene file"
            check_file(real_path(base / cfg.behavior), (src, ("behavior",), "behaviour file", hint))
    raise_all(issues)
    robot = robot if not isinstance(sysc, PointSystemConfig) else None
    return CheckedScene(cfg, src, base, robot, tuple(dict.fromkeys(files)))


def _check_limits(src: Source, kp: KeyPath, limits: Any, nq: int, issues: IssueCollector) -> None:
    for side in ("lower", "upper"):
        values = getattr(limits, side)
        if len(values) != nq:
            issues.at(src, (*kp, side), f"expected {nq} values (one per joint), found {len(values)}")
    bad = [j for j, (lo, up) in enumerate(zip(limits.lower, limits.upper, strict=False)) if lo >= up]
    for j in bad:
        issues.at(src, (*kp, "lower", j), f"lower limit {limits.lower[j]} is not below the upper {limits.upper[j]}")


# ============================================================================================ file kinds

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


