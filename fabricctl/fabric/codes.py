"""The compiled forms' codes: the kernel kinds of ``fabric/kernels.py`` and the parameter rows a shape or a term
encodes to (``Shape.compiled`` → :class:`Compiled`; :func:`encode_bank`, :func:`encode_iso`). Free of numba, so the
term library imports it without loading the kernels (``kernels.py`` holds the same kind numbers as literals, the
constants numba compiles in and caches with its own source; ``tests/test_plan.py`` checks the two agree).
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

# 1-D shapes (kernels._shape1)
INV_POWER, LIMIT_BARRIER, INSIDE_MARGIN, DEADBAND, LEVEL, HELD_MARGIN = 0, 1, 2, 3, 4, 5
# bank term row: [mkind, m0..m4, pkind, p0..p4, lagrangian, forcing role, metric gate, policy gate, gate band]
LAG, FORCING, MGATE, PGATE, GBAND = 12, 13, 14, 15, 16
BANK_WIDTH = 17
# moving-obstacle barrier row (terms/moving_barrier.py, kernels.moving_leaf):
# [mkind, m0..m4, pkind, p0..p4, damping β_max, reach R, depth D, gate speed v_g]
MV_DAMPING, MV_REACH, MV_DEPTH, MV_GATE = 12, 13, 14, 15
MOVING_WIDTH = 16
# isotropic metrics (kernels._metric) and potentials (kernels._potential)
M_CONSTANT, M_RBF, M_TANH, M_EXTRACTION, M_COLUMN, M_COLUMN_RBF = 0, 1, 2, 3, 4, 5
P_SMOOTHNORM, P_FRONTPLANE, P_ARC, P_LINE = 0, 1, 2, 3
# isotropic term flags: [mkind, pkind, kind (0 geometry, 1 forcing, 2 Lagrangian), metric gate, policy gate]
ISO_WIDTH = 24
# sphere–primitive distances (kernels.prim_distance)
SPHERE, CAPSULE, CYLINDER = 0, 1, 2
SLACK = 1e-6  # added to a bounding radius (m): the broad phase's margin over rounding of the normal


class Compiled(NamedTuple):
    """A shape's compiled form (``Shape.compiled``): its family, its kind code here and its parameter row."""

    family: Literal["1d", "metric", "potential"]
    kind: int
    params: list[float]


def _form(shape, family: str) -> tuple[int, list[float]] | None:
    form = shape.compiled() if callable(getattr(shape, "compiled", None)) else None
    if form is None or form.family != family:
        return None
    return int(form.kind), [float(v) for v in form.params]


def encode_1d(shape) -> tuple[int, list[float]] | None:
    """``(kind, params)`` of a 1-D shape with a compiled form, else ``None``."""
    return _form(shape, "1d")


def encode_bank(term) -> np.ndarray | None:
    """The bank row of a 1-D fabric term (``SeparableTerm``, ``FabricTerm``) whose shapes have compiled forms."""
    m, p = encode_1d(term.metric), encode_1d(term.potential)
    if m is None or p is None:
        return None
    row = [float(m[0]), *m[1], float(p[0]), *p[1], float(term.form == "lagrangian"), float(term.role == "forcing")]
    row += [float(bool(term.metric_gate)), float(bool(term.policy_gate)), float(getattr(term, "gate_band", 0.0))]
    return np.array(row, dtype=float)


def encode_moving(metric, potential, damping, reach, depth, gate_speed) -> np.ndarray | None:
    """The moving-obstacle barrier's row (``MovingBarrier.compiled``; layout above) if its metric and potential
    have compiled 1-D forms, else ``None``."""
    m, p = encode_1d(metric), encode_1d(potential)
    if m is None or p is None:
        return None
    row = [float(m[0]), *m[1], float(p[0]), *p[1], float(damping), float(reach), float(depth), float(gate_speed)]
    return np.array(row, dtype=float)


def encode_iso(term) -> tuple[list[float], list[float], list[float]] | None:
    """``(flags, metric params, potential params)`` of an isotropic ``FabricTerm`` whose shapes have compiled
    forms, else ``None``."""
    m, p = _form(term.metric, "metric"), _form(term.potential, "potential")
    if m is None or p is None:
        return None
    kind = 2 if term.form == "lagrangian" else (1 if term.role == "forcing" else 0)
    flags = [float(m[0]), float(p[0]), float(kind), float(bool(term.metric_gate)), float(bool(term.policy_gate))]
    return flags, m[1], p[1]


def needs_3d(term) -> bool:
    """Whether a term's compiled shapes read three coordinates (the cubby shapes)."""
    return type(term.metric).only_3d or type(term.potential).only_3d
