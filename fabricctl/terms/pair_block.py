"""The ``self_collision`` term's compiled form: the flat plan's block (``fabric/plan.py`` imports it when it builds a
plan) for the pairs of the robot's own collision spheres (``SpherePairs``).

Pair ``p`` of spheres ``a, b`` (rows of the plan's frame batch): ``d = P_a − P_b``, ``n̂ = d/‖d‖``,
``y = ‖d‖ − off_p``, ``ẏ = n̂ᵀ(V_a − V_b)``, ``J̇q̇ = n̂ᵀ(C_a − C_b) + (‖ḋ‖² − ẏ²)/‖d‖`` and the row ``j = n̂ᵀ(J_a − J_b)``;
each 1-D term of the bank (``Me, f_geometry, f_forcing, f_energy`` as ``separable.bank_1d``) is pulled back as
``M += Me jᵀj``, ``f += (f + Me J̇q̇) j`` — one rank-one update per pair. With both velocity gates on (geometric
form) a pair that is not closing contributes exactly zero and is skipped.

The kernel and its term encoding (:func:`encode`: barrier shapes ``c/y^p`` continued below ``y₀``, the only ones
the term places; any other shape runs the numpy path) are this module's own, so that numba's on-disk cache, which
is invalidated by changes to a kernel's own source file only, never holds a stale copy of another module's code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fabricctl.terms.separable import bank_1d
from fabricctl.terms.shapes import InversePower

_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}  # as fabric/kernels.py

# term row: [k_m, p_m, y0_m, k_ψ, p_ψ, y0_ψ, lagrangian, forcing role, metric gate, policy gate]
LAG, FORCING, MGATE, PGATE = 6, 7, 8, 9


def encode(metric, potential, role, form, metric_gate, policy_gate) -> np.ndarray | None:
    """The kernel's row of one bank term whose metric and potential are ``InversePower`` shapes, else ``None``."""
    if type(metric) is not InversePower or type(potential) is not InversePower:
        return None
    row = [metric.c, metric.p, metric.y0, potential.c, potential.p, potential.y0]
    row += [form == "lagrangian", role == "forcing", bool(metric_gate), bool(policy_gate)]
    return np.array(row, dtype=float)


@njit(**_JIT)
def _pow(s, p):
    """``s**p``, by repeated squaring for the barriers' powers 2 and 8 (as ``kernels._pow``)."""
    if p == 2.0:
        return s * s
    if p == 8.0:
        s2 = s * s
        s4 = s2 * s2
        return s4 * s4
    return s**p


@njit(**_JIT)
def continued_power(c, p, y0, x):
    """``(f, f')`` of ``c/x^p`` above ``y₀``, its quadratic Taylor polynomial at ``y₀`` below
    (``shapes.continued_power1``)."""
    s = x if x > y0 else y0
    f = c / _pow(s, p)
    df = -p * f / s
    if x >= y0:
        return f, df
    d = x - y0
    d2f = (p + 1.0) * (-df) / s
    return f + d * (df + 0.5 * d2f * d), df + d2f * d


@njit(**_JIT)
def _bank1(t, x, xd):
    """``(Me, f_geometry, f_forcing, f_energy)`` of one 1-D term (``separable.bank_1d``)."""
    g, dg = continued_power(t[0], t[1], t[2], x)
    _, dpsi = continued_power(t[3], t[4], t[5], x)
    xx = xd * xd
    if t[MGATE] != 0.0:
        s = 1.0 if xd < 0.0 else 0.0
        Me = 2.0 * s * g
        fe = s * xx * dg
    else:
        Me = 2.0 * g
        fe = xx * dg
    if t[LAG] != 0.0:
        return Me, fe, 2.0 * g * dpsi, fe
    if t[FORCING] != 0.0:
        return Me, 0.0, Me * dpsi, fe
    pi = xx * dpsi
    if t[PGATE] != 0.0 and not xd < 0.0:
        pi = 0.0 * pi
    return Me, Me * pi, 0.0, fe


@njit(**_JIT)
def pair_block(P, V, J, C, ra, rb, off, terms, M, f):
    """Every pair ``(ra[p], rb[p])`` of frame-batch rows with the 1-D bank ``terms``; the metric's upper triangle is
    summed first and mirrored once (``M`` is symmetric)."""
    n = J.shape[2]
    T = terms.shape[0]
    jr = np.zeros(n)
    A = np.zeros((2, n, n))
    used = np.zeros(2, dtype=np.bool_)
    gated = True  # every term geometric with both gates: a pair that is not closing is exactly zero
    for t in range(T):
        if not (terms[t, MGATE] != 0.0 and terms[t, PGATE] != 0.0 and terms[t, LAG] == 0.0):
            gated = False
    for p in range(ra.shape[0]):
        a = ra[p]
        b = rb[p]
        d0, d1, d2 = P[a, 0] - P[b, 0], P[a, 1] - P[b, 1], P[a, 2] - P[b, 2]
        v0, v1, v2 = V[a, 0] - V[b, 0], V[a, 1] - V[b, 1], V[a, 2] - V[b, 2]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        dist = dist if dist > 1e-12 else 1e-12
        n0, n1, n2 = d0 / dist, d1 / dist, d2 / dist
        xd = n0 * v0 + n1 * v1 + n2 * v2
        if gated and not xd < 0.0:
            continue
        y = dist - off[p]
        ncl = n0 * (C[a, 0] - C[b, 0]) + n1 * (C[a, 1] - C[b, 1]) + n2 * (C[a, 2] - C[b, 2])
        Jd = ncl + (v0 * v0 + v1 * v1 + v2 * v2 - xd * xd) / dist
        for c in range(n):
            jr[c] = n0 * (J[a, 0, c] - J[b, 0, c]) + n1 * (J[a, 1, c] - J[b, 1, c]) + n2 * (J[a, 2, c] - J[b, 2, c])
        for t in range(T):
            tr = terms[t]
            Me, fg, ff, fe = _bank1(tr, y, xd)
            mJd = Me * Jd
            if tr[LAG] == 0.0 and tr[FORCING] != 0.0:
                ch = 1
                g0 = fg
                g1 = ff + mJd
            else:
                ch = 0
                g0 = fg + mJd
                g1 = ff
            g2 = fe + mJd
            used[ch] = True
            for r in range(n):
                mr = Me * jr[r]
                for c in range(r, n):
                    A[ch, r, c] += mr * jr[c]
                f[0, r] += g0 * jr[r]
                f[1, r] += g1 * jr[r]
                f[2, r] += g2 * jr[r]
    for ch in range(2):
        if used[ch]:
            for r in range(n):
                M[ch, r, r] += A[ch, r, r]
                for c in range(r + 1, n):
                    M[ch, r, c] += A[ch, r, c]
                    M[ch, c, r] += A[ch, r, c]


class PairBlock:
    """Every pair of a ``SpherePairs`` map with its 1-D term bank(s), on the plan's frame batch (``rows``: the
    batch row of each of the map's spheres); the numpy path (``separable.bank_1d``) where a shape has no code."""

    def __init__(self, m, batch, rows, terms):
        self.batch = batch
        rows = np.asarray(rows, dtype=np.int64)
        self.ra, self.rb = rows[np.asarray(m.ia)], rows[np.asarray(m.ib)]  # batch rows of each pair's spheres
        self.off = np.ascontiguousarray(m.offset, dtype=float)
        self.terms = [(t.metric, t.potential, t.role, t.form, t.metric_gate, t.policy_gate) for t in terms]
        self.forcing = [t.form != "lagrangian" and t.role == "forcing" for t in terms]
        banks = [encode(*tt) for tt in self.terms]
        self.kernel = np.array(banks) if all(bk is not None for bk in banks) else None

    def __call__(self, q, qd, M, f):
        b = self.batch
        if self.kernel is not None:
            pair_block(b.P, b.V, b.J, b.C, self.ra, self.rb, self.off, self.kernel, M, f)
            return
        ra, rb = self.ra, self.rb
        d = b.P[ra] - b.P[rb]
        dv = b.V[ra] - b.V[rb]
        dist = np.maximum(np.sqrt(np.einsum("pi,pi->p", d, d)), 1e-12)
        nh = d / dist[:, None]
        xd = np.einsum("pi,pi->p", nh, dv)
        Jd = np.einsum("pi,pi->p", nh, b.C[ra] - b.C[rb]) + (np.einsum("pi,pi->p", dv, dv) - xd * xd) / dist
        Jr = np.einsum("pi,pin->pn", nh, b.J[ra] - b.J[rb])  # (P, n)
        y = dist - self.off
        for args, forcing in zip(self.terms, self.forcing, strict=True):
            Me, fg, ff, fe = bank_1d(*args, y, xd)
            ff = np.zeros_like(Me) if ff is None else ff
            mJd = Me * Jd
            M[1 if forcing else 0] += Jr.T @ (Me[:, None] * Jr)
            g0, g1 = (fg, ff + mJd) if forcing else (fg + mJd, ff)
            f[:3] += np.stack([g0, g1, fe + mJd]) @ Jr
