"""The compiled transform tree as a terminal tree (``fabricctl tree``).

Each space shows its name, dimension and the map that reaches it from its parent (class, ``R^m → R^n`` and
the map's salient constants); under it, the terms it carries with their YAML term, type, layer, fabric form
and the channel of their policy. Runs of sibling spaces that differ only by an index (``limit/0/lower`` …,
``circle0`` …) are shown in full: the tree is what the compiler built.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.text import Text
from rich.tree import Tree

from fabricctl.fabric.tree import Node, TransformTree

__all__ = ["describe_map", "render_tree"]

_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
_CHANNEL_STYLE = {"geometry": "cyan", "forcing": "magenta", "execution": "yellow", "energy": "green"}


def _space(n: int) -> str:
    return "R" + str(n).translate(_SUPERSCRIPT)


def _short(v: Any) -> str:
    if isinstance(v, np.ndarray):
        return np.array2string(v, precision=3, separator=", ", suppress_small=True, threshold=6)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)) and len(v) > 4:
        return f"[{len(v)} items]"
    return str(v)


def describe_map(task_map: Any) -> str:
    """``ClassName(key=value, …)`` with the map's scalar / small-vector constants."""
    if task_map is None:
        return ""
    name = type(task_map).__name__
    parts = []
    for key in ("frame", "index", "sign", "limit", "origin", "center", "radius", "margin"):
        if hasattr(task_map, key):
            parts.append(f"{key}={_short(getattr(task_map, key))}")
    frames = getattr(task_map, "frames", None)
    if isinstance(frames, list):
        parts.append(f"{len(frames)} spheres")
    centers = getattr(task_map, "centers", None)
    if isinstance(centers, np.ndarray) and centers.ndim == 2:
        parts.append(f"{centers.shape[0]} boxes")
    return f"{name}({', '.join(parts)})"


def _term_label(term: Any, types: dict[str, str]) -> Text:
    name = getattr(term, "name", type(term).__name__)
    base = name.split(":")[0]
    channel = str(getattr(term, "channel", "geometry"))
    text = Text("◆ ", style=_CHANNEL_STYLE.get(channel, "white"))
    text.append(name, style="bold")
    kind = types.get(base) or types.get(name)
    if kind:
        text.append(f"  {kind}", style="dim")
    text.append(f"  layer={getattr(term, 'layer', '?')}")
    form = getattr(term, "form", None)
    if form:
        text.append(f"  form={form}")
    text.append("  channel=")
    text.append(channel, style=_CHANNEL_STYLE.get(channel, "white"))
    text.append(f"  [{type(term).__name__}]", style="dim")
    return text


def _node_label(node: Node) -> Text:
    text = Text(node.name, style="bold blue")
    text.append(f"  {_space(node.dim)}")
    if node.map is not None and node.parent is not None:
        text.append(f"  ← {describe_map(node.map)} from {_space(node.parent.dim)}", style="dim")
    else:
        text.append("  configuration space", style="dim")
    return text


def render_tree(tree: TransformTree, loaded: Any = None, *, title: str | None = None) -> Tree:
    """A rich ``Tree`` of ``tree``; ``loaded`` (a ``LoadedBehavior``) adds each term's YAML type."""
    types: dict[str, str] = {}
    if loaded is not None:
        types = {t.name: t.type for _, t in loaded.terms()}
    n_terms = sum(len(n.terms) for n in tree.nodes())
    head = Text(f"{title}  " if title else "", style="bold")
    head.append(f"{len(tree.nodes())} spaces, {n_terms} terms", style="dim")
    out = Tree(head)

    def add(parent: Tree, node: Node) -> None:
        branch = parent.add(_node_label(node))
        for term in node.terms:
            branch.add(_term_label(term, types))
        for child in node.children:
            add(branch, child)

    add(out, tree.root)
    return out
