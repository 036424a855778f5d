"""The flat evaluation plan: a transform tree compiled into a few array kernels per step.

The tree (``tree.py``) is the user-facing model and the reference: it visits every node, calls every map
and term and pulls every spec back one edge at a time. The plan computes the same four root channels
(to rounding) with far fewer Python-level operations:

- **one kinematics pass** for every robot frame any map reads (:class:`~fabricctl.robots.kinematics.FrameBatch`);
- **point bases**: a frame point (or the root) with all the isotropic terms on it and on its ``Offset``
  children (``J = I``, ``J̇ẏ = 0``) summed in its own coordinates first: with ``Le = Σ g_t ‖ẋ‖²`` the metrics
  are scalars ``m``, so the pullback is ``m JᵀJ`` and ``Jᵀ(f + m J̇q̇)`` once per base. Terms of one kind
  that come in numbers (a cubby per term, a posture per term) are evaluated as one array kernel
  (``Shape.batch``);
- **all coordinate limits as one map** ``x = s ∘ (q[idx] − limit)``, pulled back by one scatter matrix;
- **all collision spheres × all boxes** as one array computation (component-major ``(3, B, K)`` layout),
  pulled back through the sphere Jacobians as ``Σ_k J_kᵀ (Σ_b m n nᵀ) J_k``; spheres × other shapes the same
  way from coal's distances and normals at the batch's sphere centres;
- anything else is evaluated by the tree's own code for that subtree (``Fallback``), so every tree has a
  plan, and the known kinds run without per-term objects in the loop;
- the execution law resolves with one Cholesky factorisation (LAPACK ``potrf``/``potrs``) for both
  right-hand sides, and reads every scalar it needs from one small matrix product.

In geometric and Lagrangian form every fabric term puts its energy metric into exactly one of the
geometry and forcing channels, so ``M_energy = M_geometry + M_forcing`` for those; the plan only
accumulates a correction for terms it does not know.

This module is part of the fabric core but recognises the library's map and term kinds; it imports them
only when building a plan.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from fabricctl.fabric import kernels
from fabricctl.fabric.execution import BasicDamping, EnergizedGeometry, ExecutionEnergy, ExecutionLaw, SpeedControl
from fabricctl.fabric.spec import Spec, solve
from fabricctl.fabric.tree import Channels, Node, TransformTree

_TINY = 1e-12  # as fabric.energy

# Accumulators: M[0] geometry, M[1] forcing, M[2] (scratch: the energy metric), M[3] execution,
# M[4] energy − (geometry + forcing); f[0] geometry, f[1] forcing, f[2] energy, f[3] execution (rows).
Block = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]


class NotPlannable(ValueError):
    """The tree has a structure the plan does not handle (the tree is used as it is)."""


# --------------------------------------------------------------------------------------------- bases
@dataclass
class _Base:
    """A space terms are summed in: the root (``J = I``) or a frame point of a batch (row ``k``)."""

    dim: int
    batch: object | None = None
    row: int = -1

    def state(self, q, qd):
        if self.batch is None:
            return q, qd
        b = self.batch
        return b.P[self.row], b.V[self.row]


class _IsoGroup:
    """Terms of one (metric kind, potential kind, role, form, gates) on one base, as arrays."""

    def __init__(self, terms, origins):
        from fabricctl.terms.shapes import Constant, SmoothNorm

        t0 = terms[0]
        self.n = len(terms)
        self.O = np.array(origins, dtype=float)
        self.metric = type(t0.metric).batch([t.metric for t in terms])
        self.potential = type(t0.potential).batch([t.potential for t in terms])
        self.kind = "lagrangian" if t0.form == "lagrangian" else t0.role
        self.mgate, self.pgate = t0.metric_gate, t0.policy_gate
        self.constant = type(t0.metric) is Constant  # ∇g = 0: no curvature force
        active = getattr(type(t0.metric), "batch_active", None)
        self.active = active([t.metric for t in terms]) if active is not None else None
        self.singles = None
        if self.active is not None and all(callable(getattr(t.metric, "scalar", None)) for t in terms):
            if all(callable(getattr(t.potential, "scalar", None)) for t in terms):
                self.singles = [_IsoSingle(t, o) for t, o in zip(terms, origins, strict=True)]
        # constant metric with the Eq. 15 potential (postures): ∇ψ₁ = k tanh(α r)/r · x, Me fixed
        self.radial = None
        if self.constant and type(t0.potential) is SmoothNorm and not self.mgate:
            self.me = 2.0 * np.array([t.metric.value for t in terms], dtype=float)
            self.msum = float(self.me.sum())
            self.k = np.array([t.potential.k for t in terms], dtype=float)
            self.a = np.array([t.potential.alpha_psi for t in terms], dtype=float)
            self.radial = True

    def sums(self, x, xd, xx, gate, F):
        """Adds the group's base-space forces to ``F`` (3, d); returns ``(m_geometry, m_forcing)``."""
        X = x - self.O
        if self.active is not None:
            on = self.active(X)
            if not on.any():
                return 0.0, 0.0  # every metric off: every contribution is exactly zero
            idx = np.flatnonzero(on).tolist()
            if len(idx) <= 2 and self.singles is not None:  # the few that are on, on floats
                return self._few(idx, x, xd, xx, gate, F)
        if self.radial is not None:
            r = np.sqrt(np.einsum("ti,ti->t", X, X))
            if float(r.min()) > 1e-9:
                w = self.me * (self.k * (np.tanh(self.a * r) / r))  # Me_t ∇ψ₁_t = w_t X_t
                if self.kind == "geometry":
                    F[0] += ((gate if self.pgate else 1.0) * xx * w) @ X
                    return self.msum, 0.0
                if self.kind == "forcing":
                    F[1] += w @ X
                    return 0.0, self.msum
        g, dg = self.metric(X)
        _, dpsi = self.potential(X)
        sg = g * gate if self.mgate else g
        me = 2.0 * sg
        msum = float(me.sum())
        mg = mf = 0.0
        if self.kind == "geometry":
            mg = msum
            F[0] += (me * ((gate if self.pgate else 1.0) * xx)) @ dpsi
        elif self.kind == "forcing":
            mf = msum
            F[1] += me @ dpsi
        else:
            mg = msum
            F[1] += (2.0 * g) @ dpsi
        if not self.constant:
            sdg = dg.sum(axis=0)
            if self.mgate:
                sdg = gate * sdg
            fe = 2.0 * xd * float(sdg @ xd) - xx * sdg
            F[2] += fe
            if self.kind == "lagrangian":
                F[0] += fe
        return mg, mf

    def _few(self, idx, x, xd, xx, gate, F):
        blk = _PointBlock.__new__(_PointBlock)
        blk.singles = [self.singles[i] for i in idx]
        blk.groups = []
        mg, mf, fg, ff, fe = blk.base_sums(x, xd)
        F += np.array([fg, ff, fe])
        return mg, mf


def _scalar_of(shape):
    """``shape.scalar`` if it (and a base it wraps) has one, else the array call converted to floats."""
    base = getattr(shape, "base", None)
    if callable(getattr(shape, "scalar", None)) and (base is None or callable(getattr(base, "scalar", None))):
        return shape.scalar

    def run(z):
        g, dg = shape(np.array(z))
        return float(g), np.asarray(dg, dtype=float).tolist()

    return run


class _IsoSingle:
    """One term evaluated with its own shapes on floats (terms that do not come in numbers)."""

    def __init__(self, term, origin):
        self.metric = _scalar_of(term.metric)
        self.potential = _scalar_of(term.potential)
        self.origin = np.asarray(origin, dtype=float).tolist()
        self.zero = not any(self.origin)
        self.kind = "lagrangian" if term.form == "lagrangian" else term.role
        self.mgate, self.pgate = term.metric_gate, term.policy_gate


def _has_batch(shape) -> bool:
    """Whether the shape's kind vectorises over its parameters (``Shape.batch`` overridden)."""
    from fabricctl.terms.shapes import Shape

    return type(shape).batch.__func__ is not Shape.batch.__func__


def _iso_key(term) -> tuple:
    return (type(term.metric), type(term.potential), term.role, term.form, term.metric_gate, term.policy_gate)


class _PointBlock:
    """All isotropic terms (and execution energies) on one base, summed in base coordinates and pulled back
    once: ``M += m JᵀJ``, ``f += Jᵀ(f_base + m J̇q̇)`` (``J = I``, ``J̇q̇ = 0`` on the root)."""

    def __init__(self, base: _Base, n: int, placed: list[tuple[object, np.ndarray]], execution: int, min_group: int):
        self.base, self.n, self.execution = base, n, float(execution)
        groups: dict[tuple, list] = {}
        for term, origin in placed:
            groups.setdefault(_iso_key(term), []).append((term, origin))
        self.groups: list[_IsoGroup] = []
        self.singles: list[_IsoSingle] = []
        for items in groups.values():
            t0 = items[0][0]
            if len(items) >= min_group and _has_batch(t0.metric) and _has_batch(t0.potential):
                self.groups.append(_IsoGroup([t for t, _ in items], [o for _, o in items]))
            else:
                self.singles.extend(_IsoSingle(t, o) for t, o in items)
        self._eye_diag = np.arange(n) * (n + 1)
        self.kernel = None
        coded = [kernels.encode_iso(t) for t, _ in placed]
        if all(c is not None for c in coded) and (placed or execution):
            T, d = len(placed), base.dim
            flags = np.zeros((T, 5))
            mprm = np.zeros((T, kernels.ISO_WIDTH))
            pprm = np.zeros((T, kernels.ISO_WIDTH))
            O = np.zeros((T, d))
            for i, ((_, origin), (fl, mp, pp)) in enumerate(zip(placed, coded, strict=True)):
                flags[i], O[i] = fl, origin
                mprm[i, : len(mp)] = mp
                pprm[i, : len(pp)] = pp
            if d == 3 or not any(kernels.needs_3d(fl) for fl in flags):  # the cubby shapes are 3-D only
                self.kernel = (flags, O, mprm, pprm, float(execution))
        self._eye = np.eye(n)
        self._zero = np.zeros(n)

    def base_sums(self, x, xd):
        """``(m_geometry, m_forcing, f_geometry, f_forcing, f_energy)`` in base coordinates (lists of floats).

        Per term: ``Me = 2 s g``, ``fe = s(2 ẋ (∇g·ẋ) − ‖ẋ‖² ∇g)``; geometry ``f = Me s_p ‖ẋ‖² ∇ψ₁``, forcing
        ``f = Me ∇ψ₁``; Lagrangian ``(Me, fe)`` in geometry and ``2 g ∇ψ₁`` (ungated) in forcing."""
        xs = x.tolist()
        xds = xd.tolist()
        d = len(xs)
        if d == 3:
            return self._sums3(xs, xds, x, xd)
        xx = sum([v * v for v in xds])
        gate = 1.0 if xds[0] < 0.0 else 0.0
        mg = mf = 0.0
        fg = [0.0] * d
        ff = [0.0] * d
        fe = [0.0] * d
        for p in self.singles:
            z = xs if p.zero else [a - b for a, b in zip(xs, p.origin, strict=True)]
            g, dg = p.metric(z)
            _, dpsi = p.potential(z)
            if p.mgate:
                sg, sdg = gate * g, [gate * v for v in dg]
            else:
                sg, sdg = g, dg
            me = 2.0 * sg
            dd = sum([a * b for a, b in zip(sdg, xds, strict=True)])
            fe_t = [2.0 * a * dd - xx * b for a, b in zip(xds, sdg, strict=True)]
            if p.kind == "geometry":
                mg += me
                c = me * (gate if p.pgate else 1.0) * xx
                fg = [a + c * b for a, b in zip(fg, dpsi, strict=True)]
            elif p.kind == "forcing":
                mf += me
                ff = [a + me * b for a, b in zip(ff, dpsi, strict=True)]
            else:
                mg += me
                fg = [a + b for a, b in zip(fg, fe_t, strict=True)]
                ff = [a + 2.0 * g * b for a, b in zip(ff, dpsi, strict=True)]
            fe = [a + b for a, b in zip(fe, fe_t, strict=True)]
        return self._add_groups(x, xd, xx, gate, mg, mf, fg, ff, fe)

    def _sums3(self, xs, xds, x, xd):
        """``base_sums`` of a 3-D base, written out (the single terms of a robot point)."""
        x0, x1, x2 = xs
        v0, v1, v2 = xds
        xx = v0 * v0 + v1 * v1 + v2 * v2
        gate = 1.0 if v0 < 0.0 else 0.0
        mg = mf = 0.0
        g0 = g1 = g2 = h0 = h1 = h2 = e0 = e1 = e2 = 0.0
        for p in self.singles:
            o = p.origin
            z = [x0 - o[0], x1 - o[1], x2 - o[2]]
            g, dg = p.metric(z)
            _, dp = p.potential(z)
            a0, a1, a2 = dg
            if p.mgate:
                g, a0, a1, a2 = gate * g, gate * a0, gate * a1, gate * a2
            me = 2.0 * g
            dd = a0 * v0 + a1 * v1 + a2 * v2
            t0, t1, t2 = 2.0 * v0 * dd - xx * a0, 2.0 * v1 * dd - xx * a1, 2.0 * v2 * dd - xx * a2
            e0 += t0
            e1 += t1
            e2 += t2
            if p.kind == "geometry":
                mg += me
                c = me * (gate if p.pgate else 1.0) * xx
                g0 += c * dp[0]
                g1 += c * dp[1]
                g2 += c * dp[2]
            elif p.kind == "forcing":
                mf += me
                h0 += me * dp[0]
                h1 += me * dp[1]
                h2 += me * dp[2]
            else:
                mg += me
                g0 += t0
                g1 += t1
                g2 += t2
                c = 2.0 * p.metric(z)[0]
                h0 += c * dp[0]
                h1 += c * dp[1]
                h2 += c * dp[2]
        return self._add_groups(x, xd, xx, gate, mg, mf, [g0, g1, g2], [h0, h1, h2], [e0, e1, e2])

    def _add_groups(self, x, xd, xx, gate, mg, mf, fg, ff, fe):
        if not self.groups:
            return mg, mf, fg, ff, fe
        d = len(fg)
        F = np.array([fg, ff, fe]) if d else np.zeros((3, d))
        for grp in self.groups:
            a, b = grp.sums(x, xd, xx, gate, F)
            mg += a
            mf += b
        fg, ff, fe = F.tolist()
        return mg, mf, fg, ff, fe

    def __call__(self, q, qd, M, f):
        b = self.base
        if self.kernel is not None:
            flags, O, mprm, pprm, ex = self.kernel
            if b.batch is None:
                kernels.iso_block(q, qd, self._eye, self._zero, False, flags, O, mprm, pprm, ex, M, f)
            else:
                B, k = b.batch, b.row
                kernels.iso_block(B.P[k], B.V[k], B.J[k], B.C[k], True, flags, O, mprm, pprm, ex, M, f)
            return
        if b.batch is None:
            mg, mf, fg, ff, fe = self.base_sums(q, qd)
            d = self._eye_diag
            if mg:
                M[0].flat[d] += mg
            if mf:
                M[1].flat[d] += mf
            if self.execution:
                M[3].flat[d] += self.execution
            f[:3] += np.array([fg, ff, fe])
            return
        B = b.batch
        k = b.row
        mg, mf, fg, ff, fe = self.base_sums(B.P[k], B.V[k])
        J = B.J[k]
        C = B.C[k].tolist()
        JtJ = J.T @ J
        if mg:
            M[0] += mg * JtJ
        if mf:
            M[1] += mf * JtJ
        if self.execution:
            M[3] += self.execution * JtJ
        me = mg + mf
        ex = self.execution
        c0, c1, c2 = C
        Fb = [  # (4, 3): the f accumulators × the base space
            [fg[0] + mg * c0, fg[1] + mg * c1, fg[2] + mg * c2],
            [ff[0] + mf * c0, ff[1] + mf * c1, ff[2] + mf * c2],
            [fe[0] + me * c0, fe[1] + me * c1, fe[2] + me * c2],
            [ex * c0, ex * c1, ex * c2],
        ]
        f += np.array(Fb) @ J


def _forcing(t) -> bool:
    """Whether a term's metric goes to the forcing channel (a geometric-form forcing term)."""
    return t.form != "lagrangian" and t.role == "forcing"


# --------------------------------------------------------------------------------------------- 1-D limits
class _LimitBlock:
    """All coordinate limits ``x_l = s_l (q[i_l] − limit_l)`` with the same 1-D terms as one map ``q → R^L``
    (``J = S``, a signed selection, ``J̇q̇ = 0``), pulled back as ``diag(Sᵀ m S)`` and ``Sᵀ f``.

    With both velocity gates on (the joint-limit term), a limit that is not being approached contributes
    exactly zero; the loop then runs on floats over the approached limits only (at most one per joint)."""

    def __init__(self, n: int, maps: list, terms: list):
        self.n = n
        self.idx = np.array([m.index for m in maps])
        self.sign = np.array([m.sign for m in maps], dtype=float)
        self.limit = np.array([m.limit for m in maps], dtype=float)
        t = terms[0]
        self.args = (t.metric, t.potential, t.role, t.form, t.metric_gate, t.policy_gate)
        S = np.zeros((n, len(maps)))
        S[self.idx, np.arange(len(maps))] = self.sign
        self.S, self.S2 = S, S * S
        self.channel = 1 if _forcing(t) else 0
        self._diag = np.arange(n) * (n + 1)
        self.rows = list(zip(self.idx.tolist(), self.sign.tolist(), self.limit.tolist(), strict=True))
        self.scalar = (
            t.metric_gate
            and t.policy_gate
            and t.form == "geometric"
            and t.role == "geometry"
            and callable(getattr(t.metric, "scalar1", None))
            and callable(getattr(t.potential, "scalar1", None))
        )
        self.metric1 = getattr(t.metric, "scalar1", None)
        self.potential1 = getattr(t.potential, "scalar1", None)
        bank = kernels.encode_bank(*self.args)
        self.kernel = None if bank is None else (self.idx.astype(np.int64), self.sign, self.limit, bank[None, :])

    def __call__(self, q, qd, M, f):
        if self.kernel is not None:
            idx, sign, limit, bank = self.kernel
            kernels.limit_block(q, qd, idx, sign, limit, bank, self.channel, M, f)
            return
        if self.scalar:
            return self._gated(q, qd, M, f)
        from fabricctl.terms.separable import bank_1d

        x = self.sign * (q[self.idx] - self.limit)
        xd = self.sign * qd[self.idx]
        Me, fg, ff, fe = bank_1d(*self.args, x, xd)
        M[self.channel].flat[self._diag] += self.S2 @ Me
        G = np.empty((3, x.shape[0]))
        G[0] = fg
        G[1] = 0.0 if ff is None else ff
        G[2] = fe
        f[:3] += G @ self.S.T

    def _gated(self, q, qd, M, f):
        """Geometric-form geometry with metric and policy gated on ``ẋ < 0``: ``Me = 2 g``,
        ``f_geometry = Me ẋ² ψ₁'``, ``f_energy = ẋ² g'`` for the approached limits, zero for the others."""
        qs = q.tolist()
        qds = qd.tolist()
        n = self.n
        m = [0.0] * n
        fg = [0.0] * n
        fe = [0.0] * n
        metric1, potential1 = self.metric1, self.potential1
        hit = False
        for i, s, lim in self.rows:
            xd = s * qds[i]
            if not xd < 0.0:
                continue
            hit = True
            x = s * (qs[i] - lim)
            g, dg = metric1(x)
            _, dpsi = potential1(x)
            me = 2.0 * g
            xx = xd * xd
            m[i] += me
            fg[i] += s * (me * (xx * dpsi))
            fe[i] += s * (xx * dg)
        if hit:
            d = self._diag
            M[0].flat[d] += m
            f[0] += fg
            f[2] += fe


# --------------------------------------------------------------------------------------------- boxes
class _BoxBlock:
    """Every collision sphere × every box (``SpheresToBoxes``) with its 1-D term bank(s), pulled back through
    the sphere Jacobians: ``Σ_kb m Jᵀ J = Σ_k J_kᵀ (Σ_b m n nᵀ) J_k``, ``Σ_kb Jᵀ f = Σ_k J_kᵀ Σ_b f n``."""

    def __init__(self, m, batch, rows, terms):
        self.batch, self.rows = batch, np.asarray(rows)
        self.contiguous = bool(np.all(np.diff(self.rows) == 1))
        self.k0, self.k1 = int(self.rows[0]), int(self.rows[-1]) + 1
        B = len(m.centers)
        R = np.asarray(m.rotations, dtype=float)  # (B, 3, 3)
        # u[j, b] = Σ_i R[b, i, j] (p_i − c_b,i): rows j * B + b of RT
        self.RT = np.ascontiguousarray(R.transpose(2, 0, 1).reshape(3 * B, 3))
        self.cR = np.einsum("jbi,bi->jb", self.RT.reshape(3, B, 3), np.asarray(m.centers, dtype=float))[:, :, None]
        self.h = np.asarray(m.half, dtype=float).T[:, :, None]  # (3, B, 1)
        self.R4 = R.transpose(1, 2, 0)[:, :, :, None]  # (3, 3, B, 1): R[b, i, j] at [i, j, b]
        self.off = (np.asarray(m.radii, dtype=float) + m.margin)[None, :]  # (1, K)
        self.B, self.K = B, len(m.frames)
        self.terms = [(t.metric, t.potential, t.role, t.form, t.metric_gate, t.policy_gate, _forcing(t)) for t in terms]
        banks = [kernels.encode_bank(*tt[:6]) for tt in self.terms]
        self.kernel = None
        if all(bk is not None for bk in banks):
            self.kernel = (
                self.rows.astype(np.int64),
                np.ascontiguousarray(R),
                np.ascontiguousarray(m.centers, dtype=float),
                np.ascontiguousarray(m.half, dtype=float),
                np.ascontiguousarray(self.off[0]),
                np.array(banks),
            )

    def __call__(self, q, qd, M, f):
        b = self.batch
        if self.kernel is not None:
            kernels.box_block(b.P, b.V, b.J, b.C, *self.kernel, M, f)
            return
        if self.contiguous:
            s = slice(self.k0, self.k1)
            P, V, Jp, Cp = b.P[s], b.V[s], b.J[s], b.C[s]
        else:
            r = self.rows
            P, V, Jp, Cp = b.P[r], b.V[r], b.J[r], b.C[r]
        B, K = self.B, self.K
        UVC = (self.RT @ np.concatenate((P, V, Cp), axis=0).T).reshape(3, B, 3, K)
        u = UVC[:, :, 0] - self.cR
        v = UVC[:, :, 1]
        cl = UVC[:, :, 2]
        h = self.h
        d = u - np.minimum(np.maximum(u, -h), h)
        dist = np.maximum(np.sqrt((d * d).sum(axis=0)), 1e-12)  # (B, K)
        nl = d / dist
        xd = (nl * v).sum(axis=0)
        vv = ((np.abs(u) >= h) * (v * v)).sum(axis=0)
        Jd = (nl * cl).sum(axis=0) + (vv - xd * xd) / dist
        y = dist - self.off
        n = (self.R4 * nl[None]).sum(axis=1)  # world normals (3, B, K)
        _pull_pairs(self.terms, y, xd, Jd, n, Jp, M, f)


class _ShapeBlock:
    """Every collision sphere × every coal shape (``SpheresToShapes``): the pairs' distances, normals and
    curvature terms from coal at the batch's sphere centres, pulled back as :class:`_BoxBlock`'s."""

    def __init__(self, m, batch, rows, terms):
        self.map, self.batch, self.rows = m, batch, np.asarray(rows)
        self.terms = [(t.metric, t.potential, t.role, t.form, t.metric_gate, t.policy_gate, _forcing(t)) for t in terms]

    def __call__(self, q, qd, M, f):
        b, r = self.batch, self.rows
        Jp = b.J[r]
        y, xd, Jd, n = self.map.pairs(b.P[r], b.V[r], b.C[r])
        _pull_pairs(self.terms, y, xd, Jd, n, Jp, M, f)


def _pull_pairs(terms, y, xd, Jd, n, Jp, M, f):
    """Sphere–obstacle pairs ``(y, ẏ, J̇q̇)`` (each ``(B, K)``) with normals ``n`` ``(3, B, K)`` and their 1-D term
    banks, pulled back through the sphere Jacobians ``Jp`` ``(K, 3, nq)``."""
    from fabricctl.terms.separable import bank_1d

    _, B, K = n.shape
    G = np.zeros((3, B, K))  # geometry, forcing, energy leaf forces, each with its m J̇q̇
    A: list = [None, None]  # Σ_b m n nᵀ per sphere (K, 3, 3) for the geometry and forcing channels
    nT = n.transpose(2, 1, 0)  # (K, B, 3)
    for metric, potential, role, form, mgate, pgate, forcing in terms:
        Me, fg, ff, fe = bank_1d(metric, potential, role, form, mgate, pgate, y, xd)
        mJd = Me * Jd
        Ak = np.matmul((n * Me).transpose(2, 0, 1), nT)
        ch = 1 if forcing else 0
        A[ch] = Ak if A[ch] is None else A[ch] + Ak
        if forcing:
            G[0] += fg
            G[1] += ff + mJd
        else:
            G[0] += fg + mJd
            if ff is not None:
                G[1] += ff
        G[2] += fe + mJd
    JpR = Jp.reshape(3 * K, -1)
    for ch in (0, 1):
        if A[ch] is not None:
            M[ch] += JpR.T @ (A[ch] @ Jp).reshape(3 * K, -1)
    H = (n[:, None] * G[None]).sum(axis=2)  # (3, 3, K): [i, channel, k]
    f[:3] += H.transpose(1, 2, 0).reshape(3, 3 * K) @ JpR


# --------------------------------------------------------------------------------------------- fallback
class _Fallback:
    """A subtree the plan does not know, evaluated by the tree's own code below a base."""

    def __init__(self, node: Node, base: _Base, n: int):
        self.node, self.base, self.n = node, base, n

    def __call__(self, q, qd, M, f):
        x, xd = self.base.state(q, qd)
        ch = _collect_from(self.node, x, xd)
        if self.base.batch is not None:
            b, k = self.base.batch, self.base.row
            ch = ch.pull(b.J[k], b.C[k])
        _accumulate(ch.filled(self.n), M, f)


def _collect_from(node: Node, py: np.ndarray, pyd: np.ndarray) -> Channels:
    """The tree's forward and backward pass for one subtree whose parent state is ``(py, ẏ)``."""
    x, J, Jd = node.map(py, pyd)
    xd = J @ pyd
    total = Channels()
    for t in node.terms:
        total = total + t.evaluate(x, xd)
    for c in node.children:
        total = total + _collect_from(c, x, xd)
    return total.pull(J, Jd)


def _accumulate(ch: Channels, M: np.ndarray, f: np.ndarray) -> None:
    g, e, fo, x = ch.geometry, ch.energy, ch.forcing, ch.execution
    M[0] += g.dense()
    M[1] += fo.dense()
    M[3] += x.dense()
    M[4] += e.dense() - g.dense() - fo.dense()
    f[0] += g.f
    f[1] += fo.f
    f[2] += e.f
    f[3] += x.f


class _RootTerms:
    """Unknown terms on the root itself."""

    def __init__(self, terms, n):
        self.terms, self.n = terms, n

    def __call__(self, q, qd, M, f):
        total = Channels()
        for t in self.terms:
            total = total + t.evaluate(q, qd)
        _accumulate(total.filled(self.n), M, f)


# --------------------------------------------------------------------------------------------- the plan
class Plan:
    """``q̈ = law(channels(q, q̇))`` by the flat kernels; :meth:`channels` gives the four root channels."""

    def __init__(self, n, law, batches, blocks, goal, tree_prepare, exact_energy):
        self.n, self.law = n, law
        self._batches = batches
        self._blocks = blocks
        self._goal = goal  # (base, origin or None)
        self._prepare = tree_prepare
        self._exact_energy = exact_energy
        self._M = np.zeros((5, n, n))
        self._W = np.zeros((6, n))  # fg, ff, fe, fx, Me q̇, Mx q̇
        self._f = self._W[:4]
        self._x = None
        self._fast_law = isinstance(law, SpeedControl | BasicDamping | EnergizedGeometry)
        self._X = np.zeros((n, 2))
        self._S = np.zeros(8)
        self.compile_s = 0.0  # the first evaluation's time (JIT compilation or loading the kernel cache)

    def _evaluate(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        M, f = self._M, self._f
        M.fill(0.0)
        f.fill(0.0)
        if self._prepare is not None:
            self._prepare(q, qd)
        for b in self._batches:
            b.update(q, qd)
        for blk in self._blocks:
            blk(q, qd, M, f)
        base, origin = self._goal
        x, _ = base.state(q, qd)
        self._x = x.copy() if origin is None else x - origin
        return M, f

    def channels(self, q: np.ndarray, qd: np.ndarray) -> Channels:
        M, f = self._evaluate(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        return Channels(
            Spec(M[0].copy(), f[0].copy()),
            Spec(M[0] + M[1] + M[4], f[2].copy()),
            Spec(M[1].copy(), f[1].copy()),
            Spec(M[3].copy(), f[3].copy()),
        )

    def goal_distance(self) -> float:
        x = self._x
        return math.sqrt(float(x @ x))

    def accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The execution law on the plan's channels: ``π₀ = −M⁻¹f_g``, ``π_f = −M⁻¹(f_g + f_f)`` by one
        Cholesky factorisation (the pseudo-inverse of ``spec.solve`` where it is ill-conditioned), then the
        energization coefficients of ``execution.py`` from the scalars ``q̇ᵀMe q̇``, ``π·Me q̇``, ``q̇·fe``, …"""
        law = self.law
        if not self._fast_law:
            return law.accel(self.channels(q, qd), qd, self.goal_distance())
        M, f = self._evaluate(q, qd)
        W = self._W
        S = self._S
        if kernels.law_solve(M, W, qd, self._exact_energy, self._X, S):
            X = self._X
            s_fe, s_fx, qMq, qMxq, x0M, x0Mx, x1M, x1Mx = S.tolist()
            return self._finish(law, qd, X, s_fe, s_fx, qMq, qMxq, x0M, x0Mx, x1M, x1Mx)
        Mgf = np.add(M[0], M[1], out=M[2])
        Bt = f[:2].copy()
        Bt[1] += Bt[0]  # f_g, f_g + f_f
        c, info = lapack.dpotrf(Mgf, lower=1, clean=0)
        X = None
        if info == 0:
            dl = c.diagonal().tolist()
            if min(dl) > 1e-6 * max(dl):
                X, info = lapack.dpotrs(c, Bt.T, lower=1)
                if info != 0:
                    X = None
        if X is None:
            X = np.stack([solve(Mgf, Bt[0]), solve(Mgf, Bt[1])], axis=1)
        if not self._exact_energy:
            M[2] += M[4]  # the energy metric
        np.matmul(M[2:4], qd, out=W[4:6])
        s_fe, s_fx, qMq, qMxq = (qd @ W[2:6].T).tolist()
        (x0M, x0Mx), (x1M, x1Mx) = (X.T @ W[4:6].T).tolist()
        return self._finish(law, qd, X, s_fe, s_fx, qMq, qMxq, x0M, x0Mx, x1M, x1Mx)

    def _finish(self, law, qd, X, s_fe, s_fx, qMq, qMxq, x0M, x0Mx, x1M, x1Mx):
        # π₀ = −X[:, 0], π_f = −X[:, 1]; α = −q̇ᵀ(Me a + fe)/(q̇ᵀ Me q̇) (fabric.energy.energization)
        a_le = 0.0 if qMq <= _TINY else -(-x0M + s_fe) / qMq
        if isinstance(law, EnergizedGeometry):
            return a_le * qd - X[:, 0]
        if isinstance(law, BasicDamping):
            return (a_le - law.beta) * qd - X[:, 1]
        a_ex0 = 0.0 if qMxq <= _TINY else -(-x0Mx + s_fx) / qMxq
        a_exf = 0.0 if qMxq <= _TINY else -(-x1Mx + s_fx) / qMxq
        return law.regulation(a_ex0, a_exf, a_le, 0.5 * qMxq, self.goal_distance(), law.speed_ratio(qd)) * qd - X[:, 1]


def build_plan(tree: TransformTree, law: ExecutionLaw, goal_space: str, min_group: int = 2) -> Plan:
    """Compile ``tree`` into a :class:`Plan` (raises :class:`NotPlannable` for a goal space it cannot read)."""
    from fabricctl.maps.basic import CoordinateLimit, Offset
    from fabricctl.maps.boxes import SpheresToBoxes
    from fabricctl.maps.frame import FramePoint
    from fabricctl.maps.shapes import SpheresToShapes
    from fabricctl.maps.sphere_pairs import SpherePairs
    from fabricctl.terms.fabric_term import FabricTerm
    from fabricctl.terms.pair_block import PairBlock
    from fabricctl.terms.separable import SeparableTerm
    from fabricctl.terms.shapes import Elementwise

    n = tree.dim
    root = tree.root
    # frames every kinematic map reads, per kinematics object
    frames: dict[int, tuple[object, list[str]]] = {}

    def want(kin, names):
        entry = frames.setdefault(id(kin), (kin, []))
        for nm in names:
            if nm not in entry[1]:
                entry[1].append(nm)

    pairs = SpheresToBoxes | SpheresToShapes | SpherePairs
    for node in root.children:
        if isinstance(node.map, pairs) and all(isinstance(t, SeparableTerm) for t in node.terms):
            want(node.map.kinematics, node.map.frames)
    for node in root.children:
        if isinstance(node.map, FramePoint):
            want(node.map.kinematics, [node.map.frame])
    batches = {key: kin.batch(names) for key, (kin, names) in frames.items()}

    def frame_base(kin, name) -> _Base:
        return _Base(3, batches[id(kin)], frames[id(kin)][1].index(name))

    blocks: list[Block] = []
    exact = True
    tree_prepare = False
    root_base = _Base(n)
    bases: dict[str, _Base] = {"root": root_base}

    def iso_ok(t) -> bool:
        return type(t) is FabricTerm

    def point_block(base: _Base, node: Node) -> None:
        nonlocal exact, tree_prepare
        placed: list[tuple[object, np.ndarray]] = []
        execution = 0
        others: list = []
        for t in node.terms:
            if iso_ok(t):
                placed.append((t, np.zeros(base.dim)))
            elif isinstance(t, ExecutionEnergy):
                execution += 1
            else:
                others.append(t)
        for c in node.children:
            if isinstance(c.map, Offset) and not c.children and all(iso_ok(t) for t in c.terms) and c.terms:
                placed.extend((t, c.map.origin) for t in c.terms)
                bases[c.name] = base
                _goal_origins[c.name] = c.map.origin
            elif node is root and isinstance(c.map, CoordinateLimit | pairs | FramePoint):
                continue  # handled below
            else:
                blocks.append(_Fallback(c, base, n))
                exact = False
                tree_prepare = tree_prepare or _reads_kinematics(c)
        if others:
            exact = False
            if base.batch is None:
                blocks.append(_RootTerms(others, n))
            else:
                raise NotPlannable(f"unknown terms on {node.name}")
        if placed or execution:
            blocks.append(_PointBlock(base, n, placed, execution, min_group))

    _goal_origins: dict[str, np.ndarray] = {}
    # root and its offsets
    point_block(root_base, root)
    # coordinate limits: group by their terms
    limits: dict[tuple, tuple[list, list]] = {}
    for c in root.children:
        if not isinstance(c.map, CoordinateLimit):
            continue
        ok = (
            not c.children
            and len(c.terms) == 1
            and type(c.terms[0]) in (FabricTerm, SeparableTerm)
            and isinstance(c.terms[0].metric, Elementwise)
            and isinstance(c.terms[0].potential, Elementwise)
        )
        if not ok:
            blocks.append(_Fallback(c, root_base, n))
            exact = False
            continue
        t = c.terms[0]
        key = (t.metric, t.potential, t.role, t.form, t.metric_gate, t.policy_gate)
        limits.setdefault(key, ([], []))
        limits[key][0].append(c.map)
        limits[key][1].append(t)
    for maps, terms in limits.values():
        blocks.append(_LimitBlock(n, maps, terms))
    # frame points
    for c in root.children:
        if isinstance(c.map, FramePoint):
            base = frame_base(c.map.kinematics, c.map.frame)
            bases[c.name] = base
            point_block(base, c)
    # sphere-box and sphere-shape banks
    for c in root.children:
        if not isinstance(c.map, pairs):
            continue
        if c.children or not c.terms or not all(isinstance(t, SeparableTerm) for t in c.terms):
            blocks.append(_Fallback(c, root_base, n))
            exact = False
            tree_prepare = True
            continue
        kin = c.map.kinematics
        names = frames[id(kin)][1]
        block = {SpheresToBoxes: _BoxBlock, SpheresToShapes: _ShapeBlock, SpherePairs: PairBlock}[type(c.map)]
        blocks.append(block(c.map, batches[id(kin)], [names.index(nm) for nm in c.map.frames], c.terms))
    # goal space
    if goal_space in _goal_origins:
        goal = (bases[goal_space], _goal_origins[goal_space])
    elif goal_space in bases:
        goal = (bases[goal_space], None)
    else:
        raise NotPlannable(f"goal space {goal_space!r} is not a point base or an offset of one")
    plan = Plan(n, law, list(batches.values()), blocks, goal, tree.prepare if tree_prepare else None, exact)
    t0 = time.perf_counter()  # compile (or load from numba's cache) every kernel for this plan's argument types
    with np.errstate(all="ignore"):
        plan.accel(np.zeros(n), np.full(n, 0.1))
    plan.compile_s = time.perf_counter() - t0
    return plan


def _reads_kinematics(node: Node) -> bool:
    return hasattr(node.map, "kinematics") or any(_reads_kinematics(c) for c in node.children)
