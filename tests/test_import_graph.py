"""The package's parts import one way (README § Layout).

The graph is read from the source (the AST of every module, imports inside functions included; imports under
``if TYPE_CHECKING:`` are annotations only and are left out): a node is a part of the package (a subpackage or a
top-level module), an edge ``a → b`` that some module of ``a`` imports ``b``. The parts have ranks and every edge
goes down the ranks, which rules out cycles; :func:`test_no_cycles` also reports any cycle with its import lines.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "fabricctl"

RANK = {
    "_version": 0,
    "fabric": 0,
    "geometry": 0,
    "maps": 1,
    "robots": 1,
    "planner": 1,  # numpy only; the planner-guided term (terms/planned_path.py) uses it
    "terms": 2,
    "compile": 3,
    "config": 4,
    "sim": 5,
    "controller": 6,
    "experiments": 7,
    "scenes": 8,
    "report": 9,
    "cli": 10,
    "fabricctl": 11,  # the package itself: the public API
    "__main__": 12,
}
"""``fabric ← maps ← terms ← compile ← config ← sim ← controller ← experiments ← scenes ← report ← cli``: a part may
import the parts of lower rank only."""

PENDING: set[str] = set()
"""Modules allowed to import against the ranks for now (none: ``fabric/plan.py`` and ``kernels.py`` stopped importing
``maps``/``terms`` when the shapes came to own their compiled forms, issue 22 item 1)."""


LOCAL = {
    ("compile.py", "fabricctl.fabric.plan"): "numba kernels: `validate`, `tree`, `check` compile without a plan",
    ("robots/kinematics.py", "fabricctl.fabric.kernels"): "numba kernels: a robot file loads and checks without them",
    ("maps/shapes.py", "fabricctl.fabric.kernels"): "numba kernels: the term library loads without them",
    ("experiments/sweep.py", "fabricctl.fabric.plan"): "a sweep worker imports the flat plan as it starts (a one-off "
    "cost of the worker, not of its first problem); the sweep's own process never needs it",
}
"""The function-local ``fabricctl`` imports outside ``cli.py`` (which imports each command's modules lazily, for
``fabricctl --help``) and :data:`PENDING`, each with the start-up time it buys (README § Layout)."""


def local_imports() -> set[tuple[str, str]]:
    out = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = str(path.relative_to(PACKAGE))
        if rel == "cli.py" or rel in PENDING:
            continue
        for fn in ast.walk(ast.parse(path.read_text())):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                for node in ast.walk(fn):
                    if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("fabricctl"):
                        out.add((rel, node.module))
                    elif isinstance(node, ast.Import):
                        out.update((rel, a.name) for a in node.names if a.name.startswith("fabricctl"))
    return out


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _type_checking_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def import_edges() -> dict[tuple[str, str], list[str]]:
    """``(part, imported part) → [file:line, …]`` for every import of another part of the package."""
    edges: dict[tuple[str, str], list[str]] = defaultdict(list)
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("").parts
        module = ".".join(rel[:-1] if rel[-1] == "__init__" else rel)
        package = rel[:-1]
        tree = ast.parse(path.read_text(), str(path))
        skip = _type_checking_lines(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = list(package[: len(package) - node.level + 1])
                    names = [".".join(base + ([node.module] if node.module else []))]
                else:
                    names = [node.module or ""]
                if names[0] == "fabricctl":  # `from fabricctl import x`: x may be a part
                    names = [f"fabricctl.{a.name}" if (PACKAGE / a.name).exists() or
                             (PACKAGE / f"{a.name}.py").exists() else "fabricctl" for a in node.names]
            else:
                continue
            if node.lineno in skip:
                continue
            for name in names:
                if name.split(".")[0] == "fabricctl" and _part(name) != _part(module):
                    where = f"{path.relative_to(PACKAGE)}:{node.lineno}"
                    edges[(_part(module), _part(name))].append(where)
    return edges


def _without_pending(edges):
    out = {}
    for edge, where in edges.items():
        kept = [w for w in where if w.split(":")[0] not in PENDING]
        if kept:
            out[edge] = kept
    return out


def _cycles(edges) -> list[list[str]]:
    """The strongly connected components with more than one part (Tarjan)."""
    graph = defaultdict(set)
    for a, b in edges:
        graph[a].add(b)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def test_no_cycles():
    edges = _without_pending(import_edges())
    cycles = _cycles(edges)
    detail = [f"{a} -> {b}: {', '.join(w)}" for (a, b), w in sorted(edges.items())
              if any(a in c and b in c for c in cycles)]  # fmt: skip
    assert not cycles, f"import cycles between parts {cycles}:\n" + "\n".join(detail)


def test_parts_import_down_the_ranks():
    edges = _without_pending(import_edges())
    unknown = sorted({p for e in edges for p in e if p not in RANK})
    assert not unknown, f"parts without a rank: {unknown}"
    up = [f"{a} -> {b}: {', '.join(w)}" for (a, b), w in sorted(edges.items()) if RANK[a] <= RANK[b]]
    assert not up, "imports against the layering:\n" + "\n".join(up)


def test_fabric_imports_no_shapes():
    edges = import_edges()
    bad = [f"fabric -> {b}: {', '.join(w)}" for (a, b), w in edges.items() if a == "fabric" and RANK[b] > 0]
    assert not bad, "\n".join(bad)


def test_function_local_imports_are_the_listed_ones():
    assert local_imports() == set(LOCAL)
