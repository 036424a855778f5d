"""The flat evaluation plan: a transform tree compiled into a few numba kernels per step.

The tree (``tree.py``) is the user-facing model and the reference: it visits every node, calls every map
and term and pulls every spec back one edge at a time. The plan computes the same four root channels
(to rounding) with far fewer Python-level operations; every kernel reads its shapes' compiled forms
(``Shape.compiled``: a kind code and a parameter row, see ``kernels.py``):

- **one kinematics pass** for every robot point any map reads — frame origins and points fixed in frames
  (:class:`~fabricctl.robots.kinematics.FrameBatch`);
- **point bases**: a frame point (or the root) with all the isotropic terms on it and on its ``Offset``
  children (``J = I``, ``J̇ẏ = 0``) summed in its own coordinates first: with ``Le = Σ g_t ‖ẋ‖²`` the metrics
  are scalars ``m``, so the pullback is ``m JᵀJ`` and ``Jᵀ(f + m J̇q̇)`` once per base (``kernels.iso_block``);
  its normalised sphere distances (``SphereDistance``) in one kernel of their own;
- **all coordinate limits as one map** ``x = s ∘ (q[idx] − limit)`` (``kernels.limit_block``);
- **all collision spheres × all boxes** in one kernel, pulled back through the sphere Jacobians as
  ``Σ_k J_kᵀ (Σ_b m n nᵀ) J_k``; spheres × spheres, capsules and cylinders the same way with their exact
  distances (``maps/primitives.py``), × meshes from coal's distances and normals behind a broad phase;
- **all collision spheres × all moving obstacles** likewise with the moving-obstacle barrier's compiled row
  (``_MovingShapeBlock``: the relative approach ``ẏ = J q̇ + ∂d/∂t`` and the obstacle's curvature share per pair);
- a subtree whose maps or terms have no compiled form is evaluated by the tree's own code (``_Fallback``,
  ``_BaseTerms``), so every tree has a plan;
- the execution law resolves with one Cholesky factorisation for both right-hand sides
  (``kernels.law_solve``, LAPACK ``potrf``/``potrs`` where it declines), and reads every scalar it needs
  from one small matrix product.

In geometric and Lagrangian form every fabric term puts its energy metric into exactly one of the
geometry and forcing channels, so ``M_energy = M_geometry + M_forcing`` for those; the plan only
accumulates a correction for terms it does not know. The goal and the obstacles are runtime inputs: after
``Fabric.set_goal`` the blocks rewrite, in place, the rows of the maps and terms the goal writers declared
(``Inputs.on_goal``: an offset's origin, a limit, a term's shapes) and nothing else (:meth:`Plan.refresh_goal`;
a declared one the plan would bake in without re-reading is :class:`NotPlannable`); after ``set_obstacle_pose``
the world's blocks re-read the poses (:meth:`Plan.refresh_world`).

This module is part of the fabric core and imports nothing of the library: maps declare their block
(``TaskMap.plan_role``), terms their form (``Term.plan_term``), shapes their codes (``Shape.compiled``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from fabricctl.fabric import kernels
from fabricctl.fabric.codes import SLACK
from fabricctl.fabric.execution import BasicDamping, EnergizedGeometry, ExecutionEnergy, ExecutionLaw, SpeedControl
from fabricctl.fabric.spec import Spec, solve
from fabricctl.fabric.tree import Channels, Node, TransformTree, plan_term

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


def _compiled_iso(term, dim: int) -> bool:
    """Whether an isotropic term runs in the point kernel on a base of dimension ``dim``."""
    if plan_term(term) != "isotropic" or kernels.encode_iso(term) is None:
        return False
    return dim == 3 or not kernels.needs_3d(term)


class _PointBlock:
    """All isotropic terms (and execution energies) on one base in one kernel (``kernels.iso_block``): summed in
    base coordinates and pulled back once, ``M += m JᵀJ``, ``f += Jᵀ(f_base + m J̇q̇)`` (``J = I``, ``J̇q̇ = 0`` on
    the root). The shapes' parameters come from their compiled forms (``Shape.compiled``). ``placed``: each term
    with the origin it is summed at and the ``Offset`` map that origin is of (``None``: the base itself); the rows
    of the maps and terms in ``follows`` (ids: what the goal writers change) are the ones :meth:`refresh_goal`
    rewrites."""

    def __init__(self, base: _Base, n: int, placed: list[tuple[object, np.ndarray, object]], execution: int,
                 follows: frozenset[int] = frozenset()):  # fmt: skip
        self.base, self.placed = base, placed
        T, d = len(placed), base.dim
        flags = np.zeros((T, 5))
        mprm = np.zeros((T, kernels.ISO_WIDTH))
        pprm = np.zeros((T, kernels.ISO_WIDTH))
        O = np.zeros((T, d))
        self.kernel = (flags, O, mprm, pprm, float(execution))
        for i, (_, origin, _) in enumerate(placed):
            O[i] = origin
            self._encode(i)
        self._goal_origins = [(i, o) for i, (_, o, m) in enumerate(placed) if m is not None and id(m) in follows]
        self._goal_terms = [(i, t) for i, (t, _, _) in enumerate(placed) if id(t) in follows]
        self.follows_goal = bool(self._goal_origins or self._goal_terms)
        self._eye = np.eye(n)
        self._zero = np.zeros(n)
        B = base.batch  # its point's rows of the batch's arrays (views: each update overwrites them in place)
        self._rows = None if B is None else (B.P[base.row], B.V[base.row], B.J[base.row], B.C[base.row])

    def refreshed(self) -> set[int]:
        """The ids of the maps and terms :meth:`refresh_goal` re-reads."""
        maps = {id(self.placed[i][2]) for i, _ in self._goal_origins}
        return maps | {id(t) for _, t in self._goal_terms}

    def _encode(self, i: int) -> None:
        """Row ``i``: its term's flags and its shapes' parameters (``kernels.encode_iso``), in place."""
        flags, _, mprm, pprm, _ = self.kernel
        fl, mp, pp = kernels.encode_iso(self.placed[i][0])
        flags[i] = fl
        mprm[i, : len(mp)] = mp
        pprm[i, : len(pp)] = pp

    def refresh_goal(self) -> None:
        """After a goal update: the rows that follow the goal read their origins, and their terms' shapes' kinds and
        parameters (``Shape.compiled``, as ``kernels.encode_iso`` reads them; a term's role and gates are fixed),
        again, in place (the kernel's arrays may be views of a :class:`_FramePointBlocks`' ones)."""
        flags, O, mprm, pprm, _ = self.kernel
        for i, origin in self._goal_origins:
            O[i] = origin
        for i, t in self._goal_terms:
            m, p = t.metric.compiled(), t.potential.compiled()
            flags[i, 0], flags[i, 1] = m.kind, p.kind
            mprm[i, : len(m.params)] = m.params
            pprm[i, : len(p.params)] = p.params

    def __call__(self, q, qd, M, f):
        if self.base.batch is None:
            kernels.iso_block(q, qd, self._eye, self._zero, False, *self.kernel, M, f)
        else:
            kernels.iso_block(*self._rows, True, *self.kernel, M, f)


def _forcing(t) -> bool:
    """Whether a term's metric goes to the forcing channel (a geometric-form forcing term)."""
    return t.form != "lagrangian" and t.role == "forcing"


# --------------------------------------------------------------------------------------------- 1-D limits
def _bank(terms) -> np.ndarray | None:
    """The 1-D bank rows ``(T, BANK_WIDTH)`` of separable terms whose shapes have compiled forms, else ``None``."""
    rows = [kernels.encode_bank(t) for t in terms]
    return None if any(r is None for r in rows) else np.array(rows)


class _LimitBlock:
    """All coordinate limits ``x_l = s_l (q[i_l] − limit_l)`` with the same 1-D terms as one map ``q → R^L``
    (``J = S``, a signed selection, ``J̇q̇ = 0``), pulled back as ``diag(Sᵀ m S)`` and ``Sᵀ f``
    (``kernels.limit_block``; a limit both of whose gates are closed contributes exactly zero and is skipped)."""

    def __init__(self, n: int, maps: list, terms: list, bank: np.ndarray, follows: frozenset[int] = frozenset()):
        idx = np.array([m.index for m in maps], dtype=np.int64)
        sign = np.array([m.sign for m in maps], dtype=float)
        limit = np.array([m.limit for m in maps], dtype=float)
        self.channel = 1 if _forcing(terms[0]) else 0
        self.kernel = (idx, sign, limit, bank)
        self._goal_maps = [(j, m) for j, m in enumerate(maps) if id(m) in follows]
        self.follows_goal = bool(self._goal_maps)

    def refreshed(self) -> set[int]:
        return {id(m) for _, m in self._goal_maps}

    def refresh_goal(self) -> None:
        """Re-read the limits that follow the goal (a coordinate target: ``goal_bearing``), in place."""
        limit = self.kernel[2]
        for j, m in self._goal_maps:
            limit[j] = m.limit

    def __call__(self, q, qd, M, f):
        idx, sign, limit, bank = self.kernel
        kernels.limit_block(q, qd, idx, sign, limit, bank, self.channel, M, f)


# --------------------------------------------------------------------------------------------- boxes
class _BoxBlock:
    """Every collision sphere × every box (``SpheresToBoxes``) with its 1-D term bank(s), pulled back through
    the sphere Jacobians: ``Σ_kb m Jᵀ J = Σ_k J_kᵀ (Σ_b m n nᵀ) J_k``, ``Σ_kb Jᵀ f = Σ_k J_kᵀ Σ_b f n``
    (``kernels.box_block``). A broad phase skips the pairs whose contribution is exactly zero, certified by each
    box's bounding ball ``(c_b, ‖h_b‖ + SLACK)``: receding from it for the metric-gated terms, outside it by the
    sphere's radius and margin for ``INSIDE_MARGIN`` (the escape term); never for a bank with an ungated barrier
    (``kernels.box_cull_mode``)."""

    def __init__(self, m, batch, rows, bank):
        self.map, self.batch = m, batch
        half = np.ascontiguousarray(m.half, dtype=float)
        self.kernel = (
            np.asarray(rows, dtype=np.int64),
            np.array(m.rotations, dtype=float),
            np.array(m.centers, dtype=float),
            half,
            np.array(m.velocities, dtype=float),
            np.array(m.accelerations, dtype=float),
            np.asarray(m.radii, dtype=float) + m.margin,
            np.sqrt((half * half).sum(axis=1)) + SLACK,  # bounding radii (the ball's centre: the box's)
            True,
            bank,
        )
        self.cull = bool(kernels.box_cull_mode(bank)[0])

    def set_cull(self, on: bool) -> None:
        """Switch the broad phase (on wherever the bank allows it; off evaluates every pair)."""
        self.kernel = (*self.kernel[:8], bool(on), self.kernel[9])
        self.cull = bool(on) and bool(kernels.box_cull_mode(self.kernel[9])[0])

    def refresh(self) -> None:
        """Re-read the boxes' centres, rotations, velocities and accelerations (runtime inputs)."""
        self.kernel[1][:] = self.map.rotations
        self.kernel[2][:] = self.map.centers
        self.kernel[4][:] = self.map.velocities
        self.kernel[5][:] = self.map.accelerations

    def __call__(self, q, qd, M, f):
        b = self.batch
        kernels.box_block(b.P, b.V, b.J, b.C, *self.kernel, M, f)


class _ShapeBlock:
    """Every collision sphere × every other shape (``SpheresToShapes``): spheres, capsules and cylinders by
    their compiled exact distances in one kernel (``maps/primitives.py``), meshes through coal at the batch's
    sphere centres, pulled back by ``kernels.pairs_block``. A broad phase skips the pairs whose contribution is
    exactly zero (``kernels.prim_vanishes``: receding from the shape's bounding ball for metric-gated terms,
    beyond its reach for terms of compact support), where every term of the bank is one of these."""

    def __init__(self, m, batch, rows, terms, bank):
        self.map, self.batch, self.rows = m, batch, np.asarray(rows, dtype=np.int64)
        self.gated = np.array([t.metric_gate and t.form != "lagrangian" for t in terms], dtype=np.bool_)
        self.reach = np.array([getattr(t.metric, "reach", math.inf) for t in terms], dtype=float)
        self.bank = bank
        self._block = kernels.prim_block
        self.set_cull(bool(np.all(self.gated | np.isfinite(self.reach))))

    def set_cull(self, on: bool) -> None:
        """Switch the broad phase (on wherever the bank allows it; off evaluates every pair)."""
        self.cull = on
        self.kernel = (*_primitives(self.map, self.rows), on, self.gated, self.reach, self.bank)

    def __call__(self, q, qd, M, f):
        b, m = self.batch, self.map
        if m.prim:
            self._block(b.P, b.V, b.J, b.C, *self.kernel, M, f)
        if m.other:
            r = self.rows
            self._coal(b.P[r], b.V[r], b.C[r], M, f)

    def _coal(self, P, V, C, M, f):
        """The coal shapes' pairs that do not vanish (each skipped pair contributes exactly zero)."""
        m = self.map
        keep, active = list(range(len(m.other))), None
        if self.cull:
            D = P[None] - m.ball_centers[:, None]  # (S, K, 3)
            rec = _receding(D, V[None] - m.velocities[m.other][:, None], m.ball_radius[:, None])
            lb = np.sqrt((D * D).sum(axis=2)) - m.ball_radius[:, None] - m.off[None]
            zero = np.ones(rec.shape, dtype=bool)
            for g, r in zip(self.gated.tolist(), self.reach.tolist(), strict=True):
                zero &= (rec if g else False) | (lb >= r)
            active = ~zero
            keep = np.flatnonzero(active.any(axis=1)).tolist()
            if not keep:
                return
            active = active[keep]
        y, xd, Jd, n = m.coal_pairs(P, V, C, keep, active)
        W = V[None] - m.velocities[m.other][keep][:, None]  # relative velocities: the smooth gates' speeds
        vs = np.sqrt((W * W).sum(axis=2))
        kernels.pairs_block(self.batch.J, self.rows, y, xd, vs, Jd, np.ascontiguousarray(n), self.bank, M, f)


def _primitives(m, rows: np.ndarray) -> tuple:
    """The kernel arguments of the spheres ``rows`` against map ``m``'s primitives (``kernels.prim_block``,
    ``kernels.moving_prim_block``): kinds, centres, rotations, dimensions, velocities, accelerations, bounding
    radii and each sphere's offset; the map's own arrays, so pose updates are read at every evaluation."""
    return (rows, m.kinds, m.prim_centers, m.prim_rotations, m.dims, m.prim_velocities, m.prim_accelerations, m.rho,
            m.off)  # fmt: skip


def _receding(D: np.ndarray, W: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """``Wᵀ D ≥ ρ ‖W‖`` per shape and sphere ``(S, K)``: a sphere at ``D`` from a bounding ball's centre moving at
    ``W`` moves away from every point of the ball (``kernels.prim_receding``)."""
    return np.einsum("ski,ski->sk", W, D) >= rho * np.sqrt((W * W).sum(axis=2))


class _MovingShapeBlock:
    """Every collision sphere × every moving obstacle (``SpheresToMovingShapes``) with the moving barrier(s)
    (``terms/moving_barrier.py``, each by its compiled row ``MovingBarrier.compiled``): primitives in one kernel
    (``kernels.moving_prim_block``: the relative ``(y, ẏ, J̇q̇)``, the robot's own approach ``ṙ`` and the obstacle's
    curvature share ``c_o`` per pair), the coal shapes through the map's ``coal_pairs(…, rest=True)`` and
    ``kernels.moving_pairs_block``. The obstacles' velocities and accelerations are read from the map's arrays at
    every evaluation (runtime inputs, ``fabric/inputs.py``). A broad phase skips the pairs whose contribution is
    exactly zero (``kernels.moving_zero``): the sphere recedes from the shape's bounding ball relative to the shape
    and by its own motion (``ẏ ≥ 0`` and ``ṙ ≥ 0``)."""

    def __init__(self, m, batch, rows, terms: np.ndarray):
        self.map, self.batch, self.rows = m, batch, np.asarray(rows, dtype=np.int64)
        self.terms = terms  # (T, MOVING_WIDTH): each term's row
        self._block = kernels.moving_prim_block
        self.set_cull(True)

    def set_cull(self, on: bool) -> None:
        """Switch the broad phase (off evaluates every pair)."""
        self.cull = bool(on)
        self.kernel = (*_primitives(self.map, self.rows), self.cull)

    def __call__(self, q, qd, M, f):
        b, m = self.batch, self.map
        if m.prim:
            for row in self.terms:
                self._block(b.P, b.V, b.J, b.C, *self.kernel, row, M, f)
        if m.other:
            r = self.rows
            self._coal(b.P[r], b.V[r], b.C[r], M, f)

    def _coal(self, P, V, C, M, f):
        """The coal shapes' pairs that do not vanish (each skipped pair contributes exactly zero)."""
        m = self.map
        keep, active = list(range(len(m.other))), None
        vel = m.velocities[m.other]
        if self.cull:
            D = P[None] - m.ball_centers[:, None]  # (S, K, 3)
            rho = m.ball_radius[:, None]
            rec = _receding(D, V[None] - vel[:, None], rho)  # relative to each shape
            own = np.einsum("ski,ki->sk", D, V) >= rho * np.sqrt((V * V).sum(axis=1))[None]  # by its own motion
            active = ~(rec & own)
            keep = np.flatnonzero(active.any(axis=1)).tolist()
            if not keep:
                return
            active = active[keep]
        y, xd, Jd, n, Jr = m.coal_pairs(P, V, C, keep, active, rest=True)
        n = np.ascontiguousarray(n)
        vk = np.ascontiguousarray(vel[keep])
        for row in self.terms:
            kernels.moving_pairs_block(self.batch.J, self.rows, y, xd, Jd, Jr, n, vk, row, M, f)


class _FramePointBlocks:
    """The point blocks of several frame points of one batch in one kernel call (``kernels.iso_blocks``): their
    arrays are concatenated here and each block's become views of them (so its :meth:`_PointBlock.refresh`
    writes here)."""

    def __init__(self, blocks: list[_PointBlock]):
        self.blocks = blocks
        self.batch = blocks[0].base.batch
        rows = np.array([b.base.row for b in blocks], dtype=np.int64)
        sizes = [b.kernel[0].shape[0] for b in blocks]
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        arrays = [np.concatenate([b.kernel[j] for b in blocks]) for j in range(4)]
        ex = np.array([b.kernel[4] for b in blocks], dtype=float)
        for i, b in enumerate(blocks):
            a, e = int(starts[i]), int(starts[i + 1])
            b.kernel = (*[arr[a:e] for arr in arrays], b.kernel[4])
        self.kernel = (rows, starts, *arrays, ex)
        self._following = [b for b in blocks if b.follows_goal]
        self.follows_goal = bool(self._following)

    def refreshed(self) -> set[int]:
        return set().union(*(b.refreshed() for b in self.blocks))

    def refresh_goal(self) -> None:
        for b in self._following:
            b.refresh_goal()

    def __call__(self, q, qd, M, f):
        B = self.batch
        kernels.iso_blocks(B.P, B.V, B.J, B.C, *self.kernel, M, f)


class _PairBlock:
    """Every pair of the robot's own collision spheres (``SpherePairs``, the ``self_collision`` term) with its 1-D
    bank, one rank-one update per pair (``kernels.pair_block``; a pair whose terms' metrics are all zero, e.g.
    not closing under the gated barrier, is skipped)."""

    def __init__(self, m, batch, rows, bank):
        self.batch = batch
        rows = np.asarray(rows, dtype=np.int64)
        ra, rb = rows[np.asarray(m.ia)], rows[np.asarray(m.ib)]  # batch rows of each pair's spheres
        self.kernel = (ra, rb, np.ascontiguousarray(m.offset, dtype=float), bank)

    def __call__(self, q, qd, M, f):
        b = self.batch
        kernels.pair_block(b.P, b.V, b.J, b.C, *self.kernel, M, f)


# --------------------------------------------------------------------------------------------- spheres
class _SphereDistanceBlock:
    """Every normalised sphere distance ``y = ‖x − c‖/r − 1`` (``SphereDistance``) with the same 1-D terms
    on one base, in one kernel (``kernels.sphere_distance_block``)."""

    def __init__(self, base: _Base, n: int, maps: list, bank: np.ndarray):
        self.base, self.maps, self._kernel = base, maps, kernels.sphere_distance_block
        self.centers = np.array([m.center for m in maps], dtype=float)
        self.radii = np.array([m.radius for m in maps], dtype=float)
        self.velocities = np.zeros_like(self.centers)
        self.accelerations = np.zeros_like(self.centers)
        self.bank = bank[None, :]
        self._J = np.zeros((1, base.dim, n))
        self._C = np.zeros(base.dim)
        self.kernel = True

    def refresh(self) -> None:
        """Re-read the spheres' centres, velocities and accelerations (runtime inputs)."""
        for j, m in enumerate(self.maps):
            self.centers[j] = m.center
            self.velocities[j] = m.velocity
            self.accelerations[j] = m.acceleration

    def __call__(self, q, qd, M, f):
        b = self.base
        if b.batch is None:
            self._kernel(q, qd, self._J, self._C, 0, False, self.centers, self.radii, self.velocities,
                         self.accelerations, self.bank, M, f)
        else:
            B, k = b.batch, b.row
            self._kernel(B.P[k], B.V[k], B.J, B.C[k], k, True, self.centers, self.radii, self.velocities,
                         self.accelerations, self.bank, M, f)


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
    rate = node.map.time_rate()
    xd = J @ pyd if rate is None else J @ pyd + rate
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


class _BaseTerms:
    """Terms without a compiled form on a base itself, evaluated by their own code and pulled back."""

    def __init__(self, terms, base: _Base, n: int):
        self.terms, self.base, self.n = terms, base, n

    def __call__(self, q, qd, M, f):
        x, xd = self.base.state(q, qd)
        total = Channels()
        for t in self.terms:
            total = total + t.evaluate(x, xd)
        if self.base.batch is not None:
            b, k = self.base.batch, self.base.row
            total = total.pull(b.J[k], b.C[k])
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
        self._energized, self._damped = isinstance(law, EnergizedGeometry), isinstance(law, BasicDamping)
        self._X = np.zeros((n, 2))
        self._S = np.zeros(8)
        self._following = [b for b in blocks if getattr(b, "follows_goal", False)]
        self.compile_s = 0.0  # the first evaluation's time (JIT compilation or loading the kernel cache)

    def refresh_goal(self) -> None:
        """After a goal update (``Fabric.set_goal``): the blocks with rows that follow the goal (the maps and terms
        the goal writers declared, ``Inputs.on_goal``) rewrite those rows and nothing else."""
        for blk in self._following:
            blk.refresh_goal()

    def refresh_world(self) -> None:
        """After an obstacle moved (``Fabric.set_obstacle_pose``): the box blocks re-read the boxes' poses
        (the shape blocks and the tree's maps read the maps' own arrays)."""
        for blk in self._blocks:
            if isinstance(blk, _BoxBlock | _SphereDistanceBlock):
                blk.refresh()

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
        return math.sqrt(float(x.dot(x)))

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
        if self._energized:
            return a_le * qd - X[:, 0]
        if self._damped:
            return (a_le - law.beta) * qd - X[:, 1]
        a_ex0 = 0.0 if qMxq <= _TINY else -(-x0Mx + s_fx) / qMxq
        a_exf = 0.0 if qMxq <= _TINY else -(-x1Mx + s_fx) / qMxq
        return law.regulation(a_ex0, a_exf, a_le, 0.5 * qMxq, self.goal_distance(), law.speed_ratio(qd)) * qd - X[:, 1]


def build_plan(tree: TransformTree, law: ExecutionLaw, goal_space: str, goal_changes: Sequence[object] = ()) -> Plan:
    """Compile ``tree`` into a :class:`Plan` (raises :class:`NotPlannable` for a goal space it cannot read, or for a
    map or term in ``goal_changes`` — what the goal writers change, ``Inputs.goal_changes`` — that the plan would
    bake into a kernel's arrays without re-reading it at :meth:`Plan.refresh_goal`)."""

    n = tree.dim
    follows = frozenset(id(o) for o in goal_changes)
    live: set[int] = set()  # maps and terms the tree's own code evaluates (read at every evaluation)
    root = tree.root
    # points (frame, offset in the frame) every kinematic map reads, per kinematics object
    frames: dict[int, tuple[object, list[tuple[str, tuple[float, float, float]]]]] = {}
    origin = (0.0, 0.0, 0.0)

    def want(kin, names, offset=origin):
        entry = frames.setdefault(id(kin), (kin, []))
        for nm in names:
            if (nm, offset) not in entry[1]:
                entry[1].append((nm, offset))

    def role(c: Node) -> str | None:
        return type(c.map).plan_role

    # the pair maps' roles and the plan form their terms must have (each its compiled block below)
    pair_terms = {"boxes": "bank", "shapes": "bank", "sphere_pairs": "bank", "moving_shapes": "moving"}
    pairs = tuple(pair_terms)

    def encoded(c: Node) -> np.ndarray | None:
        """The compiled rows ``(T, width)`` of a pair map's terms (a 1-D bank, or the terms' own rows:
        ``Term.compiled``), else ``None``."""
        form = pair_terms[role(c)]
        if c.children or not c.terms or any(plan_term(t) != form for t in c.terms):
            return None
        if form == "bank":
            return _bank(c.terms)
        rows = [t.compiled() for t in c.terms]
        return None if any(r is None for r in rows) else np.array(rows)

    for node in root.children:
        if role(node) in pairs and encoded(node) is not None:
            want(node.map.kinematics, node.map.frames)
    for node in root.children:
        if role(node) == "point":
            frame, offset = node.map.point()
            want(node.map.kinematics, [frame], offset)
    batches = {
        key: kin.batch([nm for nm, _ in pts], np.array([o for _, o in pts], dtype=float))
        for key, (kin, pts) in frames.items()
    }

    def frame_base(kin, point) -> _Base:
        return _Base(3, batches[id(kin)], frames[id(kin)][1].index(point))

    blocks: list[Block] = []
    exact = True
    tree_prepare = False
    root_base = _Base(n)
    bases: dict[str, _Base] = {"root": root_base}

    def sphere_bank(c: Node) -> np.ndarray | None:
        """The 1-D bank row of a childless ``SphereDistance`` with one fabric term, if it has a compiled form."""
        if role(c) != "sphere_distance" or c.children or len(c.terms) != 1:
            return None
        t = c.terms[0]
        if plan_term(t) is None:
            return None
        return kernels.encode_bank(t)

    def point_block(base: _Base, node: Node) -> None:
        nonlocal exact, tree_prepare
        placed: list[tuple[object, np.ndarray]] = []
        execution = 0
        others: list = []
        spheres: dict[bytes, tuple[list, np.ndarray]] = {}
        for t in node.terms:
            if _compiled_iso(t, base.dim):
                placed.append((t, np.zeros(base.dim), None))
            elif isinstance(t, ExecutionEnergy):
                execution += 1
            else:
                others.append(t)
        for c in node.children:
            bank = sphere_bank(c)
            iso = all(_compiled_iso(t, base.dim) for t in c.terms)
            if role(c) == "offset" and not c.children and iso and c.terms:
                placed.extend((t, c.map.origin, c.map) for t in c.terms)
                bases[c.name] = base
                _goal_origins[c.name] = c.map.origin
            elif bank is not None:
                spheres.setdefault(bank.tobytes(), ([], bank))[0].append(c.map)
            elif node is root and role(c) in ("limit", "point", *pairs):
                continue  # handled below
            else:
                blocks.append(_Fallback(c, base, n))
                live.update(_ids(c))
                exact = False
                tree_prepare = tree_prepare or _reads_kinematics(c)
        if others:
            exact = False
            blocks.append(_BaseTerms(others, base, n))
            live.update(id(t) for t in others)
        if placed or execution:
            blocks.append(_PointBlock(base, n, placed, execution, follows))
        for maps, bank in spheres.values():
            blocks.append(_SphereDistanceBlock(base, n, maps, bank))

    _goal_origins: dict[str, np.ndarray] = {}
    # root and its offsets
    point_block(root_base, root)
    # coordinate limits: group by their terms
    limits: dict[tuple, tuple[list, list]] = {}
    for c in root.children:
        if role(c) != "limit":
            continue
        ok = not c.children and len(c.terms) == 1 and plan_term(c.terms[0]) is not None
        bank = _bank(c.terms) if ok else None
        if bank is None:
            blocks.append(_Fallback(c, root_base, n))
            live.update(_ids(c))
            exact = False
            continue
        t = c.terms[0]
        key = (t.metric, t.potential, t.role, t.form, t.metric_gate, t.policy_gate, getattr(t, "gate_band", 0.0))
        limits.setdefault(key, ([], [], bank))
        limits[key][0].append(c.map)
        limits[key][1].append(t)
    for maps, terms, bank in limits.values():
        blocks.append(_LimitBlock(n, maps, terms, bank, follows))
    # frame points: their point blocks of one batch in one kernel call, where the first of them was
    first = len(blocks)
    for c in root.children:
        if role(c) == "point":
            base = frame_base(c.map.kinematics, c.map.point())
            bases[c.name] = base
            point_block(base, c)
    for batch in batches.values():
        points = [b for b in blocks[first:] if isinstance(b, _PointBlock) and b.base.batch is batch]
        if len(points) > 1:
            at = blocks.index(points[0])
            blocks[:] = [b for b in blocks if not any(b is p for p in points)]
            blocks.insert(at, _FramePointBlocks(points))
    # sphere-box and sphere-shape banks
    for c in root.children:
        if role(c) not in pairs:
            continue
        bank = encoded(c)
        if bank is None:
            blocks.append(_Fallback(c, root_base, n))
            live.update(_ids(c))
            exact = False
            tree_prepare = True
            continue
        kin = c.map.kinematics
        names = frames[id(kin)][1]
        rows = [names.index((nm, origin)) for nm in c.map.frames]
        if role(c) == "boxes":
            blocks.append(_BoxBlock(c.map, batches[id(kin)], rows, bank))
        elif role(c) == "sphere_pairs":
            blocks.append(_PairBlock(c.map, batches[id(kin)], rows, bank))
        elif role(c) == "moving_shapes":
            blocks.append(_MovingShapeBlock(c.map, batches[id(kin)], rows, bank))
        else:
            blocks.append(_ShapeBlock(c.map, batches[id(kin)], rows, c.terms, bank))
    # goal space
    if goal_space in _goal_origins:
        goal = (bases[goal_space], _goal_origins[goal_space])
    elif goal_space in bases:
        goal = (bases[goal_space], None)
    else:
        raise NotPlannable(f"goal space {goal_space!r} is not a point base or an offset of one")
    refreshed = set().union(*(b.refreshed() for b in blocks if hasattr(b, "refreshed")))
    stale = (follows & _ids(root)) - refreshed - live
    if stale:
        raise NotPlannable(f"{len(stale)} goal-dependent maps or terms the plan would not re-read at a goal update")
    plan = Plan(n, law, list(batches.values()), blocks, goal, tree.prepare if tree_prepare else None, exact)
    t0 = time.perf_counter()  # compile (or load from numba's cache) every kernel for this plan's argument types
    with np.errstate(all="ignore"):
        plan.accel(np.zeros(n), np.full(n, 0.1))
    plan.compile_s = time.perf_counter() - t0
    return plan


def _ids(node: Node) -> set[int]:
    """The ids of the maps and terms of the subtree at ``node``."""
    out = {id(node.map), *(id(t) for t in node.terms)}
    for c in node.children:
        out |= _ids(c)
    return out


def _reads_kinematics(node: Node) -> bool:
    return hasattr(node.map, "kinematics") or any(_reads_kinematics(c) for c in node.children)
