"""Loading behaviour and scene files into validated, fully resolved configurations.

- ``extends: base.yaml`` deep-merges a file over its base (mappings merge key by key; lists, scalars and
  mappings of a different ``law``/``type`` replace); cycles are errors.
- ``layers:`` entries that are strings are layer files, relative to the file that names them.
- ``--set key.path=value`` overrides apply to the merged behaviour before validation.
- ``disable:`` and ``overrides:`` address terms and layers by name; every term's ``params`` are validated
  against its type's parameter model. All problems of a file are reported together, each at its file:line.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from fabricctl.config.behavior import BehaviorConfig, LayerConfig, LayerFile, TermConfig
from fabricctl.config.errors import ConfigError, IssueCollector, KeyPath, unknown_name_hint
from fabricctl.config.scene import SceneConfig
from fabricctl.config.source import Source, issues_from_validation_error, load_source, validate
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

    def with_overrides(self, overrides, *, origin="--set"):
        s = super().with_overrides(overrides, origin=origin)
        return MergedSource(
            s.path, s.data, s.text, s.key_positions, s.value_positions, s.collection_paths, s.overridden, self.owners
        )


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


def load_behavior_source(path: Path, _chain: tuple[Path, ...] = ()) -> MergedSource:
    """The behaviour file with its ``extends`` chain merged."""
    src = load_source(path)
    here = Path(path).resolve()
    owners: dict[KeyPath, Source] = {(): src}
    data = src.data
    base_name = data.get("extends") if isinstance(data, dict) else None
    if base_name is not None:
        if not isinstance(base_name, str):
            raise ConfigError.at(src, ("extends",), "must be a file name", "e.g. `extends: base.yaml`")
        base_path = (here.parent / base_name).resolve()
        if base_path in (*_chain, here):
            cycle = " -> ".join(p.name for p in (*_chain, here, base_path))
            raise ConfigError.at(src, ("extends",), f"circular extends: {cycle}", "remove one of the extends")
        if not base_path.exists():
            raise ConfigError.at(src, ("extends",), f"file not found: {base_path}", "paths are relative to this file")
        base = load_behavior_source(base_path, (*_chain, here))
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


def load_behavior(path: str | Path, sets: Sequence[str] = (), layers: Iterable[int] | None = None) -> LoadedBehavior:
    """Load, merge, override and validate a behaviour file; ``layers`` keeps only those (1-based) layers."""
    path = Path(path)
    src = load_behavior_source(path)
    if sets:
        src = src.with_overrides(list(sets))
    cfg = validate(src, BehaviorConfig)
    issues = IssueCollector()
    resolved: list[tuple[LayerConfig, Source, KeyPath]] = []
    for i, entry in enumerate(cfg.layers):
        if isinstance(entry, str):
            owner = src.owner(("layers", i))
            lpath = Path(owner.path).resolve().parent / entry
            with issues.catch():
                if not lpath.exists():
                    raise ConfigError.at(
                        src,
                        ("layers", i),
                        f"layer file not found: {lpath}",
                        "layer paths are relative to the file that lists them",
                    )
                lsrc = load_source(lpath)
                lf = validate(lsrc, LayerFile)
                resolved.append((LayerConfig(name=lf.name, description=lf.description, terms=lf.terms), lsrc, ()))
        else:
            resolved.append((entry, src, ("layers", i)))
    issues.raise_if_any()
    keep = None if layers is None else set(layers)
    if keep is not None:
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
                issues.at(lsrc, kp, f"duplicate term name {t.name!r}", "term names must be unique in a behaviour")
            names[t.name] = (lsrc, (*lkp, "terms", j))
    if cfg.objective is not None:
        names.setdefault(cfg.objective.name, (src, ("objective",)))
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
                src, ("overrides", name), f"no term named {name!r}", unknown_name_hint(name, list(names), what="terms")
            )
    issues.raise_if_any()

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
    issues.raise_if_any()
    out = cfg.model_copy(update={"layers": layers_out, "objective": objective, "disable": [], "overrides": {}})
    return LoadedBehavior(out, path, layer_names)


def _validate_params(model, params: dict, tsrc: Source, tkp: KeyPath, osrc: Source, okp: KeyPath, over: dict):
    """Validate merged params; failures are reported where the offending keys were written (the term, or
    the behaviour's ``overrides`` entry when every offending key comes from there)."""
    try:
        model.model_validate(params)
    except ValidationError as exc:
        from_overrides = all(e["loc"] and e["loc"][0] in over for e in exc.errors())
        src, kp = (osrc, okp) if from_overrides else (tsrc, tkp)
        raise ConfigError(issues_from_validation_error(src, model, exc, keypath_prefix=kp)) from None


def load_scene(path: str | Path, sets: Sequence[str] = ()) -> tuple[SceneConfig, Source]:
    src = load_source(path)
    if sets:
        src = src.with_overrides(list(sets))
    return validate(src, SceneConfig), src
