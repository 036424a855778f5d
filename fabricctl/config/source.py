"""A configuration file in one pass: read, parse with positions, validate, errors at their ``FILE:LINE:COL``.

:func:`load_source` reads a file (a regular file, at most :func:`max_file_mb`) and parses it with :class:`FastLoader`
(libyaml's parser under PyYAML's safe composer and constructor: no python tags, no code execution; a text it cannot
read is read again by the pure-Python :class:`PositionLoader`, the reference, for the error it reports) into a
:class:`Source`: the plain data (dicts / lists / scalars) and, from the composed nodes' marks, ``keypath -> (line,
col)`` (1-based) of every mapping key, value and sequence item. :func:`validate` checks it against a pydantic model:
each error's ``loc`` is followed through the model's annotations onto the data's keys (:func:`_place`) and becomes
an :class:`Issue` there, with a hint.
"""

from __future__ import annotations

import collections.abc as cabc
import errno
import os
import re
import stat
import types
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from pydantic.fields import FieldInfo
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from .errors import (
    ConfigError,
    Issue,
    KeyPart,
    KeyPath,
    Where,
    as_keypath,
    format_keypath,
    suggest,
    unknown_name_hint,
)

__all__ = [
    "FiniteFloat",
    "PositionLoader",
    "Source",
    "StrictModel",
    "issues_from_validation_error",
    "load_source",
    "validate",
]

Pos = tuple[int, int]
_MERGE_TAG = "tag:yaml.org,2002:merge"
_MISSING: Any = object()


class _DuplicateKeyError(yaml.constructor.ConstructorError):
    def __init__(self, key: Any, first: yaml.Mark, second: yaml.Mark, mapping: yaml.Mark):
        super().__init__(
            "while constructing a mapping",
            mapping,
            f"duplicate key {key!r} (first defined at line {first.line + 1}, column {first.column + 1})",
            second,
        )
        self.key = key
        self.first = first


MAX_NODES = 20_000
"""Nodes a document may have with every alias expanded (a "billion laughs" bomb stops here)."""
MAX_DEPTH = 100
"""Nesting depth of mappings and lists."""
MAX_FILE_MB = 2.0
"""Largest file read, unless ``FABRICCTL_MAX_FILE_MB`` says otherwise."""


def max_file_mb() -> float:
    try:
        return float(os.environ.get("FABRICCTL_MAX_FILE_MB", MAX_FILE_MB))
    except ValueError:
        return MAX_FILE_MB


def _too_big(size: int) -> tuple[str, str]:
    return (
        f"file is {size / 2**20:.4g} MB, over the limit of {max_file_mb():g} MB",
        "set FABRICCTL_MAX_FILE_MB to a larger value to read it",
    )


class _LimitError(yaml.MarkedYAMLError):
    """A document over one of the limits above (raised while composing, before anything is built)."""

    def __init__(self, problem: str, mark: yaml.Mark, hint: str):
        super().__init__(problem=problem, problem_mark=mark)
        self.hint = hint


class _Checks:
    """What the loaders add to YAML's composer and constructor: duplicate mapping keys are rejected (error at the
    second occurrence), and so are documents over :data:`MAX_NODES` (aliases counted expanded) or
    :data:`MAX_DEPTH`, as soon as the composer gets there."""

    def _start_checks(self) -> None:
        self._dup_checked: set[int] = set()
        self._nodes = 0  # nodes so far, aliases expanded
        self._depth = 0
        self._sizes: dict[int, int] = {}  # anchored node -> its size expanded

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            node = super().compose_node(parent, index)
            self._nodes += self._sizes.get(id(node), 1)
            if self._nodes > MAX_NODES:
                raise _LimitError(
                    f"alias expansion exceeds {MAX_NODES} nodes",
                    event.start_mark,
                    "each '*alias' copies its anchor: nested aliases multiply (a YAML bomb); write the values out",
                )
            return node
        self._depth += 1
        self._nodes += 1
        if self._depth > MAX_DEPTH:
            raise _LimitError(
                f"nesting deeper than {MAX_DEPTH} levels", event.start_mark, "flatten the nested lists / mappings"
            )
        if self._nodes > MAX_NODES:
            raise _LimitError(f"more than {MAX_NODES} values", event.start_mark, "split the file or shorten it")
        start = self._nodes
        node = super().compose_node(parent, index)
        self._depth -= 1
        if getattr(event, "anchor", None):
            self._sizes[id(node)] = self._nodes - start + 1
        return node

    def flatten_mapping(self, node: MappingNode) -> None:
        # Checked here (before merge keys are expanded in place) so "<<: *base" followed by an explicit
        # override of a merged key is allowed, while a key written twice in the same mapping is not.
        if id(node) not in self._dup_checked:
            self._dup_checked.add(id(node))
            seen: dict[Any, yaml.Mark] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG or not isinstance(key_node, ScalarNode):
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    if key in seen:
                        raise _DuplicateKeyError(key, seen[key], key_node.start_mark, node.start_mark)
                except TypeError:  # unhashable: the base constructor reports it
                    continue
                seen[key] = key_node.start_mark
        super().flatten_mapping(node)


class PositionLoader(_Checks, yaml.SafeLoader):
    """``yaml.SafeLoader`` (pure Python) with :class:`_Checks`: the reference loader, whose messages every
    error reports. Positions are collected after construction by :func:`_collect_positions`."""

    def __init__(self, stream: Any):
        super().__init__(stream)
        self._start_checks()


try:
    from yaml._yaml import CParser as _CParser
except ImportError:  # PyYAML without libyaml: the pure-Python loader alone
    _CParser = None


if _CParser is not None:

    class FastLoader(_Checks, yaml.composer.Composer, yaml.constructor.SafeConstructor, yaml.resolver.Resolver,
                     _CParser):  # fmt: skip
        """:class:`PositionLoader` on libyaml's scanner and parser: the same composer (in Python, so the checks
        see every event), constructor and resolver, on events with the same marks, at C speed."""

        def __init__(self, stream: Any):
            _CParser.__init__(self, stream)
            yaml.composer.Composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)
            self._start_checks()
            self._text = stream if isinstance(stream, str) else ""
            """The text (for :meth:`compose_scalar_node`'s marks)."""

        def compose_scalar_node(self, anchor: Any) -> Node:
            node = super().compose_scalar_node(anchor)
            i = j = node.start_mark.index
            if node.value == "" and not node.style and self._text[i : i + 1] in (",", "]", "}"):
                # an empty value in a flow collection: libyaml marks the next token, PyYAML the end of its ':'
                while j > 0 and self._text[j - 1] in " \r\n":
                    j -= 1
                if j < i and self._text[j - 1] == ":":
                    gap = self._text[j:i]
                    line = node.start_mark.line - (gap.count("\n") + gap.count("\r") - gap.count("\r\n"))
                    col = j - (max(self._text.rfind("\n", 0, j), self._text.rfind("\r", 0, j)) + 1)
                    node.start_mark = node.end_mark = yaml.Mark(node.start_mark.name, j, line, col, None, None)
            return node

else:  # pragma: no cover
    FastLoader = None


def _pos(mark: yaml.Mark) -> Pos:
    return (mark.line + 1, mark.column + 1)


def _collect_positions(
    loader: Any, root: Node
) -> tuple[dict[KeyPath, Pos], dict[KeyPath, Pos], set[KeyPath]]:
    """Walk the (already constructed, merge-flattened) node tree.

    Returns (key positions, value positions, keypaths whose value is a collection).
    """
    key_pos: dict[KeyPath, Pos] = {(): _pos(root.start_mark)}
    val_pos: dict[KeyPath, Pos] = {(): _pos(root.start_mark)}
    collections: set[KeyPath] = set()
    active: set[int] = set()  # guards recursive aliases (&a [*a])

    def walk(node: Node, kp: KeyPath) -> None:
        if isinstance(node, ScalarNode) or id(node) in active:
            return
        collections.add(kp)
        active.add(id(node))
        if isinstance(node, MappingNode):
            for key_node, value_node in node.value:
                if not isinstance(key_node, ScalarNode):
                    continue
                try:
                    key = loader.construct_object(key_node, deep=True)
                    hash(key)
                except Exception:  # noqa: BLE001 - odd keys just get no position
                    continue
                child = (*kp, key)
                key_pos[child] = _pos(key_node.start_mark)
                val_pos[child] = _pos(value_node.start_mark)
                walk(value_node, child)
        elif isinstance(node, SequenceNode):
            for i, item in enumerate(node.value):
                child = (*kp, i)
                key_pos[child] = val_pos[child] = _pos(item.start_mark)
                walk(item, child)
        active.discard(id(node))

    walk(root, ())
    return key_pos, val_pos, collections


_REFERENCE_ONLY = re.compile(yaml.reader.Reader.NON_PRINTABLE.pattern + "|[\t?]")
"""Characters of a text only the reference loader reads (libyaml reads them differently): those PyYAML's reader
refuses, tabs (libyaml takes them as separating white space where PyYAML refuses them) and ``?`` (libyaml takes
``a?b`` as a plain scalar in a flow collection, PyYAML refuses it)."""


def _parse(loader_cls: type, name: str, text: str) -> tuple[Node, Any, tuple]:
    """``(root node, data, positions)`` of a one-document YAML ``text``; an empty document, or one that is not a
    mapping, is an error."""
    loader = loader_cls(text)
    try:
        hint = "expected a YAML mapping of 'key: value' entries at the top level"
        if (root := loader.get_single_node()) is None:
            raise ConfigError(Issue(name, 1, 1, "", "file is empty", hint))
        if (data := loader.construct_document(root)) is None:
            empty = "file is empty (the document has no content)"
            raise ConfigError(Issue(name, *_pos(root.start_mark), "", empty, hint))
        if not isinstance(data, dict):
            kind = "a list" if isinstance(data, list) else f"a single value ({_short(data, 30)})"
            raise ConfigError(
                Issue(
                    name,
                    *_pos(root.start_mark),
                    "",
                    f"top level must be a mapping of 'key: value' entries, found {kind}",
                    "the file should consist of 'key: value' lines, not start with '-' or a bare value",
                )
            )
        return root, data, _collect_positions(loader, root)
    finally:
        loader.dispose()


@dataclass(frozen=True)
class Override:
    """Where a value given on the command line is written: ``ORIGIN:N:COL``, the N-th option (``--set``) and the
    column of its value (of its key path, for a key)."""

    origin: str
    n: int
    col: int

    def locate(self, keypath: Any, *, where: Where = "auto") -> tuple[str, int, int]:
        return self.origin, self.n, 1 if where == "key" else self.col


@dataclass
class Source:
    """A parsed YAML file: ``data`` (plain python) + positions.

    ``path``    the file (``Path``); ``name`` is ``str(path)`` as used in messages.
    ``owners``  keypath -> where the value there (and everything below it) is written, when not in this file:
                the base file of an ``extends`` chain, or an :class:`Override` (``--set``); the deepest
                keypath at or above a keypath decides.
    """

    path: Path
    data: Any
    text: str = ""
    key_positions: dict[KeyPath, Pos] = field(default_factory=dict, repr=False)
    value_positions: dict[KeyPath, Pos] = field(default_factory=dict, repr=False)
    collection_paths: set[KeyPath] = field(default_factory=set, repr=False)
    owners: dict[KeyPath, Source | Override] = field(default_factory=dict, repr=False)

    @classmethod
    def from_string(cls, text: str, path: str | os.PathLike[str] = "<string>") -> Source:
        """Parse YAML ``text`` as if it were the file ``path`` (same checks as :func:`load_source`)."""
        name = str(path)
        try:
            if FastLoader is not None and not _REFERENCE_ONLY.search(text):
                try:
                    _, data, positions = _parse(FastLoader, name, text)
                    return cls(Path(path), data, text, *positions)
                except _LimitError:  # the composer's own check, at the same node mark: no second parse
                    raise
                except yaml.YAMLError:  # reported as the reference loader reports it, below
                    pass
            _, data, positions = _parse(PositionLoader, name, text)
        except yaml.MarkedYAMLError as exc:
            raise ConfigError(_yaml_issue(name, exc, text)) from None
        except yaml.YAMLError as exc:  # e.g. ReaderError (control characters)
            line = col = 0
            if isinstance(pos := getattr(exc, "position", None), int):
                line, col = text.count("\n", 0, pos) + 1, pos - text.rfind("\n", 0, pos)
            reason = getattr(exc, "reason", None) or str(exc).splitlines()[0]
            char = getattr(exc, "character", None)
            what = f"character #x{char:04x}: {reason}" if isinstance(char, int) else reason
            raise ConfigError(
                Issue(name, line, col, "", f"invalid YAML: {what}", "remove control characters from the file")
            ) from None
        return cls(Path(path), data, text, *positions)

    @property
    def name(self) -> str:
        return str(self.path)

    def get(self, keypath: KeyPath | Sequence[KeyPart] | str, default: Any = _MISSING) -> Any:
        """Value at ``keypath`` (``KeyError`` if absent and no default)."""
        cur = self.data
        for part in as_keypath(keypath):
            if isinstance(cur, dict) and part in cur:
                cur = cur[part]
            elif isinstance(cur, list) and isinstance(part, int) and not isinstance(part, bool) and (
                -len(cur) <= part < len(cur)
            ):
                cur = cur[part]
            elif default is _MISSING:
                raise KeyError(format_keypath(as_keypath(keypath)))
            else:
                return default
        return cur

    def owner(self, keypath: KeyPath, kind: type = object) -> Any:
        """What writes ``keypath`` (an entry of :attr:`owners` of type ``kind``, else this file)."""
        for n in range(len(keypath), -1, -1):
            if isinstance(o := self.owners.get(keypath[:n]), kind) and o is not None:
                return o
        return self

    def origin_of(self, keypath: KeyPath | Sequence[KeyPart] | str) -> str | None:
        """The override origin (``"--set"``) if ``keypath`` lies in an overridden value, else ``None``."""
        o = self.owner(as_keypath(keypath))
        return o.origin if isinstance(o, Override) else None

    def position(self, keypath: KeyPath | Sequence[KeyPart] | str) -> Pos:
        """(line, col) where the entry at ``keypath`` is written: its key for mapping entries, the item
        start for list items.  Falls back to the nearest existing parent."""
        kp = as_keypath(keypath)
        return next((p for n in range(len(kp), -1, -1) if (p := self.key_positions.get(kp[:n]))), (1, 1))

    def value_position(self, keypath: KeyPath | Sequence[KeyPart] | str) -> Pos:
        """(line, col) of the start of the value at ``keypath``; for a keypath that does not exist, the
        position (key) of the nearest existing parent."""
        kp = as_keypath(keypath)
        return self.value_positions.get(kp) or self.position(kp)

    def locate(self, keypath: KeyPath | Sequence[KeyPart] | str, *, where: Where = "auto") -> tuple[str, int, int]:
        """(file-or-origin, line, col) for messages.  ``where``: ``"key"``, ``"value"`` or ``"auto"``
        (value position for scalars, key position for mappings / lists / missing keys)."""
        kp = as_keypath(keypath)
        if (o := self.owner(kp)) is not self:
            return o.locate(kp, where=where)
        if where == "auto":
            where = "value" if kp in self.value_positions and kp not in self.collection_paths else "key"
        return self.name, *(self.position(kp) if where == "key" else self.value_position(kp))


# ------------------------------------------------------------------------------------------ file loading


Named = tuple[Source, KeyPath, str, str]
"""Where a file is named: the file naming it, the key, what the file is (``"layer file"``), a hint if it is missing."""


def check_file(path: str | os.PathLike[str], named: Named | None = None) -> None:
    """:func:`file_problem` of ``path`` raised as a :class:`ConfigError`: where ``named`` names the file (a
    URDF, a mesh, a layer file …), else at the file."""
    problem = file_problem(path)
    if problem is None:
        return
    if named is None:
        raise ConfigError(Issue(str(path), 0, 0, "", *problem))
    src, kp, what, hint = named
    msg, why = problem
    text = f"{what} not found: {path}" if msg == "file not found" else f"{what} {path}: {msg}"
    raise ConfigError.at(src, kp, text, hint if msg == "file not found" else why)


def load_source(path: str | os.PathLike[str], named: Named | None = None) -> Source:
    """Read and parse the YAML file at ``path`` (``named``: where another file names it, for a file that cannot
    be read).

    Raises :class:`ConfigError` for: a file that is missing, not a regular file, a symlink loop, larger than
    :func:`max_file_mb` or unreadable; YAML syntax errors (position from the parser), duplicate keys (at the
    second occurrence), documents over :data:`MAX_NODES` / :data:`MAX_DEPTH`, an empty file, a top level that
    is not a mapping.
    """
    return Source.from_string(read_text(path, named), Path(path))


_KINDS = {stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device", stat.S_IFBLK: "a block device"}


def file_problem(path: str | os.PathLike[str]) -> tuple[str, str | None] | None:
    """``(message, hint)`` if ``path`` cannot be read as a configuration file, else ``None``; decided with
    ``stat`` alone, so a FIFO or a device is never opened."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return "file not found", _missing_file_hint(p)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "symlink loop: the link leads back to itself", "point the link at a file"
        return f"cannot read file: {exc.strerror or exc}", None
    if stat.S_ISDIR(st.st_mode):
        yamls = sorted(x.name for x in p.glob("*.y*ml"))
        return "is a directory, not a file", f"YAML files in it: {', '.join(yamls)}" if yamls else "give a .yaml file"
    if not stat.S_ISREG(st.st_mode):
        kind = _KINDS.get(stat.S_IFMT(st.st_mode), "a socket or other special file")
        return f"is {kind}, not a regular file", "give the path of a .yaml file"
    if st.st_size > max_file_mb() * 2**20:
        return _too_big(st.st_size)
    return None


def read_text(path: str | os.PathLike[str], named: Named | None = None) -> str:
    """The UTF-8 text of a configuration file, after :func:`file_problem`'s checks (raised as ConfigError, where
    ``named`` names the file if given); at most :func:`max_file_mb` are read, whatever the file does meanwhile."""
    name = str(path)
    check_file(path, named)
    limit = int(max_file_mb() * 2**20)
    try:
        with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)), "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):  # replaced since the check
                raise ConfigError(Issue(name, 0, 0, "", "is not a regular file", "give the path of a .yaml file"))
            data = f.read(limit + 1)  # reads until limit + 1 bytes or the end
    except OSError as exc:
        raise ConfigError(Issue(name, 0, 0, "", f"cannot read file: {exc.strerror or exc}", None)) from None
    if len(data) > limit:
        raise ConfigError(Issue(name, 0, 0, "", *_too_big(len(data))))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            Issue(name, 0, 0, "", f"file is not valid UTF-8 text ({exc.reason} at byte {exc.start})", None)
        ) from None


def _missing_file_hint(p: Path) -> str:
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        return f"directory '{parent}' does not exist (current directory: {Path.cwd()})"
    siblings = [x.name for x in parent.iterdir() if x.is_file()]
    best = suggest(p.name, siblings)
    if best:
        return f"did you mean '{parent / best}'?"
    yamls = sorted(s for s in siblings if s.endswith((".yaml", ".yml")))
    if yamls:
        shown = ", ".join(yamls[:10]) + (", ..." if len(yamls) > 10 else "")
        return f"YAML files in '{parent}': {shown}"
    return f"check the path (relative paths are resolved from {Path.cwd()})"


def _yaml_issue(name: str, exc: yaml.MarkedYAMLError, text: str) -> Issue:
    """The issue of a YAML error; for a syntax error or a duplicate key, with the key path it lies in, read off the
    ``text`` by indentation (the file does not parse)."""
    mark = exc.problem_mark or exc.context_mark
    line, col = _pos(mark) if mark is not None else (0, 0)
    if isinstance(exc, _LimitError):
        return Issue(name, line, col, "", exc.problem, exc.hint)
    at: Pos = (line, col)
    dup: tuple[str, ...] = ()
    hint: str | None = None
    if isinstance(exc, _DuplicateKeyError):
        key = repr(exc.key)
        dup = (key[1:-1],) if len(key) > 1 and key[0] == key[-1] == "'" else dup
        message = f"duplicate key {key}"
        hint = (f"'{exc.key}' is already defined at line {exc.first.line + 1}, column {exc.first.column + 1}; remove "
                "or rename one of them")  # fmt: skip
    else:
        problem = exc.problem or "invalid YAML"
        message = f"invalid YAML: {problem}"
        if exc.context and problem.startswith("but "):
            message = f"invalid YAML: {exc.context}, {problem}"
        elif exc.context and exc.context_mark is not None and exc.context_mark is not mark:
            at = _pos(exc.context_mark)  # e.g. "while parsing a flow mapping at line 4, column 12": what is broken
            message += f" ({exc.context} at line {at[0]}, column {at[1]})"
        elif exc.context:
            message += f" ({exc.context})"
        hint = _yaml_hint(message)
    keys = (*_enclosing_keys(text.splitlines(), *at), *dup) if line > 0 else ()
    return Issue(name, line, col, format_keypath(keys), message, hint)


_KEY = re.compile(r"([^\s#'\"\[\]{}:,][^#:\[\]{},]*?)\s*:(?:\s|$)")


def _enclosing_keys(lines: list[str], line: int, col: int) -> tuple[Any, ...]:
    """Key path of the mapping entries (and list items) that contain position ``line:col`` (1-based)."""
    if not 1 <= line <= len(lines):
        return ()
    own = lines[line - 1]
    lead = len(own) - len(own.lstrip(" \t"))
    limit = max(col - 1, lead + 1) if "\t" in own[:lead] else col - 1
    parts: list[Any] = []
    dash_at = None
    body = own.lstrip(" ")
    km = _KEY.match(body)
    if km and lead + km.end() <= col - 1:  # the position is inside the value of a key on its own line
        parts.append(km.group(1))
        limit = lead
    for i in range(line - 2, -1, -1):
        if limit <= 0:
            break
        raw = lines[i]
        body = raw.lstrip(" ")
        indent = len(raw) - len(body)
        if not body or body.startswith("#") or indent >= limit:
            continue
        if body.startswith("-") and body[1:2] in (" ", ""):
            if dash_at == indent:
                continue  # an earlier item of the same list
            inner = body[1:].lstrip(" ")
            km = _KEY.match(inner)
            inner_at = indent + (len(body) - len(inner))
            if km and inner_at < limit:
                parts.append(km.group(1))
            parts.append(_item_index(lines, i, indent))
            limit, dash_at = indent + 1, indent
            continue
        km = _KEY.match(body)
        if km:
            parts.append(km.group(1))
            limit, dash_at = indent, None
    return tuple(reversed(parts))


def _item_index(lines: list[str], i: int, indent: int) -> int:
    """Index of the list item starting on line ``i`` (0-based): earlier ``-`` lines at the same indent."""
    n = 0
    for raw in reversed(lines[:i]):
        body = raw.lstrip(" ")
        here = len(raw) - len(body)
        if not body or body.startswith("#") or here > indent:
            continue
        if here == indent and body.startswith("-") and body[1:2] in (" ", ""):
            n += 1
            continue
        break
    return n


def _yaml_hint(problem: str) -> str | None:
    if "'\\t'" in problem or "tab" in problem:
        return "YAML does not allow tab characters for indentation; use spaces"
    if "mapping values are not allowed" in problem:
        return "check the indentation, or quote a value that contains ': '"
    if "expected <block end>" in problem or "did not find expected key" in problem:
        return "check the indentation: entries of one mapping must start in the same column"
    if "could not find expected ':'" in problem:
        return "a 'key: value' entry needs a space after the colon"
    if "found undefined alias" in problem:
        return "define the anchor with '&name' before using '*name'"
    if "could not determine a constructor" in problem:
        return "custom YAML tags (!something) are not supported"
    if "expected a single document" in problem:
        return "the file must contain one YAML document (remove the extra '---')"
    return None


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ============================================================================================ validation

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
"""``float`` that rejects NaN and +-inf (including the YAML spellings ``.nan`` / ``.inf`` and ``"nan"``)."""


class StrictModel(BaseModel):
    """Base class for every file model: unknown keys are errors (``extra="forbid"``)."""

    model_config = ConfigDict(extra="forbid")


M = TypeVar("M", bound=BaseModel)
S = TypeVar("S", bound=Source)


def validate(source: Source, model: type[M], *, keypath_prefix: KeyPath | Sequence[KeyPart] | str = ()) -> M:
    """Validate ``source.data`` (or the sub-tree at ``keypath_prefix``) against the pydantic ``model``.

    Every pydantic error becomes a positioned :class:`Issue`; all of them are raised together in one
    :class:`ConfigError`.  Key paths in the issues include ``keypath_prefix``.
    """
    prefix = as_keypath(keypath_prefix)
    data = source.get(prefix, _MISSING)
    if data is _MISSING:
        raise ConfigError.at(
            source, prefix, "missing required section", f"add a '{format_keypath(prefix[-1:])}:' entry"
        )
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        if not prefix:
            _expect_kind(source, model, data)
        raise ConfigError(issues_from_validation_error(source, model, exc, keypath_prefix=prefix, data=data)) from None


_KIND_NAMES = {"BehaviorConfig": "behaviour", "LayerFile": "layer", "SceneConfig": "scene", "RobotFile": "robot"}


def _expect_kind(source: Source, model: type[BaseModel], data: Any) -> None:
    """A file none of whose keys the model knows is another kind of file: say so once (its keys, which may be
    anything at all, are not listed)."""
    names = list(model.model_fields)
    if not isinstance(data, dict) or not data or any(k in names for k in data):
        return
    kind = _KIND_NAMES.get(model.__name__, model.__name__)
    raise ConfigError(
        Issue(
            source.name,
            *source.position(()),
            "",
            f"not a {kind} file: none of its {len(data)} top-level keys is a {kind} file key",
            f"a {kind} file has: {', '.join(names)}",
        )
    )


def issues_from_validation_error(
    source: Source,
    model: type[BaseModel],
    exc: ValidationError,
    *,
    keypath_prefix: KeyPath | Sequence[KeyPart] | str = (),
    data: Any = _MISSING,
) -> list[Issue]:
    """The positioned issues of a ``ValidationError`` from validating ``source`` at ``keypath_prefix``.

    ``data``: what was actually validated, if it differs from ``source.get(keypath_prefix)`` (e.g. after
    merging defaults); pydantic's locations are mapped onto its keys.
    """
    prefix = as_keypath(keypath_prefix)
    if data is _MISSING:
        data = source.get(prefix, None)
    every = [_convert_error(source, model, data, prefix, err) for err in exc.errors(include_url=False)]
    # Errors from union members whose Literal tag contradicts the data are noise (a matching member
    # failed too, so there is always at least one on-branch error left).
    raw = [r for r in every if not r[3]] or every
    # For a plain union (``list[LayerConfig | str]``) a mapping with a typo fails both members: drop the
    # shallow "expected a string, found a mapping" when another member produced errors deeper inside.
    deep = [kp for _, kp, _, _ in raw]
    raw = [r for r in raw if not (r[2] and r[2][0] == "type" and any(o[: len(r[1])] == r[1] != o for o in deep))]
    # A value failing every member of a plain union gives one error per member ("expected a number",
    # "expected a list"; "allowed values: a" / "allowed values: b"): merge them into one issue.
    merged: list[Issue] = []
    groups: dict[tuple[Any, ...], tuple[int, list[Any]]] = {}
    for issue, _, mi, _ in raw:
        key = (issue.path, issue.line, issue.col, issue.keypath, mi and mi[0])
        if mi is None or key not in groups:
            if mi is not None:
                groups[key] = (len(merged), list(mi[1]))
            merged.append(issue)
            continue
        idx, acc = groups[key]
        acc.extend(x for x in mi[1] if x not in acc)
        if mi[0] == "type":
            merged[idx] = replace(merged[idx], message=f"expected {' or '.join(acc)}, found {mi[2]}")
        else:
            merged[idx] = replace(merged[idx], hint=_literal_hint(mi[2], acc))
    unique: dict[tuple[Any, ...], Issue] = {}
    for i in merged:
        unique.setdefault((i.path, i.line, i.col, i.keypath, i.message), i)
    return sorted(
        unique.values(), key=lambda i: (i.path != source.name, i.path, i.line, i.col, i.message.startswith("missing"))
    )


def _literal_hint(inp: Any, allowed: list[str]) -> str:
    best = suggest(str(inp), allowed)
    listing = f"allowed values: {', '.join(allowed)}"
    return f"did you mean '{best}'? {listing}" if best else listing


_EXPECTED = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer (no fractional part)",
    "int_parsing_size": "an integer of reasonable size",
    "string_type": "a string",
    "bool_type": "a boolean (true / false)",
    "bool_parsing": "a boolean (true / false)",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
}
"""What pydantic's type errors (of the types the file models use) expected."""

_RANGE_WORDS = {
    "greater_than": ("gt", "greater than"),
    "greater_than_equal": ("ge", "greater than or equal to"),
    "less_than": ("lt", "less than"),
    "less_than_equal": ("le", "less than or equal to"),
}


def _convert_error(
    source: Source, model: Any, data: Any, prefix: KeyPath, err: Any
) -> tuple[Issue, KeyPath, tuple[str, list[Any], Any] | None, bool]:
    """``(issue, its key path, merge info, off_branch)`` of one pydantic error (see :func:`_place`)."""
    etype: str = err["type"]
    ctx: dict[str, Any] = err.get("ctx") or {}
    inp = err.get("input")
    try:
        rel, key_error, off_branch, parent, slot = _place(model, data, tuple(err["loc"]), etype)
    except Exception:  # noqa: BLE001 - an annotation the walk does not know: place the error by the data alone
        rel, key_error, off_branch, parent, slot = _place(None, data, tuple(err["loc"]), etype)
    full = prefix + rel
    where: Where = "auto"
    loc_kp = full
    hint: str | None = None
    merge_info: tuple[str, list[Any], Any] | None = None
    bounds = _bounds(slot.metadata) if slot is not None else {}

    if etype == "extra_forbidden":
        where = "key"
        key = rel[-1] if rel else "?"
        message = f"unknown key {_short(str(key), 40)}"
        names = _field_names(parent)
        hint = unknown_name_hint(str(key), names) if names is not None else None
    elif etype == "missing":
        loc_kp, where = full[:-1], "key"
        field_name = rel[-1] if rel else "?"
        message = f"missing required key '{field_name}'"
        if slot is not None and slot.field is not None and slot.field.description:
            hint = f"'{field_name}': {slot.field.description}"
    elif key_error:
        where = "key"
        message = f"invalid key {_short(inp)}: {_strip_msg(err['msg'])}"
    elif etype in _RANGE_WORDS:
        attr, words = _RANGE_WORDS[etype]
        message = f"{_num(inp)} is out of range: must be {words} {_num(ctx.get(attr))}"
        hint = f"allowed range: {_range_text(bounds or {attr: ctx.get(attr)})}"
    elif etype == "finite_number":
        message = f"{_num(inp)} is not allowed: must be a finite number"
        hint = "NaN and infinity (.nan, .inf) are not accepted here"
        if bounds:
            hint += f"; allowed range: {_range_text(bounds)}"
    elif etype in ("literal_error", "enum"):
        allowed = re.findall(r"'((?:[^'\\]|\\.)*)'", str(ctx.get("expected", "")))
        message = f"invalid value {_short(inp)}"
        if allowed:
            hint = _literal_hint(inp, allowed)
            merge_info = ("literal", allowed, inp)
        else:
            hint = f"expected {ctx.get('expected')}" if ctx.get("expected") else None
    elif etype == "union_tag_invalid":
        disc = str(ctx.get("discriminator", "type")).strip("'")
        if isinstance(inp, dict) and disc in inp:
            loc_kp = (*full, disc)
        tags = re.findall(r"'((?:[^'\\]|\\.)*)'", str(ctx.get("expected_tags", "")))
        message = f"unknown {disc} {_short(ctx.get('tag'))}"
        hint = unknown_name_hint(str(ctx.get("tag")), tags, what=f"{disc} values") if tags else None
    elif etype == "union_tag_not_found":
        disc = str(ctx.get("discriminator", "type")).strip("'")
        message = f"missing required key '{disc}'"
        hint = f"'{disc}' selects which kind of entry this is"
    elif etype in _EXPECTED:
        expected = _EXPECTED[etype]
        if etype in ("model_type", "model_attributes_type") and ctx.get("class_name"):
            expected = f"a mapping ({ctx['class_name']})"
        found = _found(inp)
        message = f"expected {expected}, found {found}"
        merge_info = ("type", [expected], found)
        if inp is None:
            hint = "the value is empty; write a value after the ':' or remove the key"
        elif etype == "string_type" and isinstance(inp, (int, float, bool)):
            hint = f'quote it ("{inp}") if you mean the text'
        elif etype == "int_from_float":
            hint = "write a whole number, e.g. 3 instead of 3.5"
        elif expected.startswith("a mapping") and isinstance(inp, list):
            hint = "a mapping is written as 'key: value' lines, not as '- item' lines"
        elif expected == "a list" and isinstance(inp, dict):
            hint = "a list is written as '- item' lines or [a, b]"
        elif expected == "a list" and isinstance(inp, (str, int, float, bool)):
            hint = f"write a list, e.g. [{inp}]"
    elif etype in ("too_short", "too_long") and "actual_length" in ctx:
        bound = ctx.get("min_length") if etype == "too_short" else ctx.get("max_length")
        word = "at least" if etype == "too_short" else "at most"
        kind = "items" if str(ctx.get("field_type", "")).lower() in ("list", "tuple", "set", "") else "entries"
        message = f"expected {word} {bound} {kind}, found {ctx['actual_length']}"
    elif etype in ("string_too_short", "string_too_long"):
        bound = ctx.get("min_length") if etype == "string_too_short" else ctx.get("max_length")
        word = "at least" if etype == "string_too_short" else "at most"
        message = f"expected a string of {word} {bound} character{'' if bound == 1 else 's'}, found {_short(inp)}"
    elif etype == "string_pattern_mismatch":
        message = f"{_short(inp)} does not match the required pattern {ctx.get('pattern')}"
    else:  # value_error, assertion_error (a validator's message) and the rest
        message = _strip_msg(err["msg"])

    path, line, col = source.locate(loc_kp, where=where)
    return Issue(path, line, col, format_keypath(full), message, hint), full, merge_info, off_branch


def _strip_msg(msg: str) -> str:
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            return msg[len(prefix) :]
    return msg


def _num(v: Any) -> str:
    if isinstance(v, str):  # YAML 1.1 reads 1e308 (no dot) as text; pydantic as a number
        try:
            v = float(v)
        except ValueError:
            return _short(v)
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return repr(v)
    return _short(v)


def _found(v: Any) -> str:
    if v is None:
        return "nothing (empty value / null)"
    if isinstance(v, bool):
        return f"a boolean ({'true' if v else 'false'})"
    if isinstance(v, int):
        return f"an integer ({v})"
    if isinstance(v, float):
        return f"a number ({_num(v)})"
    if isinstance(v, str):
        return f"a string ({_short(v, 40)})"
    if isinstance(v, (list, tuple)):
        return f"a list ({len(v)} item{'' if len(v) == 1 else 's'})"
    if isinstance(v, dict):
        keys = ", ".join(str(k) for k in list(v)[:5]) + (", ..." if len(v) > 5 else "")
        return f"a mapping (keys: {keys})" if v else "an empty mapping"
    return f"a {type(v).__name__} ({_short(v, 40)})"


def _bounds(metadata: Sequence[Any]) -> dict[str, Any]:
    out = {a: v for m in metadata for a in ("gt", "ge", "lt", "le") if (v := getattr(m, a, None)) is not None}
    if "gt" in out:
        out.pop("ge", None)
    if "lt" in out:
        out.pop("le", None)
    return out


def _range_text(b: dict[str, Any]) -> str:
    lo = ("<", b["gt"]) if b.get("gt") is not None else ("<=", b["ge"]) if b.get("ge") is not None else None
    hi = ("<", b["lt"]) if b.get("lt") is not None else ("<=", b["le"]) if b.get("le") is not None else None
    if lo and hi:
        return f"{_num(lo[1])} {lo[0]} value {hi[0]} {_num(hi[1])}"
    if lo:
        return f"value {'>' if lo[0] == '<' else '>='} {_num(lo[1])}"
    if hi:
        return f"value {hi[0]} {_num(hi[1])}"
    return "unrestricted"


# ------------------------------------------------------------------------ pydantic's loc onto the data


@dataclass
class _Slot:
    """The type expected at a keypath, with its constraint metadata and FieldInfo (if it is a field)."""

    tp: Any
    metadata: list[Any]
    field: FieldInfo | None = None


def _place(model: Any, data: Any, loc: tuple[Any, ...], etype: str) -> tuple[KeyPath, bool, bool, Any, Any]:
    """Map a pydantic ``loc`` onto keys of the data: ``(keypath, key_error, off_branch, parent, slot)``.

    ``model``'s annotations are walked alongside: where one is a union of two or more members, pydantic's loc
    holds a label (a member's name, ``'list[float]'``, or a discriminator tag, ``'goal'``) that chooses the member
    and is dropped; so are ``'[key]'`` markers (``key_error``: the error is about a mapping key). The missing
    field of a ``missing`` error is kept. ``off_branch``: the error comes from a union member whose ``Literal``
    field contradicts the data (member ``B`` with ``kind: Literal["b"]`` for ``kind: a``), noise. ``parent`` and
    ``slot`` are the annotations (:class:`_Slot`) holding the keypath's last key and at the keypath, ``None``
    where the walk is lost (``model=None``: on the data alone, dropping what is not a key or index of it).
    """
    out: list[KeyPart] = []
    cur, parent, slot = data, None, _Slot(model, []) if model is not None else None
    here = slot
    key_error = off_branch = False
    i = 0
    while True:
        if slot is not None:
            slot, used, off = _settle(slot, cur, loc, i)
            i += used
            off_branch |= off
            here = slot  # the slot at ``out`` (kept when later elements cannot be placed)
        if i >= len(loc):
            return tuple(out), key_error, off_branch, parent, here
        part = loc[i]
        i += 1
        if part == "[key]":
            key_error = True
            continue
        if isinstance(cur, dict) and (part in cur or (i == len(loc) and etype == "missing")):
            cur = cur.get(part, _MISSING)
        elif isinstance(cur, (list, tuple)) and isinstance(part, int) and 0 <= part < len(cur):
            cur = cur[part]
        else:  # an element we cannot place: continue on the data alone
            slot = None
            continue
        out.append(part)
        parent, slot = slot, _descend(slot, part) if slot is not None else None
        here = slot


def _settle(slot: _Slot, value: Any, loc: tuple[Any, ...], i: int) -> tuple[_Slot | None, int, bool]:
    """``slot`` unwrapped to a type that is neither ``Annotated`` nor a union, following ``loc`` from ``i``: a
    union of two or more members takes a label there. Returns ``(slot, labels used, off_branch)``."""
    used, off = 0, False
    while True:
        tp, meta = slot.tp, slot.metadata
        while get_origin(tp) is Annotated:
            tp, *extra = get_args(tp)
            meta = meta + _flatten_meta(extra)
        slot = _Slot(tp, meta, slot.field)
        if get_origin(tp) not in (Union, types.UnionType):
            return slot, used, off
        members = [a for a in get_args(tp) if a is not type(None)]
        if len(members) == 1:
            slot = _Slot(members[0], meta, slot.field)
            continue
        if i + used >= len(loc):
            return slot, used, off  # an error about the union itself (e.g. a bad tag)
        member = _member(members, loc[i + used], _discriminator(slot))
        used += 1
        if member is None:
            return None, used, off
        if _literal_mismatch(member, value):  # noise only if some other member fits the data's tag values
            off |= any(not _literal_mismatch(m, value) for m in members)
        slot = _Slot(member, [], None)


def _flatten_meta(items: Iterable[Any]) -> list[Any]:
    out: list[Any] = []
    for m in items:
        if isinstance(m, FieldInfo):
            out.extend(_flatten_meta(m.metadata))
        out.append(m)
    return out


def _bare(tp: Any) -> Any:
    while get_origin(tp) is Annotated:
        tp = get_args(tp)[0]
    return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _discriminator(slot: _Slot) -> Any:
    found = [d for m in slot.metadata if (d := getattr(m, "discriminator", None)) is not None]
    return found[0] if found else slot.field.discriminator if slot.field is not None else None


def _member(members: list[Any], label: Any, discriminator: Any) -> Any:
    """The member of a union that pydantic's loc ``label`` names: its discriminator tag, else its name (``'float'``,
    ``'list[float]'``, ``'LayerConfig'``, ``'function-after[_unit(), PoseTargetConfig]'``)."""
    for m in members:
        t = _bare(m)
        f = t.model_fields.get(discriminator) if isinstance(discriminator, str) and _is_model(t) else None
        if f is not None and label in (_literal_values(f.annotation) or ()):
            return m
    for name in re.findall(r"[A-Za-z_]\w*", str(label)):
        for m in members:
            t = _bare(m)
            if getattr(get_origin(t) or t, "__name__", None) == name:
                return m
    return None


def _literal_values(tp: Any) -> tuple[Any, ...] | None:
    tp = _bare(tp)
    return get_args(tp) if get_origin(tp) is Literal else None


def _literal_mismatch(tp: Any, value: Any) -> bool:
    """True if model ``tp`` has a ``Literal`` field whose value in ``value`` (a dict) is not allowed."""
    tp = _bare(tp)
    if not _is_model(tp) or not isinstance(value, dict):
        return False
    for name, f in tp.model_fields.items():
        lits = _literal_values(f.annotation)
        if lits is not None and name in value and value[name] not in lits:
            return True
    return False


def _descend(slot: _Slot, part: Any) -> _Slot | None:
    """The slot one key / index below a settled ``slot``."""
    tp = slot.tp
    if _is_model(tp):
        f = tp.model_fields.get(part)
        return _Slot(f.annotation, _flatten_meta(f.metadata), f) if f is not None else None
    origin, args = get_origin(tp) or tp, get_args(tp)
    if origin is tuple and isinstance(part, int):
        if len(args) == 2 and args[1] is Ellipsis:
            return _Slot(args[0], [])
        return _Slot(args[part], []) if part < len(args) else None
    if origin in (list, set, frozenset, cabc.Sequence) and isinstance(part, int):
        return _Slot(args[0] if args else Any, [])
    if origin in (dict, cabc.Mapping):
        return _Slot(args[1] if len(args) == 2 else Any, [])
    return None


def _field_names(slot: _Slot | None) -> list[str] | None:
    return list(slot.tp.model_fields) if slot is not None and _is_model(slot.tp) else None
