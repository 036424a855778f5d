"""Starts inside a barrier's margin: every coordinate of a barrier term (a shape continued below ``y₀``) that
is at or below zero in the start configuration — a collision sphere inside a wall's margin, a joint inside its
limit margin. Such a start is an ordinary state for the fabric (the barriers are defined on every state); it is
reported before the run so a user knows how tight it is."""

from __future__ import annotations

import numpy as np

from fabricctl.fabric import Fabric
from fabricctl.maps.basic import CoordinateLimit
from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.shapes import SpheresToShapes
from fabricctl.maps.sphere_pairs import SpherePairs

_DISTANCES = (SpheresToBoxes, SpheresToShapes, SpherePairs)


def _is_barrier(term) -> bool:
    return any(hasattr(getattr(term, part, None), "y0") for part in ("metric", "potential"))


def _coordinate(node, i: int, box_names: list[str]) -> str:
    m = node.map
    if isinstance(m, SpheresToBoxes):
        k, b = divmod(i, len(m.centers))
        box = box_names[b] if b < len(box_names) else f"box {b}"
        return f"sphere {m.frames[k]} to {box}"
    if isinstance(m, SpheresToShapes):
        k, s = divmod(i, len(m.shapes))
        return f"sphere {m.frames[k]} to {m.shapes[s].name or f'shape {s}'}"
    if isinstance(m, SpherePairs):
        return f"sphere {m.frames[m.ia[i]]} to sphere {m.frames[m.ib[i]]}"
    if isinstance(m, CoordinateLimit):
        return f"joint {m.index + 1} {'lower' if m.sign > 0 else 'upper'} limit"
    return node.name


def tight_start(fabric: Fabric, q: np.ndarray, box_names: list[str] = ()) -> list[str]:
    """One line per barrier coordinate with ``x ≤ 0`` at ``q`` (at rest), e.g.
    ``walls: sphere hand_a to front_top_left/back 0.0042 m inside the margin``; deepest first."""
    tree = fabric.tree
    tree.forward(np.asarray(q, dtype=float), np.zeros_like(q, dtype=float))
    found = []
    for node in tree.nodes():
        barriers = [t for t in node.terms if _is_barrier(t)]
        if not barriers or node.x is None:
            continue
        unit = "rad" if isinstance(node.map, CoordinateLimit) else "m" if isinstance(node.map, _DISTANCES) else ""
        for i in np.flatnonzero(node.x <= 0.0):
            depth = float(-node.x[i])
            where = _coordinate(node, int(i), list(box_names))
            amount = f"{depth:.4f} {unit}".strip()
            found.append((depth, f"{barriers[0].name}: {where} {amount} inside the margin"))
    return [text for _, text in sorted(found, key=lambda d: -d[0])]
