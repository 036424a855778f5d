"""Error types for configuration files: positioned issues, the exception that carries them, helpers.

Every problem found in a user file is an :class:`Issue` with the file, a 1-based line/column, the dotted
key path (``layers[0].terms[2].params.k_b``), a message and an optional hint.  A :class:`ConfigError`
carries one or more issues and renders them compiler-style::

    behaviour.yaml:12:9: layers[0].terms[1].params.k_b: -3 is out of range: must be greater than 0
      hint: allowed range: value > 0

``line == 0`` means "no position" (e.g. a missing file) and renders as ``FILE: message``.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal, Protocol

KeyPart = str | int
KeyPath = tuple[KeyPart, ...]
Where = Literal["auto", "key", "value"]


class Located(Protocol):
    """What issues are positioned in (a :class:`~.source.Source`): ``(file, line, col)`` of a key path."""

    def locate(self, keypath: Any, *, where: Where = "auto") -> tuple[str, int, int]: ...


__all__ = [
    "ConfigError",
    "Issue",
    "IssueCollector",
    "KeyPath",
    "format_keypath",
    "parse_keypath",
    "suggest",
    "unknown_name_hint",
]

# --------------------------------------------------------------------------------------------- key paths

_PLAIN_KEY = re.compile(r"[^\s.\[\]\"'=]+")


def format_keypath(keypath: Iterable[Any]) -> str:
    """``("layers", 0, "terms", 2, "k")`` -> ``"layers[0].terms[2].k"``.

    Keys that contain dots, brackets, quotes, ``=`` or whitespace are written as ``["a.b"]``.
    Non-string keys (YAML allows ``1: x`` or ``true: x``) are rendered with ``str()``.
    """
    out: list[str] = []
    for part in keypath:
        if isinstance(part, int) and not isinstance(part, bool):
            out.append(f"[{part}]")
            continue
        text = part if isinstance(part, str) else str(part)
        if _PLAIN_KEY.fullmatch(text):
            out.append(f".{text}" if out else text)
        else:
            escaped = text.replace("\\", "\\\\").replace('"', '\\"')
            out.append(f'["{escaped}"]')
    return "".join(out)


class KeyPathSyntaxError(ValueError):
    """Raised by :func:`parse_keypath`; ``offset`` is the 0-based character offset of the problem."""

    def __init__(self, message: str, offset: int):
        super().__init__(message)
        self.offset = offset


def parse_keypath(text: str) -> KeyPath:
    """Inverse of :func:`format_keypath`: ``"layers[0].terms[-1].params.k_b"`` -> tuple.

    Grammar: ``key ( "." key | "[" int "]" | "[" '"' quoted-key '"' "]" )*`` where ``key`` is any run of
    characters other than whitespace, ``. [ ] " ' =``.  Integers in brackets are list indices (negative
    indices count from the end).  Raises :class:`KeyPathSyntaxError` (a ``ValueError``).
    """
    parts: list[KeyPart] = []
    i, n = 0, len(text)
    expect_key = True  # at start or after "."
    if n == 0:
        raise KeyPathSyntaxError("empty key path", 0)
    while i < n:
        ch = text[i]
        if ch == "[":
            close = text.find("]", i)
            if text.startswith('["', i):
                j, buf = i + 2, []
                while j < n and text[j] != '"':
                    if text[j] == "\\" and j + 1 < n:
                        j += 1
                    buf.append(text[j])
                    j += 1
                if not text.startswith('"]', j):
                    raise KeyPathSyntaxError('unterminated ["..."] key', i)
                parts.append("".join(buf))
                i = j + 2
            elif close == -1:
                raise KeyPathSyntaxError("missing ']'", i)
            else:
                inner = text[i + 1 : close].strip()
                if not re.fullmatch(r"-?\d+", inner):
                    raise KeyPathSyntaxError(
                        f"list index must be an integer, got [{inner}] (name-based selection is not "
                        "supported; use the item's index)",
                        i,
                    )
                parts.append(int(inner))
                i = close + 1
            expect_key = False
        elif ch == ".":
            if expect_key:
                raise KeyPathSyntaxError("empty key (double '.' or leading '.')", i)
            expect_key = True
            i += 1
        else:
            if not expect_key:
                raise KeyPathSyntaxError(f"expected '.' or '[' before {text[i:]!r}", i)
            m = _PLAIN_KEY.match(text, i)
            if not m:
                raise KeyPathSyntaxError(f"unexpected character {ch!r}", i)
            parts.append(m.group(0))
            i = m.end()
            expect_key = False
    if expect_key:
        raise KeyPathSyntaxError("key path ends with '.'", n - 1)
    return tuple(parts)


def as_keypath(keypath: KeyPath | Sequence[KeyPart] | str) -> KeyPath:
    if isinstance(keypath, str):
        return parse_keypath(keypath) if keypath else ()
    return tuple(keypath)


# --------------------------------------------------------------------------------------------- suggestions


def suggest(name: str, candidates: Iterable[str], *, cutoff: float = 0.6) -> str | None:
    """Best did-you-mean candidate for ``name`` or ``None``.

    Case-insensitive exact matches win, then :func:`difflib.get_close_matches` (on lower-cased text).
    """
    cands = [c for c in candidates if isinstance(c, str)]
    if not isinstance(name, str) or not cands:
        return None
    lowered: dict[str, str] = {}
    for c in cands:
        lowered.setdefault(c.lower(), c)
    key = name.lower()
    if key in lowered and lowered[key] != name:
        return lowered[key]
    matches = difflib.get_close_matches(key, list(lowered), n=1, cutoff=cutoff)
    if matches and lowered[matches[0]] != name:
        return lowered[matches[0]]
    return None


def unknown_name_hint(name: str, candidates: Iterable[str], *, what: str = "keys", limit: int = 20) -> str:
    """``"did you mean 'gain'? valid keys: gain, name, type"`` (the list is cut after ``limit`` names)."""
    cands = sorted({c for c in candidates if isinstance(c, str)})
    best = suggest(name, cands)
    shown = ", ".join(cands[:limit]) + (f", ... ({len(cands) - limit} more)" if len(cands) > limit else "")
    listing = f"valid {what}: {shown}" if cands else f"no {what} are allowed here"
    return f"did you mean '{best}'? {listing}" if best else listing


# --------------------------------------------------------------------------------------------- issues


@dataclass(frozen=True)
class Issue:
    """One problem in one file.  ``line``/``col`` are 1-based; ``line == 0`` means unknown position."""

    path: str
    line: int
    col: int
    keypath: str
    message: str
    hint: str | None = None

    def render(self) -> str:
        where = f"{self.path}:{self.line}:{self.col}" if self.line > 0 else f"{self.path}"
        kp = _one_line(self.keypath)
        head = f"{where}: {kp}: {self.message}" if kp else f"{where}: {self.message}"
        if not self.hint:
            return head
        hint_lines = self.hint.splitlines() or [""]
        rendered = [f"  hint: {hint_lines[0]}"] + [f"        {h}" for h in hint_lines[1:]]
        return "\n".join([head, *rendered])

    __str__ = render

    @classmethod
    def at(
        cls,
        source: Located,
        keypath: KeyPath | Sequence[KeyPart] | str,
        message: str,
        hint: str | None = None,
        *,
        where: Where = "auto",
    ) -> Issue:
        """Issue positioned at ``keypath`` of ``source`` (nearest existing parent if it does not exist).

        ``where``: ``"key"`` = where the entry's key is written, ``"value"`` = start of its value,
        ``"auto"`` = the value for scalars, the key for mappings/lists.
        """
        kp = as_keypath(keypath)
        path, line, col = source.locate(kp, where=where)
        return cls(path, line, col, format_keypath(kp), message, hint)


def _one_line(text: str, limit: int = 80) -> str:
    """``text`` on one line (control characters escaped), cut to ``limit`` characters: key paths come from files."""
    if not text.isprintable():
        text = text.encode("unicode_escape").decode("ascii")
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ConfigError(Exception):
    """One or more :class:`Issue` s.  ``str(err)`` renders all of them, one block per issue."""

    def __init__(self, issues: Issue | Iterable[Issue]):
        self.issues: list[Issue] = [issues] if isinstance(issues, Issue) else list(issues)
        if not self.issues:
            raise ValueError("ConfigError needs at least one Issue")
        super().__init__(self.render())

    def render(self) -> str:
        return "\n".join(i.render() for i in self.issues)

    def __reduce__(self):  # picklable across processes (multiprocessing / ray workers)
        return (type(self), (self.issues,))

    @classmethod
    def at(cls, *args: Any, **kwargs: Any) -> ConfigError:
        """Build (not raise) an error at a key path, as :meth:`Issue.at`: ``raise ConfigError.at(src, ("layers", 0),
        "...")``."""
        return cls(Issue.at(*args, **kwargs))

    @classmethod
    def simple(
        cls,
        path: str,
        message: str,
        hint: str | None = None,
        *,
        line: int = 0,
        col: int = 0,
        keypath: str = "",
    ) -> ConfigError:
        return cls(Issue(str(path), line, col, keypath, message, hint))


class IssueCollector:
    """Collect issues from many checks, raise them all at once::

        issues = IssueCollector()
        for i, term in enumerate(terms):
            if term.type not in REGISTRY:
                issues.at(src, ("layers", 0, "terms", i, "type"), f"unknown term type '{term.type}'",
                          unknown_name_hint(term.type, REGISTRY, what="term types"))
            with issues.catch():          # a ConfigError raised inside is recorded, not propagated
                build(term)
        if issues:
            raise ConfigError(issues.issues)
    """

    def __init__(self) -> None:
        self.issues: list[Issue] = []

    def add(self, issue: Issue) -> None:
        self.issues.append(issue)

    def at(self, *args: Any, **kwargs: Any) -> Issue:
        """Add the :meth:`Issue.at` of the arguments."""
        self.issues.append(issue := Issue.at(*args, **kwargs))
        return issue

    def extend(self, issues: ConfigError | Iterable[Issue]) -> None:
        self.issues.extend(issues.issues if isinstance(issues, ConfigError) else issues)

    @contextmanager
    def catch(self) -> Iterator[IssueCollector]:
        try:
            yield self
        except ConfigError as err:
            self.extend(err)

    def __bool__(self) -> bool:
        return bool(self.issues)

    def __len__(self) -> int:
        return len(self.issues)
