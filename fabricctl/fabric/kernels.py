"""Compiled kernels of the flat evaluation plan (``plan.py``), one call per block and step.

Every kernel is the plan's maths written as loops (``numba.njit``, ``fastmath`` off, ``cache=True``): the same
formulas as the shapes' ``__call__``/``elementwise`` methods and the terms' ``evaluate`` (the tree), in a
different summation order only. A shape declares its compiled form (``Shape.compiled``: a :class:`Compiled`
kind code of this module and a row of parameters); a term whose shapes have none is evaluated by the tree's
code for its subtree. Every kernel is in this one file, the primitives' distances (maths and encoding in
``maps/primitives.py``) too: numba's on-disk cache is invalidated by a change to a kernel's own source file
only, so kernels that call each other (the pair accumulation, ``_bank1``) must share it.

The kernels accumulate into the plan's ``M (5, n, n)`` and ``f (≥4, n)`` (see ``plan.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fabricctl.fabric.codes import Compiled, encode_1d, encode_bank, encode_iso, needs_3d  # noqa: F401 (re-exported)

JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}
INLINE = {**JIT, "inline": "always"}  # helpers of the per-pair loops: inlined into each kernel (no call per pair)

# ------------------------------------------------------------------------------------------- 1-D shapes
INV_POWER, LIMIT_BARRIER, INSIDE_MARGIN, DEADBAND, LEVEL, HELD_MARGIN = 0, 1, 2, 3, 4, 5
# bank term row: [mkind, m0..m4, pkind, p0..p4, lagrangian, forcing role, metric gate, policy gate, gate band]
LAG, FORCING, MGATE, PGATE, GBAND = 12, 13, 14, 15, 16
BANK_WIDTH = 17


@njit(**JIT)
def _pow(s, p):
    """``s**p``, by repeated squaring for the small integer powers of the barriers (to an ulp of ``pow``)."""
    if p == 2.0:
        return s * s
    if p == 1.0:
        return s
    if p == 8.0:
        s2 = s * s
        s4 = s2 * s2
        return s4 * s4
    if p == 4.0:
        s2 = s * s
        return s2 * s2
    return s**p


@njit(**JIT)
def continued_power(c, p, y0, x):
    """``(f, f')`` of ``c/x^p`` above ``y₀``, its quadratic Taylor polynomial at ``y₀`` below
    (``shapes.continued_power``)."""
    s = x if x > y0 else y0
    f = c / _pow(s, p)
    df = -p * f / s
    if x >= y0:
        return f, df
    d = x - y0
    d2f = (p + 1.0) * (-df) / s
    return f + d * (df + 0.5 * d2f * d), df + d2f * d


@njit(**JIT)
def continued_linear(c, p, y0, x):
    """``(f, f')`` of ``c/x^p`` above ``y₀``, its first-order Taylor polynomial at ``y₀`` below
    (``shapes.continued_power``, ``order=1``): ``|f'| ≤ p c/y₀^(p+1)`` on the whole line."""
    s = x if x > y0 else y0
    f = c / _pow(s, p)
    df = -p * f / s
    if x >= y0:
        return f, df
    return f + (x - y0) * df, df


@njit(**JIT)
def _shape1(kind, a0, a1, a2, a3, a4, x):
    if kind == INV_POWER:
        if a3 != 0.0:
            return continued_linear(a0, a1, a2, x)
        return continued_power(a0, a1, a2, x)
    if kind == INSIDE_MARGIN or kind == HELD_MARGIN:
        z = a3 - x if x < a3 else 0.0  # shapes.InsideMargin (HELD_MARGIN: with an offset a3 ≠ 0)
        if a2 <= 0.0:
            return a0 * z**a1, -a0 * a1 * z ** (a1 - 1.0)
        s = z if z < 0.99 * a2 else 0.99 * a2  # shapes.InsideMargin with a pole a2
        w = 1.0 - s / a2
        df = a0 * s ** (a1 - 1.0) * (a1 * w + s / a2) / (w * w)
        return a0 * s**a1 / w + df * (z - s), -df
    if kind == LEVEL:
        return a0, 0.0
    if kind == DEADBAND:
        zp, zm = a1 * (x - a2), a1 * (-x - a2)
        sp = max(zp, 0.0) + math.log1p(math.exp(-abs(zp)))
        sm = max(zm, 0.0) + math.log1p(math.exp(-abs(zm)))
        return a0 * (sp + sm) / a1, a0 * (0.5 * math.tanh(0.5 * zp) - 0.5 * math.tanh(0.5 * zm))
    z = -a2 * (x - a3)
    softplus = max(z, 0.0) + math.log1p(math.exp(-abs(z)))
    sigmoid = 0.5 * (1.0 + math.tanh(0.5 * z))
    b, db = continued_power(a0, 2.0, a4, x)
    return b + a1 * softplus, db - a1 * a2 * sigmoid


@njit(**INLINE)
def zero_term(t, x, xd):
    """Whether a 1-D term contributes exactly zero at ``(x, ẋ)``: its metric is zero — gated (geometric
    form) while ``ẋ ≥ 0``, or of compact support (``INSIDE_MARGIN``, ``HELD_MARGIN``) at ``x ≥`` its offset —
    so every output is a signed zero and skipping it leaves every sum bit for bit as it is."""
    if t[LAG] == 0.0 and t[MGATE] != 0.0 and not xd < 0.0:
        return True
    k = int(t[0])
    if k == INSIDE_MARGIN:  # offset 0: a constant test (the cubby fabric's hot loop is 10 % slower with t[4])
        return x >= 0.0
    return k == HELD_MARGIN and x >= t[4]


@njit(**INLINE)
def smoothstep(t):
    """``terms.shapes.smoothstep``: ``3t² − 2t³`` for ``t ∈ [0, 1]``."""
    return t * t * (3.0 - 2.0 * t)


@njit(**INLINE)
def smooth_gate(xd, vs, band):
    """``S(−ẏ/(b v))``, ``S(t) = 3t² − 2t³`` on ``[0, 1]``: the C¹ gate on the approach cosine ``ẏ/v`` (``v`` the
    speed of the point the coordinate measures; ``terms.fabric_term.smooth_gate``)."""
    if not xd < 0.0 or not vs > 0.0:
        return 0.0
    c = -xd / (band * vs)
    return smoothstep(1.0 if c > 1.0 else c)


@njit(**JIT)
def _bank1(t, x, xd, vs):
    """``(Me, f_geometry, f_forcing, f_energy)`` of one 1-D term (``SeparableTerm.evaluate``); ``vs`` the reference
    speed of a smooth metric gate (``GBAND > 0``, a geometric-form geometry term)."""
    g, dg = _shape1(int(t[0]), t[1], t[2], t[3], t[4], t[5], x)
    _, dpsi = _shape1(int(t[6]), t[7], t[8], t[9], t[10], t[11], x)
    xx = xd * xd
    if t[MGATE] != 0.0:
        s = 1.0 if xd < 0.0 else 0.0
        if t[GBAND] > 0.0 and t[LAG] == 0.0 and t[FORCING] == 0.0:
            s = smooth_gate(xd, vs, t[GBAND])
        Me = 2.0 * s * g
        fe = s * xx * dg
    else:
        Me = 2.0 * g
        fe = xx * dg
    if t[LAG] != 0.0:  # Lagrangian
        return Me, fe, 2.0 * g * dpsi, fe
    if t[FORCING] != 0.0:  # forcing
        return Me, 0.0, Me * dpsi, fe
    pi = xx * dpsi
    if t[PGATE] != 0.0 and not xd < 0.0:
        pi = 0.0 * pi
    return Me, Me * pi, 0.0, fe


# ------------------------------------------------------------------------------------------- limits
@njit(**JIT)
def limit_block(q, qd, idx, sign, limit, terms, channel, M, f):
    """All coordinate limits ``x_l = s_l (q[i_l] − limit_l)`` with the term bank ``terms`` (a smooth gate's
    reference speed: ``‖q̇‖``)."""
    vs = 0.0
    for i in range(qd.shape[0]):
        vs += qd[i] * qd[i]
    vs = math.sqrt(vs)
    for r in range(idx.shape[0]):
        i = idx[r]
        s = sign[r]
        xd = s * qd[i]
        x = s * (q[i] - limit[r])
        for t in range(terms.shape[0]):
            tr = terms[t]
            if zero_term(tr, x, xd):
                continue  # metric exactly zero: every contribution a signed zero
            Me, fg, ff, fe = _bank1(tr, x, xd, vs)
            M[channel, i, i] += s * s * Me
            f[0, i] += s * fg
            f[1, i] += s * ff
            f[2, i] += s * fe


# ------------------------------------------------------------------------------------------- boxes
@njit(**INLINE)
def accumulate_leaf(terms, y, xd, vs, Jd, nw, A, H):
    """One 1-D leaf ``(y, ẏ, J̇q̇)`` with gradient ``nw`` in its base (a sphere–obstacle pair: the world normal)
    and the 1-D bank ``terms``: adds ``m n nᵀ`` to ``A[channel]`` and the leaf forces (each with its ``m J̇q̇``)
    times ``n`` to ``H``; ``vs`` the smooth gates' speed."""
    for t in range(terms.shape[0]):
        tr = terms[t]
        if zero_term(tr, y, xd):
            continue
        Me, fg, ff, fe = _bank1(tr, y, xd, vs)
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
        for i in range(nw.shape[0]):
            mi = Me * nw[i]
            for j in range(nw.shape[0]):
                A[ch, i, j] += mi * nw[j]
            H[0, i] += g0 * nw[i]
            H[1, i] += g1 * nw[i]
            H[2, i] += g2 * nw[i]


@njit(**INLINE)
def accumulate_pair(terms, y, xd, vs, Jd, nw, A, H):
    """One sphere–obstacle pair ``(y, ẏ, J̇q̇)`` with world normal ``nw`` and the 1-D bank ``terms``: adds
    ``m n nᵀ`` to ``A[channel]`` and the leaf forces (each with its ``m J̇q̇``) times ``n`` to ``H``
    (:func:`accumulate_leaf` in three dimensions, written out for the compiler)."""
    for t in range(terms.shape[0]):
        tr = terms[t]
        if zero_term(tr, y, xd):
            continue
        Me, fg, ff, fe = _bank1(tr, y, xd, vs)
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
        for i in range(3):
            mi = Me * nw[i]
            for j in range(3):
                A[ch, i, j] += mi * nw[j]
            H[0, i] += g0 * nw[i]
            H[1, i] += g1 * nw[i]
            H[2, i] += g2 * nw[i]


@njit(**JIT)
def channel_used(terms, ch):
    """Whether a term of the bank puts its metric into channel ``ch`` (0 geometry, 1 forcing)."""
    for t in range(terms.shape[0]):
        if (1 if (terms[t, LAG] == 0.0 and terms[t, FORCING] != 0.0) else 0) == ch:
            return True
    return False


@njit(**JIT)
def pull_sphere(J, k, terms, A, H, AJ, M, f):
    """``M[ch] += J_kᵀ A[ch] J_k`` for the channels the bank uses and ``f[:3] += H J_k``."""
    n = J.shape[2]
    for ch in range(2):
        if not channel_used(terms, ch):
            continue
        for i in range(3):
            for c in range(n):
                AJ[i, c] = A[ch, i, 0] * J[k, 0, c] + A[ch, i, 1] * J[k, 1, c] + A[ch, i, 2] * J[k, 2, c]
        for a in range(n):
            ja0, ja1, ja2 = J[k, 0, a], J[k, 1, a], J[k, 2, a]
            for c in range(n):
                M[ch, a, c] += ja0 * AJ[0, c] + ja1 * AJ[1, c] + ja2 * AJ[2, c]
    for c in range(3):
        for a in range(n):
            f[c, a] += H[c, 0] * J[k, 0, a] + H[c, 1] * J[k, 1, a] + H[c, 2] * J[k, 2, a]


@njit(**JIT)
def pairs_block(J, rows, y, xd, vs, Jd, n, terms, M, f):
    """Sphere–obstacle pairs given as ``y, ẏ, J̇q̇`` and relative speeds ``v`` ``(S, K)`` with world normals ``n``
    ``(3, S, K)`` (coal's), for spheres ``rows[k]`` of the frame batch, with the 1-D bank ``terms``, pulled back as
    ``box_block``."""
    nv = J.shape[2]
    A = np.zeros((2, 3, 3))
    H = np.zeros((3, 3))
    AJ = np.zeros((3, nv))
    nw = np.zeros(3)
    for kk in range(rows.shape[0]):
        A[:] = 0.0
        H[:] = 0.0
        for s in range(y.shape[0]):
            for i in range(3):
                nw[i] = n[i, s, kk]
            accumulate_pair(terms, y[s, kk], xd[s, kk], vs[s, kk], Jd[s, kk], nw, A, H)
        pull_sphere(J, rows[kk], terms, A, H, AJ, M, f)


@njit(**JIT)
def box_cull_mode(terms):
    """How the box broad phase may skip a pair for the bank ``terms`` (the terms :func:`zero_term` zeroes): 0
    never (a term neither metric-gated nor of compact support: an ungated barrier), else a bit set — 1: needs
    ``ẏ ≥ 0`` (a gated term that is not ``INSIDE_MARGIN``), 2: needs ``y ≥ h`` (an ``INSIDE_MARGIN`` term that
    is not gated), 4: needs either (gated and ``INSIDE_MARGIN``); and ``h``, the largest offset of the bank's
    ``INSIDE_MARGIN`` terms (where the last of them starts)."""
    mode, h = 0, 0.0
    for t in range(terms.shape[0]):
        g = terms[t, LAG] == 0.0 and terms[t, MGATE] != 0.0
        im = int(terms[t, 0]) == INSIDE_MARGIN or int(terms[t, 0]) == HELD_MARGIN
        if not g and not im:
            return 0, 0.0
        mode |= 4 if (g and im) else (1 if g else 2)
        if im:
            h = max(h, terms[t, 4])
    return mode, h


@njit(**JIT)
def box_block(P, V, J, C, rows, R, cen, half, vel, acc, off, rho, cull, terms, M, f):
    """Every sphere ``rows[k]`` of the frame batch against every box, with the 1-D bank ``terms``, pulled
    back as ``Σ_k J_kᵀ (Σ_b m n nᵀ) J_k`` and ``Σ_k J_kᵀ Σ_b f n`` (``_BoxBlock``). The pair accumulation and
    pull-back of :func:`accumulate_pair` / :func:`pull_sphere` are written out here: the hot loop of the cubby
    fabric, 1.4× faster so (the same operations, bit for bit). Box ``b`` translating at ``vel[b]`` with ``acc[b]``:
    the sphere's motion relative to it (``fabric/inputs.py``; zero rows give the static box bit for bit).

    Broad phase (``cull``): a pair is skipped where :func:`zero_term` would skip every term of the bank, certified
    by the box's bounding ball ``(c_b, ρ_b)`` (``ρ_b = ‖h_b‖`` + 1 µm, ``_BoxBlock``): ``ẏ ≥ 0`` where the sphere
    recedes from the whole ball, ``(p − c)·w ≥ ρ‖w‖`` with ``w = ṗ − v_b`` (``n·w ≥ 0`` for every point of the ball,
    with 1 µm to spare over the rounding of ``ẏ``; a ``w`` whose ``‖w‖²`` underflows is never certified), and ``y ≥
    h`` where ``‖p − c‖ − ρ − off ≥ h`` (:func:`box_cull_mode`). A pair the ball does not certify has its ``(y, ẏ)``
    computed first (the same operations as below) and is skipped where :func:`zero_term` holds for every term
    (before its ``J̇q̇``, normal and terms). A skipped pair adds nothing, as the skipped terms did; a channel no
    pair of a sphere added to is not pulled back (its ``A[ch]`` is zero: it would add ``+0``, and ``M``, ``f`` hold
    no ``−0``)."""
    K = rows.shape[0]
    B = R.shape[0]
    n = J.shape[2]
    T = terms.shape[0]
    mode, hold = box_cull_mode(terms) if cull else (0, 0.0)
    A = np.zeros((2, 3, 3))
    H = np.zeros((3, 3))
    AJ = np.zeros((3, n))
    u = np.zeros(3)
    v = np.zeros(3)
    cl = np.zeros(3)
    nl = np.zeros(3)
    nw = np.zeros(3)
    used = np.zeros(2, dtype=np.bool_)
    hit = np.zeros(2, dtype=np.bool_)  # with cull: a term added to A[ch] (else A[ch] = 0, its pull-back adds +0)
    for t in range(T):
        used[1 if (terms[t, LAG] == 0.0 and terms[t, FORCING] != 0.0) else 0] = True
    for kk in range(K):
        k = rows[kk]
        A[:] = 0.0
        H[:] = 0.0
        p0, p1, p2 = P[k, 0], P[k, 1], P[k, 2]
        hit[:] = False
        for b in range(B):
            if mode != 0:
                d0, d1, d2 = p0 - cen[b, 0], p1 - cen[b, 1], p2 - cen[b, 2]
                w0, w1, w2 = V[k, 0] - vel[b, 0], V[k, 1] - vel[b, 1], V[k, 2] - vel[b, 2]
                ww = w0 * w0 + w1 * w1 + w2 * w2
                rec = (ww > 1e-280 or (w0 == 0.0 and w1 == 0.0 and w2 == 0.0)) and (
                    d0 * w0 + d1 * w1 + d2 * w2 >= rho[b] * math.sqrt(ww))
                skip = rec if mode & 1 else True  # every gated term needs ẏ ≥ 0
                if skip and mode & 6:
                    out = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rho[b] - off[kk] >= hold
                    if mode & 2:  # every INSIDE_MARGIN term needs y ≥ its offset
                        skip = out
                    if mode & 4:  # a gated INSIDE_MARGIN term either
                        skip = skip and (rec or out)
                if skip:
                    continue
            for j in range(3):
                u[j] = R[b, 0, j] * (p0 - cen[b, 0]) + R[b, 1, j] * (p1 - cen[b, 1]) + R[b, 2, j] * (p2 - cen[b, 2])
                v[j] = (R[b, 0, j] * (V[k, 0] - vel[b, 0]) + R[b, 1, j] * (V[k, 1] - vel[b, 1])
                        + R[b, 2, j] * (V[k, 2] - vel[b, 2]))
            dd = 0.0
            for j in range(3):
                h = half[b, j]
                w = u[j] if u[j] < h else h
                w = w if w > -h else -h
                nl[j] = u[j] - w
                dd += nl[j] * nl[j]
            dist = math.sqrt(dd)
            dist = dist if dist > 1e-12 else 1e-12
            y = dist - off[kk]
            xd = 0.0
            for j in range(3):
                nl[j] = nl[j] / dist
                xd += nl[j] * v[j]
            if cull:  # narrow phase: the pair's own (y, ẏ), the values below; every term zero → nothing to add
                live = False
                for t in range(T):
                    if not zero_term(terms[t], y, xd):
                        live = True
                        break
                if not live:
                    continue
            for j in range(3):
                cl[j] = (R[b, 0, j] * (C[k, 0] - acc[b, 0]) + R[b, 1, j] * (C[k, 1] - acc[b, 1])
                         + R[b, 2, j] * (C[k, 2] - acc[b, 2]))
            vv = 0.0
            ncl = 0.0
            for j in range(3):
                ncl += nl[j] * cl[j]
                if abs(u[j]) >= half[b, j]:
                    vv += v[j] * v[j]
            Jd = ncl + (vv - xd * xd) / dist
            vs = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            for i in range(3):
                nw[i] = R[b, i, 0] * nl[0] + R[b, i, 1] * nl[1] + R[b, i, 2] * nl[2]
            for t in range(T):
                tr = terms[t]
                if zero_term(tr, y, xd):
                    continue
                Me, fg, ff, fe = _bank1(tr, y, xd, vs)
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
                hit[ch] = True
                for i in range(3):
                    mi = Me * nw[i]
                    for j in range(3):
                        A[ch, i, j] += mi * nw[j]
                    H[0, i] += g0 * nw[i]
                    H[1, i] += g1 * nw[i]
                    H[2, i] += g2 * nw[i]
        if cull and not (hit[0] or hit[1]):
            continue
        for ch in range(2):
            if not (hit[ch] if cull else used[ch]):
                continue
            for i in range(3):
                for c in range(n):
                    AJ[i, c] = A[ch, i, 0] * J[k, 0, c] + A[ch, i, 1] * J[k, 1, c] + A[ch, i, 2] * J[k, 2, c]
            for a in range(n):
                ja0, ja1, ja2 = J[k, 0, a], J[k, 1, a], J[k, 2, a]
                for c in range(n):
                    M[ch, a, c] += ja0 * AJ[0, c] + ja1 * AJ[1, c] + ja2 * AJ[2, c]
        for c in range(3):
            for a in range(n):
                f[c, a] += H[c, 0] * J[k, 0, a] + H[c, 1] * J[k, 1, a] + H[c, 2] * J[k, 2, a]


# ------------------------------------------------------------------------------------------- isotropic terms
# metric kinds
M_CONSTANT, M_RBF, M_TANH, M_EXTRACTION, M_COLUMN, M_COLUMN_RBF = 0, 1, 2, 3, 4, 5
# potential kinds
P_SMOOTHNORM, P_FRONTPLANE, P_ARC, P_LINE = 0, 1, 2, 3
# term row: [mkind, pkind, kind (0 geometry, 1 forcing, 2 Lagrangian), metric gate, policy gate]
ISO_WIDTH = 24


@njit(**JIT)
def _axis(x0, x1, x2, pr, j):
    """Centre-line distance ``y₂`` of ``x`` to the line through ``pr[j:j+3]`` along ``pr[j+3:j+6]``, its
    unit gradient and the signed front-plane distance."""
    d0, d1, d2 = x0 - pr[j], x1 - pr[j + 1], x2 - pr[j + 2]
    n0, n1, n2 = pr[j + 3], pr[j + 4], pr[j + 5]
    dn = d0 * n0 + d1 * n1 + d2 * n2
    r0, r1, r2 = d0 - dn * n0, d1 - dn * n1, d2 - dn * n2
    y2 = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if y2 > 1e-12:
        return y2, r0 / y2, r1 / y2, r2 / y2, dn
    return y2, 0.0, 0.0, 0.0, dn


@njit(**INLINE)
def _ramp(z, z0, band):
    """``terms.cubby.ramp``: ``(S, dS/dz)`` of ``step(z < z₀)`` smoothed over ``band`` (``z < z₀`` here)."""
    if band <= 0.0 or z <= z0 - band:
        return 1.0, 0.0
    t = (z0 - z) / band
    return smoothstep(t), -6.0 * t * (1.0 - t) / band


@njit(**JIT)
def _metric(kind, pr, z, dg):
    """``(g, on)`` of a metric shape at ``z`` (its gradient into ``dg``); ``on`` false for a metric that is
    switched off (exactly zero with a zero gradient)."""
    d = z.shape[0]
    if kind == M_CONSTANT:
        dg[:] = 0.0
        return pr[0], True
    zz = 0.0
    for i in range(d):
        zz += z[i] * z[i]
    if kind == M_RBF:
        e = math.exp(-(pr[2] ** 2) * zz)
        c = -2.0 * pr[2] ** 2 * (pr[0] - pr[1]) * e
        for i in range(d):
            dg[i] = c * z[i]
        return (pr[0] - pr[1]) * e + pr[1], True
    if kind == M_TANH:
        r = math.sqrt(zz)
        t = math.tanh(-pr[2] * (r - pr[3]))
        s = 0.5 * (t + 1.0)
        c = (pr[0] - pr[1]) * (-0.5 * pr[2] * (1.0 - t * t))
        for i in range(d):
            dg[i] = c * (z[i] / r) if r > 1e-12 else 0.0
        return (pr[0] - pr[1]) * s + pr[1], True
    if kind == M_EXTRACTION:
        yc, c0, c1, c2, y1 = _axis(z[0], z[1], z[2], pr, 0)
        if y1 >= pr[7] or yc >= pr[6]:
            return 0.0, False
        y2, g0, g1, g2, _ = _axis(z[0], z[1], z[2], pr, 8)
        al = pr[16]
        t = math.tanh(al * (y2 - pr[17]))
        c = pr[14] * (0.5 * al * (1.0 - t * t))
        m = pr[14] * (0.5 * (t + 1.0)) + pr[15]
        if pr[18] <= 0.0:  # steps
            dg[0], dg[1], dg[2] = c * g0, c * g1, c * g2
            return m, True
        w1, dw1 = _ramp(y1, pr[7], pr[18])
        wc, dwc = _ramp(yc, pr[6], pr[18])
        w, a1, ac = w1 * wc, m * dw1 * wc, m * w1 * dwc
        dg[0] = w * c * g0 + a1 * pr[3] + ac * c0
        dg[1] = w * c * g1 + a1 * pr[4] + ac * c1
        dg[2] = w * c * g2 + a1 * pr[5] + ac * c2
        return w * m, True
    # column metrics: x = z + origin
    y2, g0, g1, g2, dn = _axis(z[0] + pr[0], z[1] + pr[1], z[2] + pr[2], pr, 3)
    t = math.tanh(-1.0 * pr[9] * (y2 - pr[10]))
    s = 0.5 * (t + 1.0)
    ds = 0.5 * -1.0 * pr[9] * (1.0 - t * t)
    if kind == M_COLUMN_RBF:
        mh, ml, am = pr[11], pr[12], pr[13]
        e = math.exp(-(am**2) * zz)
        c = -2.0 * am**2 * (mh - ml) * e
        b = (mh - ml) * e + ml
        u = 1.0 - s
        dg[0] = c * z[0] * u - b * ds * g0
        dg[1] = c * z[1] * u - b * ds * g1
        dg[2] = c * z[2] * u - b * ds * g2
        return b * u, True
    if dn >= pr[13]:
        return 0.0, False
    c = (pr[11] - pr[12]) * ds
    m = (pr[11] - pr[12]) * s + pr[12]
    w, dw = _ramp(dn, pr[13], pr[14])
    dg[0], dg[1], dg[2] = w * c * g0 + m * dw * pr[6], w * c * g1 + m * dw * pr[7], w * c * g2 + m * dw * pr[8]
    return w * m, True


@njit(**JIT)
def _potential(kind, pr, z, dp):
    d = z.shape[0]
    if kind == P_SMOOTHNORM:
        zz = 0.0
        for i in range(d):
            zz += z[i] * z[i]
        r = math.sqrt(zz)
        scale = pr[0] * (math.tanh(pr[1] * r) / r if r > 1e-9 else pr[1])
        for i in range(d):
            dp[i] = scale * z[i]
        return
    if kind == P_ARC:  # shapes.ArcNorm: pr = [k, α_ψ, chord 2a, u_c]
        zz = 0.0
        for i in range(d):
            zz += z[i] * z[i]
        r = math.sqrt(zz)
        u = min(r / pr[2], pr[3])
        slope = 1.0 / math.sqrt(1.0 - u * u)
        if r <= pr[2] * pr[3]:
            s = pr[2] * math.asin(u)
        else:
            s = pr[2] * math.asin(pr[3]) + (r - pr[2] * pr[3]) * slope
        scale = pr[0] * slope * (math.tanh(pr[1] * s) / r if r > 1e-9 else pr[1])
        for i in range(d):
            dp[i] = scale * z[i]
        return
    if kind == P_LINE:  # approach.LinePotential: pr = [k, α_ψ, origin x_w (3), line point g (3), n (3), α_s, r]
        zz = 0.0
        for i in range(3):
            zz += z[i] * z[i]
        r = math.sqrt(zz)
        a = pr[1]
        psi = pr[0] * (r + math.log1p(math.exp(-2.0 * a * r)) / a)
        scale = pr[0] * (math.tanh(a * r) / r if r > 1e-9 else a)
        e0 = z[0] + pr[2] - pr[5]
        e1 = z[1] + pr[3] - pr[6]
        e2 = z[2] + pr[4] - pr[7]
        en = e0 * pr[8] + e1 * pr[9] + e2 * pr[10]
        e0, e1, e2 = e0 - en * pr[8], e1 - en * pr[9], e2 - en * pr[10]
        t = math.tanh(-pr[11] * ((e0 * e0 + e1 * e1 + e2 * e2) / pr[12] - pr[12]))  # ζ = (y₂² − r²)/r
        gate = 1.0 - 0.5 * (t + 1.0)
        dgate = pr[11] * (1.0 - t * t) * psi / pr[12]
        dp[0] = gate * scale * z[0] + dgate * e0
        dp[1] = gate * scale * z[1] + dgate * e1
        dp[2] = gate * scale * z[2] + dgate * e2
        return
    y1 = (z[0] - pr[0]) * pr[3] + (z[1] - pr[1]) * pr[4] + (z[2] - pr[2]) * pr[5]
    s = y1 + pr[6]
    sigmoid = 0.5 * (1.0 + math.tanh(0.5 * (-pr[9] * (s - pr[10]))))
    g = continued_power(pr[7], 2.0, pr[11], s)[1] - pr[8] * pr[9] * sigmoid
    dp[0], dp[1], dp[2] = g * pr[3], g * pr[4], g * pr[5]


@njit(**JIT)
def iso_block(x, xd, J, C, frame, flags, origin, mprm, pprm, execution, M, f):
    """Isotropic terms on one base (``_PointBlock``): ``Me = 2 s g`` summed to scalars in base coordinates,
    pulled back once, ``M += m JᵀJ`` and ``f += Jᵀ(f_base + m J̇q̇)`` (``frame``), or ``J = I`` (root)."""
    d = x.shape[0]
    n = M.shape[1]
    z = np.empty(d)
    dg = np.empty(d)
    dp = np.empty(d)
    Fb = np.zeros((4, d))
    xx = 0.0
    for i in range(d):
        xx += xd[i] * xd[i]
    gate = 1.0 if xd[0] < 0.0 else 0.0
    mg = 0.0
    mf = 0.0
    for t in range(flags.shape[0]):
        for i in range(d):
            z[i] = x[i] - origin[t, i]
        g, on = _metric(int(flags[t, 0]), mprm[t], z, dg)
        if not on:
            continue  # metric off: every contribution exactly zero
        _potential(int(flags[t, 1]), pprm[t], z, dp)
        kind = int(flags[t, 2])
        g0 = g
        if flags[t, 3] != 0.0:
            g = gate * g
            for i in range(d):
                dg[i] = gate * dg[i]
        me = 2.0 * g
        dd = 0.0
        for i in range(d):
            dd += dg[i] * xd[i]
        if kind == 0:
            mg += me
            c = me * (gate if flags[t, 4] != 0.0 else 1.0) * xx
            for i in range(d):
                Fb[0, i] += c * dp[i]
        elif kind == 1:
            mf += me
            for i in range(d):
                Fb[1, i] += me * dp[i]
        else:
            mg += me
            for i in range(d):
                Fb[0, i] += 2.0 * xd[i] * dd - xx * dg[i]
                Fb[1, i] += 2.0 * g0 * dp[i]
        for i in range(d):
            Fb[2, i] += 2.0 * xd[i] * dd - xx * dg[i]
    if not frame:
        for i in range(n):
            M[0, i, i] += mg
            M[1, i, i] += mf
            M[3, i, i] += execution
            f[0, i] += Fb[0, i]
            f[1, i] += Fb[1, i]
            f[2, i] += Fb[2, i]
        return
    me = mg + mf
    for i in range(d):
        Fb[0, i] += mg * C[i]
        Fb[1, i] += mf * C[i]
        Fb[2, i] += me * C[i]
        Fb[3, i] = execution * C[i]
    for a in range(n):
        for c in range(n):
            s = 0.0
            for i in range(d):
                s += J[i, a] * J[i, c]
            M[0, a, c] += mg * s
            M[1, a, c] += mf * s
            M[3, a, c] += execution * s
        for r in range(4):
            s = 0.0
            for i in range(d):
                s += Fb[r, i] * J[i, a]
            f[r, a] += s


# ------------------------------------------------------------------------------------------- sphere pairs
@njit(**JIT)
def pair_block(P, V, J, C, ra, rb, off, terms, M, f):
    """Every pair ``(ra[p], rb[p])`` of frame-batch rows (``SpherePairs``: ``d = P_a − P_b``, ``n̂ = d/‖d‖``,
    ``y = ‖d‖ − off_p``, ``ẏ = n̂ᵀ(V_a − V_b)``, ``J̇q̇ = n̂ᵀ(C_a − C_b) + (‖ḋ‖² − ẏ²)/‖d‖``, the row
    ``j = n̂ᵀ(J_a − J_b)``) with the 1-D bank ``terms``, one rank-one update per pair; the metric's upper triangle
    is summed first and mirrored once (``M`` is symmetric)."""
    n = J.shape[2]
    T = terms.shape[0]
    jr = np.zeros(n)
    A = np.zeros((2, n, n))
    used = np.zeros(2, dtype=np.bool_)
    for p in range(ra.shape[0]):
        a = ra[p]
        b = rb[p]
        d0, d1, d2 = P[a, 0] - P[b, 0], P[a, 1] - P[b, 1], P[a, 2] - P[b, 2]
        v0, v1, v2 = V[a, 0] - V[b, 0], V[a, 1] - V[b, 1], V[a, 2] - V[b, 2]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        dist = dist if dist > 1e-12 else 1e-12
        n0, n1, n2 = d0 / dist, d1 / dist, d2 / dist
        xd = n0 * v0 + n1 * v1 + n2 * v2
        y = dist - off[p]
        live = False
        for t in range(T):
            if not zero_term(terms[t], y, xd):
                live = True
        if not live:
            continue  # every term's metric exactly zero
        ncl = n0 * (C[a, 0] - C[b, 0]) + n1 * (C[a, 1] - C[b, 1]) + n2 * (C[a, 2] - C[b, 2])
        vv = v0 * v0 + v1 * v1 + v2 * v2
        Jd = ncl + (vv - xd * xd) / dist
        vs = math.sqrt(vv)
        for c in range(n):
            jr[c] = n0 * (J[a, 0, c] - J[b, 0, c]) + n1 * (J[a, 1, c] - J[b, 1, c]) + n2 * (J[a, 2, c] - J[b, 2, c])
        for t in range(T):
            tr = terms[t]
            if zero_term(tr, y, xd):
                continue
            Me, fg, ff, fe = _bank1(tr, y, xd, vs)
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


# ------------------------------------------------------------------------------------------- sphere distances
@njit(**JIT)
def sphere_distance_block(x, xd, J, C, k, frame, centers, radii, vel, acc, terms, M, f):
    """Every ``maps.basic.SphereDistance`` of one base (state ``x, ẋ``; a frame point ``k`` of a batch with ``J``,
    ``C = J̇q̇`` if ``frame``, else the root, ``J = I``) with the 1-D bank ``terms``: per sphere ``y = ‖x − c‖/r − 1``,
    gradient ``n/r``, ``ẏ = n·ẋ/r``, ``J̇q̇ = n·C/r + (‖ẋ‖² − (n·ẋ)²)/(r ‖x − c‖)``, summed in the base and
    pulled back once; sphere ``j`` moving at ``vel[j]`` with ``acc[j]``: ``ẋ → ẋ − vel[j]``, ``C → C − acc[j]``."""
    d = x.shape[0]
    A = np.zeros((2, d, d))
    H = np.zeros((3, d))
    g = np.zeros(d)
    for j in range(centers.shape[0]):
        xx = 0.0
        for i in range(d):
            xx += (xd[i] - vel[j, i]) * (xd[i] - vel[j, i])
        dd = 0.0
        for i in range(d):
            dd += (x[i] - centers[j, i]) ** 2
        dist = math.sqrt(dd)
        r = radii[j]
        nx = 0.0
        nc = 0.0
        for i in range(d):
            ni = (x[i] - centers[j, i]) / dist
            nx += ni * (xd[i] - vel[j, i])
            nc += ni * (C[i] - acc[j, i])
            g[i] = ni / r
        Jd = nc / r + (xx - nx * nx) / (r * dist)
        accumulate_leaf(terms, dist / r - 1.0, nx / r, math.sqrt(xx) / r, Jd, g, A, H)
    if frame:
        AJ = np.zeros((3, J.shape[2]))
        pull_sphere(J, k, terms, A, H, AJ, M, f)
        return
    for ch in range(2):
        for a in range(d):
            for b in range(d):
                M[ch, a, b] += A[ch, a, b]
    for c in range(3):
        for a in range(d):
            f[c, a] += H[c, a]


# ------------------------------------------------------------------------------------------- primitives
# sphere–primitive distances (maps/primitives.py: the maths and the encoding)
SPHERE, CAPSULE, CYLINDER = 0, 1, 2


@njit(**JIT)
def prim_distance(kind, a, h, u, v, cl, nl):
    """``(δ, ẏ, J̇q̇)`` of one sphere centre in the shape's frame (``u``, ``v``, ``cl = RᵀJ̇_p q̇``); the local
    normal into ``nl``."""
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    if kind == SPHERE:
        r = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        r = r if r > 1e-12 else 1e-12
        for j in range(3):
            nl[j] = u[j] / r
        delta = r - a
        xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
        curv = (vv - xd * xd) / r
    elif kind == CAPSULE:
        wz = u[2] if u[2] < h else h
        wz = wz if wz > -h else -h
        d2 = u[2] - wz
        r = math.sqrt(u[0] * u[0] + u[1] * u[1] + d2 * d2)
        r = r if r > 1e-12 else 1e-12
        nl[0], nl[1], nl[2] = u[0] / r, u[1] / r, d2 / r
        delta = r - a
        xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
        m = v[0] * v[0] + v[1] * v[1] + (v[2] * v[2] if abs(u[2]) >= h else 0.0)
        curv = (m - xd * xd) / r
    else:
        rho = math.sqrt(u[0] * u[0] + u[1] * u[1])
        if rho > 1e-12:
            e0, e1 = u[0] / rho, u[1] / rho
        else:
            e0, e1 = 1.0, 0.0
        tv = -e1 * v[0] + e0 * v[1]
        az = abs(u[2])
        sz = 1.0 if u[2] >= 0.0 else -1.0
        side = rho > a
        face = az > h
        if side and face:  # rim
            d0, d1, d2 = (rho - a) * e0, (rho - a) * e1, u[2] - sz * h
            r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            nl[0], nl[1], nl[2] = d0 / r, d1 / r, d2 / r
            delta = r
            xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
            curv = (vv - xd * xd - (a / rho) * tv * tv) / r
            return delta, xd, nl[0] * cl[0] + nl[1] * cl[1] + nl[2] * cl[2] + curv
        if not side and not face:  # inside: the nearer of side and face
            side = a - rho <= h - az
        if side:
            nl[0], nl[1], nl[2] = e0, e1, 0.0
            delta = rho - a
            curv = tv * tv / rho if rho > 1e-12 else 0.0
        else:
            nl[0], nl[1], nl[2] = 0.0, 0.0, sz
            delta = az - h
            curv = 0.0
        xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
    return delta, xd, nl[0] * cl[0] + nl[1] * cl[1] + nl[2] * cl[2] + curv


@njit(**JIT)
def prim_receding(p0, p1, p2, w0, w1, w2, c, rho):
    """Whether a sphere centre at ``p`` moving at ``ṗ = w`` recedes from every point of the ball ``(c, ρ)``:
    ``(p − c)·ṗ ≥ ρ‖ṗ‖`` (then ``ẏ = n·ṗ ≥ 0`` for every normal a shape inside the ball can have)."""
    s = (p0 - c[0]) * w0 + (p1 - c[1]) * w1 + (p2 - c[2]) * w2
    return s >= rho * math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)


@njit(**JIT)
def prim_vanishes(p0, p1, p2, w0, w1, w2, c, rho, off, gated, reach):
    """Whether every term of the bank is exactly zero for a sphere (centre ``p``, velocity ``w``, ``off = r +
    margin``) against any shape inside the ball ``(c, ρ)``: gated terms while receding, terms of compact
    support beyond their reach."""
    rec = prim_receding(p0, p1, p2, w0, w1, w2, c, rho)
    lb = math.sqrt((p0 - c[0]) ** 2 + (p1 - c[1]) ** 2 + (p2 - c[2]) ** 2) - rho - off
    for t in range(gated.shape[0]):
        if not ((gated[t] and rec) or lb >= reach[t]):
            return False
    return True


@njit(**JIT)
def _prim_local(R, b, c, x0, x1, x2, out):
    for j in range(3):
        out[j] = R[b, 0, j] * (x0 - c[0]) + R[b, 1, j] * (x1 - c[1]) + R[b, 2, j] * (x2 - c[2])


@njit(**JIT)
def prim_pairs(P, V, C, kinds, cen, R, dims, vel, acc, off, y, xd, Jd, n):
    """``y, ẏ, J̇q̇`` ``(S, K)`` and world normals ``n`` ``(3, S, K)`` of spheres ``P, V, C`` ``(K, 3)`` (the tree's
    map), ``off[k] = r_k + margin``; shape ``s`` translating at ``vel[s]`` with ``acc[s]`` (relative motion)."""
    u = np.zeros(3)
    v = np.zeros(3)
    cl = np.zeros(3)
    nl = np.zeros(3)
    for s in range(kinds.shape[0]):
        for k in range(P.shape[0]):
            _prim_local(R, s, cen[s], P[k, 0], P[k, 1], P[k, 2], u)
            _prim_local(R, s, vel[s], V[k, 0], V[k, 1], V[k, 2], v)
            _prim_local(R, s, acc[s], C[k, 0], C[k, 1], C[k, 2], cl)
            delta, yd, jd = prim_distance(kinds[s], dims[s, 0], dims[s, 1], u, v, cl, nl)
            y[s, k] = delta - off[k]
            xd[s, k] = yd
            Jd[s, k] = jd
            for i in range(3):
                n[i, s, k] = R[s, i, 0] * nl[0] + R[s, i, 1] * nl[1] + R[s, i, 2] * nl[2]


@njit(**JIT)
def prim_block(P, V, J, C, rows, kinds, cen, R, dims, vel, acc, rho, off, cull, gated, reach, terms, M, f):
    """Every sphere ``rows[k]`` of the frame batch against every primitive with the 1-D bank ``terms``,
    pulled back as the box kernel's; with ``cull`` the pairs that :func:`prim_vanishes` are skipped (judged on
    the relative velocity of a moving shape, ``vel[s]``)."""
    K = rows.shape[0]
    n = J.shape[2]
    A = np.zeros((2, 3, 3))
    H = np.zeros((3, 3))
    AJ = np.zeros((3, n))
    u = np.zeros(3)
    v = np.zeros(3)
    cl = np.zeros(3)
    nl = np.zeros(3)
    nw = np.zeros(3)
    zero = np.zeros(3)
    for kk in range(K):
        k = rows[kk]
        A[:] = 0.0
        H[:] = 0.0
        p0, p1, p2 = P[k, 0], P[k, 1], P[k, 2]
        hit = False
        for s in range(kinds.shape[0]):
            w0, w1, w2 = V[k, 0] - vel[s, 0], V[k, 1] - vel[s, 1], V[k, 2] - vel[s, 2]
            if cull and prim_vanishes(p0, p1, p2, w0, w1, w2, cen[s], rho[s], off[kk], gated, reach):
                continue
            hit = True
            _prim_local(R, s, cen[s], p0, p1, p2, u)
            _prim_local(R, s, zero, w0, w1, w2, v)
            _prim_local(R, s, acc[s], C[k, 0], C[k, 1], C[k, 2], cl)
            delta, xd, Jd = prim_distance(kinds[s], dims[s, 0], dims[s, 1], u, v, cl, nl)
            for i in range(3):
                nw[i] = R[s, i, 0] * nl[0] + R[s, i, 1] * nl[1] + R[s, i, 2] * nl[2]
            accumulate_pair(terms, delta - off[kk], xd, math.sqrt(w0 * w0 + w1 * w1 + w2 * w2), Jd, nw, A, H)
        if hit:
            pull_sphere(J, k, terms, A, H, AJ, M, f)


# ------------------------------------------------------------------------------------------- moving obstacles
# the moving-obstacle barrier's row (terms/moving_barrier.py: the maths; codes.encode_moving: the layout)
MV_DAMPING, MV_REACH, MV_DEPTH, MV_GATE = 12, 13, 14, 15
MOVING_WIDTH = 16


@njit(**INLINE)
def moving_zero(t, y, xd, r):
    """Whether the moving barrier contributes exactly zero on a pair: its metric ``2 s(ẏ) w G_b`` and its
    energy force ``[ṙ < 0] ṙ² (w G_b)'`` both vanish — not approaching (``ẏ ≥ 0``: ``s = 0``) while the robot
    itself does not approach (``ṙ ≥ 0``), or deeper than ``D`` (``w = w' = 0``)."""
    return (not xd < 0.0 and not r < 0.0) or not 1.0 + y / t[MV_DEPTH] > 0.0


@njit(**JIT)
def moving_leaf(t, y, xd, r, co):
    """``(M, f_geometry, f_forcing, f_energy)`` of the moving barrier on one pair (``MovingBarrier.evaluate``):
    ``y``, the relative ``ẏ``, the robot's own ``ṙ`` and the obstacle's curvature share ``c_o``. Its energy metric
    is its geometry metric ``M`` and its forcing metric zero."""
    g, dg = _shape1(int(t[0]), t[1], t[2], t[3], t[4], t[5], y)
    _, dpsi = _shape1(int(t[6]), t[7], t[8], t[9], t[10], t[11], y)
    D = t[MV_DEPTH]
    u = 1.0 + y / D
    u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
    w = smoothstep(u)
    dw = 6.0 * u * (1.0 - u) / D if (u > 0.0 and u < 1.0) else 0.0
    wg = w * g
    dwg = dw * g + w * dg
    s = -xd / t[MV_GATE]
    s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
    M = 2.0 * smoothstep(s) * wg
    rr = r * r if r < 0.0 else 0.0
    b = y / t[MV_REACH]
    b = 0.0 if b < 0.0 else (1.0 if b > 1.0 else b)
    beta = t[MV_DAMPING] * (1.0 - smoothstep(b))
    return M, M * (rr * dpsi - co), M * ((xd if xd < 0.0 else 0.0) * beta + co), rr * dwg - M * co


@njit(**INLINE)
def moving_accumulate(t, y, xd, r, Jd, co, nw, A, H):
    """One pair's moving barrier into ``A[0]`` (``M n nᵀ``) and ``H`` (the leaf forces, geometry and energy with
    their ``M J̇q̇``, times ``n``); whether it added anything."""
    if moving_zero(t, y, xd, r):
        return False
    Me, fg, ff, fe = moving_leaf(t, y, xd, r, co)
    mJd = Me * Jd
    g0 = fg + mJd
    g2 = fe + mJd
    for i in range(3):
        mi = Me * nw[i]
        for j in range(3):
            A[0, i, j] += mi * nw[j]
        H[0, i] += g0 * nw[i]
        H[1, i] += ff * nw[i]
        H[2, i] += g2 * nw[i]
    return True


@njit(**JIT)
def pull_geometry(J, k, A, H, AJ, M, f):
    """``M[0] += J_kᵀ A[0] J_k`` and ``f[:3] += H J_k`` (:func:`pull_sphere` for a term whose metric is in the
    geometry channel alone)."""
    n = J.shape[2]
    for i in range(3):
        for c in range(n):
            AJ[i, c] = A[0, i, 0] * J[k, 0, c] + A[0, i, 1] * J[k, 1, c] + A[0, i, 2] * J[k, 2, c]
    for a in range(n):
        ja0, ja1, ja2 = J[k, 0, a], J[k, 1, a], J[k, 2, a]
        for c in range(n):
            M[0, a, c] += ja0 * AJ[0, c] + ja1 * AJ[1, c] + ja2 * AJ[2, c]
    for c in range(3):
        for a in range(n):
            f[c, a] += H[c, 0] * J[k, 0, a] + H[c, 1] * J[k, 1, a] + H[c, 2] * J[k, 2, a]


@njit(**JIT)
def moving_prim_block(P, V, J, C, rows, kinds, cen, R, dims, vel, acc, rho, off, cull, term, M, f):
    """Every sphere ``rows[k]`` of the frame batch against every moving primitive (``SpheresToMovingShapes``) with
    the moving barrier ``term`` (its row), pulled back as :func:`prim_block`. Per pair the relative ``(y, ẏ, J̇q̇)``
    of :func:`prim_distance` (the shape translating at ``vel[s]`` with ``acc[s]``), the robot's own approach
    ``ṙ = ẏ + nᵀv`` and the obstacle's curvature share ``c_o = J̇q̇ − c_r`` (``c_r``: :func:`prim_distance` of the
    same state with the shape at rest). With ``cull`` a pair is skipped where the sphere recedes from the shape's
    bounding ball both relative to it and by its own motion (:func:`prim_receding`: ``ẏ ≥ 0`` and ``ṙ ≥ 0``, so
    :func:`moving_zero`)."""
    K = rows.shape[0]
    n = J.shape[2]
    A = np.zeros((2, 3, 3))
    H = np.zeros((3, 3))
    AJ = np.zeros((3, n))
    u = np.zeros(3)
    v = np.zeros(3)
    cl = np.zeros(3)
    vr = np.zeros(3)
    clr = np.zeros(3)
    nl = np.zeros(3)
    nw = np.zeros(3)
    zero = np.zeros(3)
    for kk in range(K):
        k = rows[kk]
        A[:] = 0.0
        H[:] = 0.0
        p0, p1, p2 = P[k, 0], P[k, 1], P[k, 2]
        hit = False
        for s in range(kinds.shape[0]):
            w0, w1, w2 = V[k, 0] - vel[s, 0], V[k, 1] - vel[s, 1], V[k, 2] - vel[s, 2]
            if cull and prim_receding(p0, p1, p2, w0, w1, w2, cen[s], rho[s]) and prim_receding(
                    p0, p1, p2, V[k, 0], V[k, 1], V[k, 2], cen[s], rho[s]):
                continue
            _prim_local(R, s, cen[s], p0, p1, p2, u)
            _prim_local(R, s, zero, w0, w1, w2, v)
            _prim_local(R, s, acc[s], C[k, 0], C[k, 1], C[k, 2], cl)
            delta, xd, Jd = prim_distance(kinds[s], dims[s, 0], dims[s, 1], u, v, cl, nl)
            _prim_local(R, s, zero, V[k, 0], V[k, 1], V[k, 2], vr)
            _prim_local(R, s, zero, C[k, 0], C[k, 1], C[k, 2], clr)
            _, _, Jr = prim_distance(kinds[s], dims[s, 0], dims[s, 1], u, vr, clr, nl)
            for i in range(3):
                nw[i] = R[s, i, 0] * nl[0] + R[s, i, 1] * nl[1] + R[s, i, 2] * nl[2]
            r = xd + (nw[0] * vel[s, 0] + nw[1] * vel[s, 1] + nw[2] * vel[s, 2])
            if moving_accumulate(term, delta - off[kk], xd, r, Jd, Jd - Jr, nw, A, H):
                hit = True
        if hit:
            pull_geometry(J, k, A, H, AJ, M, f)


@njit(**JIT)
def moving_pairs_block(J, rows, y, xd, Jd, Jr, n, vel, term, M, f):
    """Sphere–moving-obstacle pairs given as ``y, ẏ, J̇q̇`` and ``c_r`` ``(S, K)`` with world normals ``n``
    ``(3, S, K)`` (coal's, ``SpheresToMovingShapes.coal_pairs``), shape ``s`` translating at ``vel[s]``, with the
    moving barrier ``term``, pulled back as :func:`moving_prim_block`."""
    nv = J.shape[2]
    A = np.zeros((2, 3, 3))
    H = np.zeros((3, 3))
    AJ = np.zeros((3, nv))
    nw = np.zeros(3)
    for kk in range(rows.shape[0]):
        A[:] = 0.0
        H[:] = 0.0
        hit = False
        for s in range(y.shape[0]):
            for i in range(3):
                nw[i] = n[i, s, kk]
            r = xd[s, kk] + (nw[0] * vel[s, 0] + nw[1] * vel[s, 1] + nw[2] * vel[s, 2])
            if moving_accumulate(term, y[s, kk], xd[s, kk], r, Jd[s, kk], Jd[s, kk] - Jr[s, kk], nw, A, H):
                hit = True
        if hit:
            pull_geometry(J, rows[kk], A, H, AJ, M, f)


@njit(**JIT)
def iso_blocks(P, V, J, C, rows, starts, flags, origin, mprm, pprm, execution, M, f):
    """:func:`iso_block` for several frame-point bases of one batch in one call: base ``i`` is batch row
    ``rows[i]`` with the terms ``starts[i]:starts[i + 1]`` and ``execution[i]`` execution energies."""
    for i in range(rows.shape[0]):
        k = rows[i]
        a, b = starts[i], starts[i + 1]
        iso_block(P[k], V[k], J[k], C[k], True, flags[a:b], origin[a:b], mprm[a:b], pprm[a:b], execution[i], M, f)


# ------------------------------------------------------------------------------------------- kinematics
@njit(**JIT)
def frame_points(T, R, off, has_off, ids, Jw, dJw, mask, qd, P, V, Jp, C):
    """Positions ``p = T[ids] + R[ids] o``, Jacobians ``J_p = (J_v + J_ω × p)|_S``, velocities and
    ``J̇q̇ = (J̇_v + J̇_ω × p)|_S q̇ + ω × ṗ`` of points ``o = off[k]`` fixed in frames ``ids`` (their origins
    unless ``has_off``) from the world joint Jacobians ``Jw`` and their derivatives ``dJw``."""
    nv = Jw.shape[1]
    for k in range(ids.shape[0]):
        fid = ids[k]
        p0, p1, p2 = T[fid, 0], T[fid, 1], T[fid, 2]
        if has_off:
            o0, o1, o2 = off[k, 0], off[k, 1], off[k, 2]
            p0 += R[fid, 0, 0] * o0 + R[fid, 0, 1] * o1 + R[fid, 0, 2] * o2
            p1 += R[fid, 1, 0] * o0 + R[fid, 1, 1] * o1 + R[fid, 1, 2] * o2
            p2 += R[fid, 2, 0] * o0 + R[fid, 2, 1] * o1 + R[fid, 2, 2] * o2
        P[k, 0], P[k, 1], P[k, 2] = p0, p1, p2
        v0 = v1 = v2 = 0.0
        c0 = c1 = c2 = 0.0
        w0 = w1 = w2 = 0.0
        for a in range(nv):
            if mask[k, a] == 0.0:
                Jp[k, 0, a] = 0.0
                Jp[k, 1, a] = 0.0
                Jp[k, 2, a] = 0.0
                continue
            qa = qd[a]
            o0, o1, o2 = Jw[3, a], Jw[4, a], Jw[5, a]
            j0 = Jw[0, a] + (o1 * p2 - o2 * p1)
            j1 = Jw[1, a] + (o2 * p0 - o0 * p2)
            j2 = Jw[2, a] + (o0 * p1 - o1 * p0)
            Jp[k, 0, a], Jp[k, 1, a], Jp[k, 2, a] = j0, j1, j2
            v0 += j0 * qa
            v1 += j1 * qa
            v2 += j2 * qa
            e0, e1, e2 = dJw[3, a], dJw[4, a], dJw[5, a]
            c0 += (dJw[0, a] + (e1 * p2 - e2 * p1)) * qa
            c1 += (dJw[1, a] + (e2 * p0 - e0 * p2)) * qa
            c2 += (dJw[2, a] + (e0 * p1 - e1 * p0)) * qa
            w0 += o0 * qa
            w1 += o1 * qa
            w2 += o2 * qa
        V[k, 0], V[k, 1], V[k, 2] = v0, v1, v2
        C[k, 0] = c0 + (w1 * v2 - w2 * v1)
        C[k, 1] = c1 + (w2 * v0 - w0 * v2)
        C[k, 2] = c2 + (w0 * v1 - w1 * v0)


# ------------------------------------------------------------------------------------------- law
@njit(**JIT)
def law_solve(M, W, qd, exact, X, S):
    """``M[2] = M_g + M_f``, its Cholesky factor, ``X[:, 0] = M⁻¹f_g``, ``X[:, 1] = M⁻¹(f_g + f_f)``; then the
    energy metric into ``M[2]``, ``W[4:6] = (Me q̇, Mx q̇)`` and the law's scalars into ``S``. Returns ``False``
    (nothing written but ``M[2]``) where the factorisation fails or is ill-conditioned (as LAPACK ``potrf``
    and the plan's check), for the pseudo-inverse path."""
    n = qd.shape[0]
    A = M[2]
    for i in range(n):
        for j in range(n):
            A[i, j] = M[0, i, j] + M[1, i, j]
    L = np.zeros((n, n))
    dmin = np.inf
    dmax = -np.inf
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        ljj = math.sqrt(s)
        L[j, j] = ljj
        dmin = min(dmin, ljj)
        dmax = max(dmax, ljj)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / ljj
    if not dmin > 1e-6 * dmax:
        return False
    for col in range(2):
        for i in range(n):  # forward
            s = W[0, i] if col == 0 else W[0, i] + W[1, i]
            for k in range(i):
                s -= L[i, k] * X[k, col]
            X[i, col] = s / L[i, i]
        for i in range(n - 1, -1, -1):  # backward
            s = X[i, col]
            for k in range(i + 1, n):
                s -= L[k, i] * X[k, col]
            X[i, col] = s / L[i, i]
    if not exact:
        for i in range(n):
            for j in range(n):
                A[i, j] += M[4, i, j]
    for i in range(n):
        a = 0.0
        b = 0.0
        for j in range(n):
            a += A[i, j] * qd[j]
            b += M[3, i, j] * qd[j]
        W[4, i] = a
        W[5, i] = b
    S[:] = 0.0
    for i in range(n):
        S[0] += qd[i] * W[2, i]
        S[1] += qd[i] * W[3, i]
        S[2] += qd[i] * W[4, i]
        S[3] += qd[i] * W[5, i]
        S[4] += X[i, 0] * W[4, i]
        S[5] += X[i, 0] * W[5, i]
        S[6] += X[i, 1] * W[4, i]
        S[7] += X[i, 1] * W[5, i]
    return True
