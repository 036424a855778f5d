"""``--set key.path=value`` command-line overrides.

Syntax (``parse_set``)::

    KEYPATH=VALUE
    KEYPATH := KEY ( "." KEY | "[" INDEX "]" | '["' QUOTED-KEY '"]' )*

* ``KEY`` is a mapping key (any characters except whitespace and ``. [ ] " ' =``); keys containing those
  characters are written ``["odd.key"]``.
* ``INDEX`` is an integer list index; negative indices count from the end (``terms[-1]``).
  Selecting list items by name (``terms.goal``) is NOT supported - use the index (the error for
  ``terms.goal`` tells you which index has ``name: goal``).
* ``VALUE`` is parsed as YAML with a safe loader: ``3`` -> int, ``2.5`` -> float, ``true`` -> bool,
  ``[1, 2]`` -> list, ``{a: 1}`` -> mapping, ``foo`` -> string, empty -> null.  Quote to force a string:
  ``--set name='"3"'``.

Examples::

    --set layers[0].terms[1].params.k_b=30
    --set sim.dt=0.002 --set report.plots=[success,path]

``apply_overrides`` sets values on a copy of the data, creating missing mapping keys on the way; it fails
(with the keypath and a hint listing what exists at the failing level) when a step cannot be taken:
indexing a list past its end, indexing a mapping with ``[i]``, using a key on a list, or descending into
a scalar.  Errors and positions of overridden values are reported as ``--set:N:COL`` (the *origin*; ``N`` counts
the ``--set`` options from 1, ``COL`` is the column in that option: of the key path, or of the value).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

import yaml

from .errors import ConfigError, Issue, KeyPath, KeyPathSyntaxError, as_keypath, format_keypath
from .source import Override, PositionLoader, S, _LimitError

__all__ = ["apply_overrides", "parse_set", "with_overrides"]

_MISSING: Any = object()


_KEY_TEXT = re.compile(r'(?:\["(?:\\.|[^"\\])*"?|[^=])*')


def _key_end(expr: str) -> int:
    """Where the key path of ``KEY.PATH=VALUE`` ends: at the first ``=`` outside a ``["quoted key"]``, else at the
    end."""
    m = _KEY_TEXT.match(expr)
    return m.end() if m else 0


def parse_set(expr: str, *, origin: str = "--set", line: int = 1) -> tuple[KeyPath, Any]:
    """``"layers[0].terms[1].params.k_b=30"`` -> ``(("layers", 0, "terms", 1, "params", "k_b"), 30)``.

    Raises :class:`ConfigError` (at ``ORIGIN:LINE:COL``, COL = column inside ``expr``) for a missing ``=``,
    a malformed key path, or a value that is not valid YAML or over the loader's limits.
    """
    eq = _key_end(expr)
    if eq == len(expr):
        hint = "example: --set layers[0].terms[1].params.k_b=30"
        raise ConfigError(Issue(origin, line, 1, expr.strip(), f"expected KEY.PATH=VALUE, got {expr!r}", hint))
    raw_key, raw_value = expr[:eq], expr[eq + 1 :]
    key_text = raw_key.strip()
    try:
        keypath = as_keypath(key_text) if key_text else ()
    except KeyPathSyntaxError as exc:
        col = len(raw_key) - len(raw_key.lstrip()) + exc.offset + 1
        hint = "use dots for keys and [N] for list items, e.g. layers[0].terms[1].params.k_b"
        raise ConfigError(Issue(origin, line, col, key_text, f"bad key path: {exc}", hint)) from None
    if not keypath:
        message, hint = f"missing key path before '=' in {expr!r}", "example: --set sim.dt=0.002"
        raise ConfigError(Issue(origin, line, 1, "", message, hint))
    try:
        value = yaml.load(raw_value, Loader=PositionLoader) if raw_value.strip() else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        col = eq + 2 + (mark.column if mark is not None and mark.line == 0 else 0)
        if isinstance(exc, _LimitError):
            message, hint = exc.problem, exc.hint
        else:
            message = f"value is not valid YAML: {exc.problem}"
            hint = "quote the value if it is meant as text, e.g. --set name='\"a: b\"'"
        raise ConfigError(Issue(origin, line, col, format_keypath(keypath), message, hint)) from None
    except yaml.YAMLError as exc:
        message = f"value is not valid YAML: {exc}"
        raise ConfigError(Issue(origin, line, eq + 2, format_keypath(keypath), message, None)) from None
    return keypath, value


def _plain_copy(obj: Any, _active: frozenset[int] = frozenset()) -> Any:
    """Deep copy of dicts/lists that does NOT preserve sharing (YAML aliases become independent copies,
    so overriding one place does not silently change another)."""
    if isinstance(obj, (dict, list)):
        if id(obj) in _active:  # recursive alias: keep the reference
            return obj
        active = _active | {id(obj)}
        if isinstance(obj, dict):
            return {k: _plain_copy(v, active) for k, v in obj.items()}
        return [_plain_copy(v, active) for v in obj]
    return obj


def _keys_text(container: Any) -> str:
    if isinstance(container, dict):
        keys = [str(k) for k in container]
        if not keys:
            return "the mapping is empty"
        shown = ", ".join(keys[:20]) + (", ..." if len(keys) > 20 else "")
        return f"existing keys: {shown}"
    if isinstance(container, list):
        return f"valid indices: 0..{len(container) - 1}" if container else "the list is empty"
    return ""


def _where(kp: KeyPath) -> str:
    return format_keypath(kp) if kp else "the top level"


def _kind(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"a boolean ({'true' if v else 'false'})"
    if isinstance(v, (int, float)):
        return f"a number ({v!r})"
    if isinstance(v, str):
        return f"a string ({v[:40]!r})"
    return f"a {type(v).__name__}"


def _named_items_hint(items: list[Any], name: Any, here: KeyPath) -> str:
    labelled = []
    match = None
    for i, item in enumerate(items):
        label = item.get("name") if isinstance(item, dict) else None
        if label is not None:
            labelled.append(f"{i} ({label})")
            if label == name and match is None:
                match = i
    listing = f"items: {', '.join(labelled[:20])}" if labelled else _keys_text(items)
    if match is not None:
        return f"did you mean {format_keypath((*here, match))}? {listing}"
    return listing


def _set_one(root: dict[str, Any], keypath: KeyPath, value: Any, origin: str, line: int = 1) -> KeyPath:
    """Set ``keypath`` in ``root`` in place; returns the keypath with negative indices normalised, cut after
    the first key it had to create (everything from there on is the override's)."""
    shown = format_keypath(keypath)
    created: int | None = None

    def fail(message: str, hint: str | None) -> ConfigError:
        return ConfigError(Issue(origin, line, 1, shown, message, hint))

    cur: Any = root
    parent: Any = None
    norm: list[Any] = []
    for i, part in enumerate(keypath):
        here = tuple(norm)
        last = i == len(keypath) - 1
        nxt_part = None if last else keypath[i + 1]
        if isinstance(cur, dict):
            if isinstance(part, int) and not isinstance(part, bool) and part not in cur:
                raise fail(f"{_where(here)} is a mapping, not a list: cannot use [{part}]", _keys_text(cur))
            key, child = part, cur.get(part, _MISSING)
            if created is None and child is _MISSING:
                created = len(norm) + 1
            if not last and (child is _MISSING or child is None):
                if isinstance(nxt_part, int):
                    what = "does not exist" if child is _MISSING else "is empty (null)"
                    raise fail(
                        f"{_where((*here, part))} {what}, so it cannot be indexed with [{nxt_part}]",
                        f"{_keys_text(cur)}; to create a list, set it whole: "
                        f"{origin} {format_keypath((*here, part))}=[...]",
                    )
                child = _MISSING
        elif isinstance(cur, list):
            if not isinstance(part, int) or isinstance(part, bool):
                raise fail(
                    f"{_where(here)} is a list: select an item by index, e.g. "
                    f"{format_keypath((*here, 0))} (selecting by name is not supported)",
                    _named_items_hint(cur, part, here),
                )
            n = len(cur)
            if not -n <= part < n:
                raise fail(
                    f"index {part} is out of range for {_where(here)} ({n} item{'' if n == 1 else 's'})",
                    f"{_keys_text(cur)}; to replace the whole list use {origin} {format_keypath(here)}=[...]",
                )
            key = part % n
            child = _MISSING if cur[key] is None and isinstance(nxt_part, str) else cur[key]
        else:
            hint = _keys_text(parent) if parent is not None else None
            if hint and here:
                hint = f"at {_where(here[:-1])}: {hint}"
            raise fail(
                f"cannot set {format_keypath((*here, part))}: {_where(here)} is {_kind(cur)}, not a mapping or a list",
                hint,
            )
        norm.append(key)
        if last:
            cur[key] = value
            break
        if child is _MISSING:  # a mapping to create (where nothing, or null, is)
            child = cur[key] = {}
            created = len(norm) + 1 if created is None else created
        parent, cur = cur, child
    return tuple(norm[:created])


def _apply_overrides(
    data: Any, overrides: Iterable[Any], *, origin: str = "--set"
) -> tuple[Any, list[tuple[KeyPath, int, int]]]:
    """The overridden copy of ``data`` and, per override, ``(keypath, N, column of its value)``."""
    if not isinstance(data, dict):
        raise ConfigError(Issue(origin, 1, 1, "", "overrides need a mapping at the top level", None))
    new = _plain_copy(data)
    issues: list[Issue] = []
    touched: list[tuple[KeyPath, int, int]] = []
    for n, item in enumerate(overrides, start=1):
        try:
            col = 1
            if isinstance(item, str):
                keypath, value = parse_set(item, origin=origin, line=n)
                col = _key_end(item) + 2
            else:
                raw_kp, value = item
                keypath = as_keypath(raw_kp)
                if not keypath:
                    raise ConfigError(Issue(origin, n, 1, "", "empty key path", None))
            touched.append((_set_one(new, keypath, _plain_copy(value), origin, n), n, col))
        except KeyPathSyntaxError as exc:
            issues.append(Issue(origin, n, exc.offset + 1, str(item[0]), f"bad key path: {exc}", None))
        except ConfigError as err:
            issues.extend(err.issues)
    if issues:
        raise ConfigError(issues)
    return new, touched


def apply_overrides(data: Any, overrides: Iterable[Any], *, origin: str = "--set") -> Any:
    """Return a copy of ``data`` with ``overrides`` applied (``"k.path=value"`` strings from ``--set`` or
    ``(keypath, value)`` pairs; keypath as tuple or string).  All failing overrides are reported together
    in one :class:`ConfigError` at ``ORIGIN:N:COL``.  ``data`` itself is not modified."""
    return _apply_overrides(data, overrides, origin=origin)[0]


def with_overrides(source: S, overrides: Iterable[Any], *, origin: str = "--set") -> S:
    """``source`` (of whatever :class:`~.source.Source` kind) with ``--set`` style overrides applied: the data
    replaced, and the overridden values (and everything below them) positioned at ``ORIGIN:N:COL``."""
    data, touched = _apply_overrides(source.data, overrides, origin=origin)
    owners = dict(source.owners)
    for kp, n, col in touched:  # the option now writes everything at and below kp
        owners = {k: v for k, v in owners.items() if k[: len(kp)] != kp}
        owners[kp] = Override(origin, n, col)
    return replace(source, data=data, owners=owners)
