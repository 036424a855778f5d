"""``fabricctl terms``: every term type and execution law with its parameters — type, range, default, unit and
description — read off the same pydantic models the loader validates with."""

from __future__ import annotations

import re
import sys
from typing import get_args

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined
from rich.table import Table

from fabricctl.config.behavior import DampingConfig, EnergizedConfig, SpeedControlConfig
from fabricctl.terms import REGISTRY

_UNIT = re.compile(r"\((m|s|rad|1/s|m/s|rad/s)\)")
_BOUNDS = (("gt", "> {}"), ("ge", "≥ {}"), ("lt", "< {}"), ("le", "≤ {}"))


def _range(field: FieldInfo) -> str:
    parts = [fmt.format(getattr(m, attr)) for m in field.metadata for attr, fmt in _BOUNDS if hasattr(m, attr)]
    return ", ".join(parts) or "-"


def _type(field: FieldInfo) -> str:
    a = field.annotation
    text = str(a) if get_args(a) or not hasattr(a, "__name__") else a.__name__
    return text.replace("typing.", "").replace("NoneType", "None")


def _default(field: FieldInfo) -> str:
    if field.default is PydanticUndefined:
        return "required"
    return "-" if field.default is None else str(field.default)


def parameter_table(title: str, model: type[BaseModel], skip: tuple[str, ...] = ()) -> Table:
    """One row per field of ``model``: name, type, range, default, unit (from a ``(unit)`` in its description)
    and description."""
    t = Table(title=title, title_justify="left", show_lines=False)
    for col in ("parameter", "type", "range", "default", "unit", "description"):
        t.add_column(col, overflow="fold")
    for name, field in model.model_fields.items():
        if name in skip:
            continue
        desc = field.description or ""
        unit = _UNIT.search(desc)
        t.add_row(name, _type(field), _range(field), _default(field), unit.group(1) if unit else "-", desc)
    return t


def _summary(cls: type) -> str:
    """The first paragraph of the docstring of the module that defines ``cls``."""
    doc = (sys.modules[cls.__module__].__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split())


def terms_tables(only: str | None = None) -> list[Table]:
    """A table per term type (``type:``) and per execution law (``execution.law``); ``only`` picks one."""
    laws = {m.model_fields["law"].annotation.__args__[0]: m for m in (SpeedControlConfig, DampingConfig,
                                                                        EnergizedConfig)}
    known = [*sorted(REGISTRY), *laws]
    if only is not None and only not in known:
        raise ValueError(f"unknown term type or execution law {only!r}; one of {', '.join(known)}")
    tables = []
    for name in sorted(REGISTRY):
        if only in (None, name):
            cls = REGISTRY[name]
            tables.append(parameter_table(f"term type {name} ({cls.role}) — {_summary(cls)}", cls.Params))
    for name, model in laws.items():
        if only in (None, name):
            tables.append(parameter_table(f"execution law {name} — {' '.join((model.__doc__ or '').split())}", model,
                                          skip=("law",)))
    return tables
