"""JSON Schemas of the four file kinds, generated from the pydantic models (``fabricctl schema``).

An editor's YAML language server reads them for completion, hover text and inline errors::

    # yaml-language-server: $schema=../schemas/behavior.schema.json

Beyond what pydantic emits, a term's ``type`` is an enum of the registered term types and its ``params``
follow that type's parameter model (an ``if type == T then params: <T's Params>`` rule per type), so a
misspelt parameter of a ``circle_repulsion`` term is flagged in the editor as it is by ``fabricctl validate``.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from fabricctl.config.behavior import BehaviorConfig, LayerFile
from fabricctl.config.scene import SceneConfig
from fabricctl.robots.description import RobotFile
from fabricctl.terms import REGISTRY

__all__ = ["KINDS", "all_schemas", "schema_for", "write_schemas"]

DRAFT = "https://json-schema.org/draft/2020-12/schema"
_MODELS: dict[str, type[BaseModel]] = {"behavior": BehaviorConfig, "layer": LayerFile, "scene": SceneConfig,
                                       "robot": RobotFile}  # fmt: skip
KINDS = tuple(_MODELS)
_GENERATED = "Generated from the fabricctl models by `fabricctl schema --out behaviors/schemas`; do not edit."


def _term_params(defs: dict[str, Any]) -> list[dict[str, Any]]:
    """Add every term type's params model to ``defs``; the ``if type == T then params`` rules."""
    rules = []
    for name in sorted(REGISTRY):
        params = REGISTRY[name].Params.model_json_schema(ref_template="#/$defs/{model}")
        defs.update(params.pop("$defs", {}))
        key = f"params.{name}"
        params["title"] = f"params of {name}"
        doc = (REGISTRY[name].__doc__ or "").strip()
        if doc:
            params.setdefault("description", doc.splitlines()[0])
        defs[key] = params
        rules.append(
            {
                "if": {"properties": {"type": {"const": name}}, "required": ["type"]},
                "then": {"properties": {"params": {"$ref": f"#/$defs/{key}"}}},
            }
        )
    return rules


def schema_for(kind: str) -> dict[str, Any]:
    """The JSON Schema of one file kind: ``behavior``, ``layer``, ``scene`` or ``robot``."""
    if kind not in _MODELS:
        raise ValueError(f"unknown schema kind {kind!r}; one of {', '.join(KINDS)}")
    schema = copy.deepcopy(_MODELS[kind].model_json_schema(ref_template="#/$defs/{model}"))
    defs = schema.setdefault("$defs", {})
    if "TermConfig" in defs:
        term = defs["TermConfig"]
        term["properties"]["type"] = {
            "type": "string",
            "enum": sorted(REGISTRY),
            "title": "Type",
            "description": term["properties"]["type"].get("description", "term type"),
        }
        term["allOf"] = _term_params(defs)
    if kind == "behavior":  # resolved by the loader before validation, so not a model field
        schema["properties"]["extends"] = {
            "type": "string",
            "title": "Extends",
            "description": "behaviour file to deep-merge this one over (relative to this file)",
        }
        schema = _with_extends(schema)
    schema.pop("title", None)
    text = (schema.pop("description", None) or "").strip()
    return {
        "$schema": DRAFT,
        "title": f"fabricctl {'behaviour' if kind == 'behavior' else kind} file",
        "description": f"{text}\n\n{_GENERATED}" if text else _GENERATED,
        **schema,
    }


def _with_extends(schema: dict[str, Any]) -> dict[str, Any]:
    """A file with ``extends:`` is merged over its base before validation, so it may be partial: every key
    optional (also inside ``execution`` and terms, whose ``law``/``type`` may come from the base)."""
    defs = schema.pop("$defs")
    top = {k: v for k, v in schema.items() if k not in ("title", "description")}
    partial_defs = {f"partial.{name}": _partial(d) for name, d in defs.items()}
    return {
        "title": schema.get("title"),
        "description": schema.get("description"),
        "$defs": {**defs, **partial_defs},
        "type": "object",
        "if": {"required": ["extends"]},
        "then": _partial(top),
        "else": top,
    }


def _partial(node: Any) -> Any:
    if isinstance(node, list):
        return [_partial(x) for x in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for k, v in node.items():
        if k == "required" and isinstance(v, list):
            continue
        if k == "$ref" and isinstance(v, str) and v.startswith("#/$defs/") and not v.startswith("#/$defs/params."):
            out[k] = "#/$defs/partial." + v[len("#/$defs/") :]
        elif k == "oneOf":  # discriminated unions: without their tag, several members may match
            out["anyOf"] = _partial(v)
        elif k == "discriminator":
            continue
        elif k in ("if", "properties", "$defs"):
            out[k] = v if k == "if" else {name: _partial(x) for name, x in v.items()}
        else:
            out[k] = _partial(v)
    return out


def all_schemas() -> dict[str, dict[str, Any]]:
    return {kind: schema_for(kind) for kind in KINDS}


def write_schemas(out_dir: str | Path) -> list[Path]:
    """Write ``<kind>.schema.json`` for every kind into ``out_dir``; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind, schema in all_schemas().items():
        path = out / f"{kind}.schema.json"
        path.write_text(dumps(schema), encoding="utf-8")
        paths.append(path)
    return paths


def dumps(schema: dict[str, Any]) -> str:
    """The on-disk text of a schema (stable, so the shipped files can be compared with the models); strict
    JSON: keywords with a non-finite number (e.g. ``default: inf``) are left out."""
    return json.dumps(_finite(schema), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _finite(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: _finite(v) for k, v in node.items() if not (isinstance(v, float) and not math.isfinite(v))}
    if isinstance(node, list):
        return [_finite(v) for v in node if not (isinstance(v, float) and not math.isfinite(v))]
    return node
