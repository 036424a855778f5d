"""The design linter (``fabricctl check``): the theory's properties, checked numerically per term of a behaviour
on random states of a scene.

For every term of the compiled fabric (all instances a YAML term places: per collision point, per joint, per
cubby ...), at states ``(q, q̇)`` of the scene (configurations within the joint limits or near the problems'
starts, clear of obstacles and limits, random velocities) pushed through the tree to the term's space:

- **geometry HD2**: the geometry channel ``(M, f)`` of the term has ``f(x, λẋ) = λ² f(x, ẋ)`` for ``λ > 0``
  (``f = −Mπ``: the policy is homogeneous of degree 2 in the velocity; paper Sec. IV).
- **metric HD0**: every metric the term emits (geometry, energy, forcing channel) is unchanged by ``ẋ → λẋ``.
- **metric PSD**: every such metric is symmetric positive semi-definite.
- **forcing ∇ψ**: the force ``f_f`` of a forcing term (``M ∇ψ₁``, or ``∇ψ = 2 g ∇ψ₁`` in Lagrangian form) is a
  position-only gradient field: independent of ``ẋ``, and its Jacobian ``∂f_f/∂x`` (central differences) is
  symmetric (curl-free). Otherwise no potential ``ψ`` with ``∇ψ = f_f`` exists and the forced fabric's
  Lyapunov argument (``H_e + ψ`` decreasing under damping) fails.
- **energy conserved**: the energized unforced geometry ``q̈ = π₀ + α_Le q̇`` of the term alone (its instances
  on their own tree) conserves the term's Finsler energy: RK4 over a short horizon, relative change of
  ``Σ Le`` below a tolerance (refined with smaller steps before a failure is reported). A step across a
  discontinuity of the metric (a switch such as ``step(y₁ < d_f)`` of Eq. 13) is not a drift: such steps are
  located by bisection, left out, and reported as a note.

A whole-fabric row checks the root geometry ``π₀`` for HD2 and the energized geometry of all terms together.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fabricctl.config.errors import ConfigError, unknown_name_hint
from fabricctl.config.load import LoadedBehavior, load_behavior
from fabricctl.config.scene import ProblemConfig
from fabricctl.experiments.checks import check_against_scene, light_problems, load_scene_runtime
from fabricctl.fabric import EnergizedGeometry, Fabric, TransformTree, rk4
from fabricctl.fabric.execution import resolve
from fabricctl.fabric.tree import Channels, Node, Term
from fabricctl.maps.basic import CoordinateLimit, SphereDistance
from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.shapes import SpheresToShapes
from fabricctl.maps.sphere_pairs import SpherePairs

__all__ = [
    "PROPERTIES",
    "CheckReport",
    "PropertyResult",
    "TermReport",
    "check_fabric",
    "check_table",
    "compile_problem",
    "load_for_scene",
    "run_check",
]

PROPERTIES = ("geometry HD2", "metric HD0", "metric PSD", "forcing ∇ψ", "energy conserved")
LAMBDAS = (0.5, 2.0, 3.0)
TOL_HD = 1e-7  # relative, homogeneity (exact up to rounding)
TOL_PSD = 1e-9  # relative to the metric's size
TOL_CURL = 1e-4  # relative asymmetry of the force Jacobian (central differences)
TOL_ENERGY = 1e-3  # relative energy change over the horizon
HORIZON = 0.1  # s
STEPS = 50


# ============================================================================================ results


@dataclass
class PropertyResult:
    status: str = "n/a"  # "pass", "fail" or "n/a"
    worst: float = 0.0
    detail: str = ""
    notes: list[str] = field(default_factory=list)

    def record(self, err: float, tol: float, detail: str) -> None:
        """One evaluation with relative error ``err``: the worst one is kept."""
        if not math.isfinite(err):
            err = math.inf
        if self.status == "n/a":
            self.status = "pass"
        if err > self.worst or (self.worst == 0.0 and not self.detail):
            self.worst, self.detail = err, detail
        if err > tol:
            self.status = "fail"

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status, "worst": self.worst, "detail": self.detail, "notes": self.notes}


@dataclass
class TermReport:
    term: str
    layer: str
    type: str
    channel: str
    instances: int
    results: dict[str, PropertyResult] = field(default_factory=lambda: {p: PropertyResult() for p in PROPERTIES})

    @property
    def ok(self) -> bool:
        return all(r.status != "fail" for r in self.results.values())

    def failures(self) -> list[tuple[str, PropertyResult]]:
        return [(p, r) for p, r in self.results.items() if r.status == "fail"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "term": self.term,
            "layer": self.layer,
            "type": self.type,
            "channel": self.channel,
            "instances": self.instances,
            "ok": self.ok,
            "results": {p: r.to_dict() for p, r in self.results.items()},
        }


@dataclass
class CheckReport:
    behavior: str
    scene: str
    problem: str
    states: int
    terms: list[TermReport]

    @property
    def ok(self) -> bool:
        return all(t.ok for t in self.terms)

    def to_dict(self) -> dict[str, Any]:
        return {
            "behavior": self.behavior,
            "scene": self.scene,
            "problem": self.problem,
            "states": self.states,
            "ok": self.ok,
            "terms": [t.to_dict() for t in self.terms],
        }


# ============================================================================================ loading


def compile_problem(runtime: Any, loaded: LoadedBehavior, problem: ProblemConfig) -> Fabric:
    """The fabric ``SceneRuntime.run_problem`` would run for ``problem``, as the reference tree."""
    return runtime.compile(loaded.config, problem, fast=False)


def _problems(runtime: Any) -> list[ProblemConfig]:
    """The scene's problems with their start configurations (cubby starts by IK), else without starts."""
    try:
        return list(runtime.problems())
    except ValueError:
        return light_problems(runtime)


def load_for_scene(
    scene: str | Path, behavior: str | Path | None = None, sets: Sequence[str] = (), problem: str | None = None
) -> tuple[LoadedBehavior, Any, Fabric, ProblemConfig]:
    """Scene (checked, with its robot) + behaviour (the scene's default if ``None``, checked against the
    scene) + the compiled fabric of ``problem`` (the first if ``None``). Every problem -> ``ConfigError``."""
    cfg, src, runtime = load_scene_runtime(scene)
    if behavior is None:
        if cfg.behavior is None:
            raise ConfigError.at(src, (), "the scene names no default behaviour", "pass --behavior FILE", where="key")
        behavior = (Path(scene).resolve().parent / cfg.behavior).resolve()
    loaded = load_behavior(behavior, sets)
    check_against_scene(loaded, runtime)
    problems = _problems(runtime)
    if not problems:
        raise ConfigError.at(
            src, (), "the scene has no problems", "add `problems:` (or `cubbies.default`)", where="key"
        )
    chosen = problems[0]
    if problem is not None:
        ids = [p.id for p in problems]
        if problem not in ids:
            raise ConfigError.at(
                src,
                ("problems",),
                f"no problem {problem!r} (given to --problem)",
                unknown_name_hint(problem, ids, what="problem ids"),
                where="key",
            )
        chosen = problems[ids.index(problem)]
    return loaded, runtime, compile_problem(runtime, loaded, chosen), chosen


# ============================================================================================ states


def _barrier_maps() -> tuple[type, ...]:

    return (CoordinateLimit, SphereDistance, SpheresToBoxes, SpheresToShapes, SpherePairs)


def _valid(tree: TransformTree, margin: float = 0.01) -> bool:
    """After ``forward``: every state finite, every obstacle / limit distance above ``margin``."""
    barriers = _barrier_maps()
    for node in tree.nodes():
        if node.x is None or not np.all(np.isfinite(node.x)) or not np.all(np.isfinite(node.xd)):
            return False
        if isinstance(node.map, barriers) and node.x.size and float(np.min(node.x)) <= margin:
            return False
    return True


def sample_states(
    tree: TransformTree, runtime: Any, problems: Sequence[ProblemConfig], n: int, rng: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` valid root states: half uniform within the limits (robots) or around the problems (points), half
    near the problems' starts; velocities random with norms in [0.3, 1.5]."""
    nq = tree.dim
    starts = [np.array(p.start, dtype=float) for p in problems if len(p.start) == nq]
    robot = getattr(runtime.system, "robot", None)
    if robot is not None:
        lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
        span = hi - lo
        lo, hi = lo + 0.05 * span, hi - 0.05 * span
        spread = 0.15
    else:
        pts = [*starts] + [np.array(p.position(), dtype=float) for p in problems if len(p.position()) == nq]
        pts += [np.asarray(c, dtype=float) for c, _ in getattr(runtime, "circles", []) if len(c) == nq]
        pts = np.array(pts) if pts else np.zeros((1, nq))
        lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
        spread = 0.3
    if not starts:
        starts = [0.5 * (lo + hi)]
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for attempt in range(200 * n):
        if len(out) >= n:
            break
        if attempt % 2 == 0:
            q = rng.uniform(lo, hi)
        else:
            q = starts[rng.integers(len(starts))] + rng.normal(scale=spread, size=nq)
            if robot is not None:
                q = np.clip(q, lo, hi)
        qd = rng.normal(size=nq)
        qd *= rng.uniform(0.3, 1.5) / max(float(np.linalg.norm(qd)), 1e-12)
        tree.forward(q, qd)
        if _valid(tree):
            out.append((q, qd))
    return out


# ============================================================================================ the checks


@dataclass
class _Instance:
    node: Node
    term: Term


def _group(tree: TransformTree, loaded: LoadedBehavior | None) -> dict[str, list[_Instance]]:
    """Term instances on the tree by the YAML term that placed them (``name`` or ``name:suffix``)."""
    names = [t.name for _, t in loaded.terms()] if loaded is not None else []
    groups: dict[str, list[_Instance]] = {}
    for node in tree.nodes():
        for term in node.terms:
            if getattr(term, "channel", "") == "execution":
                continue
            name = term.name
            key = next((n for n in names if name == n or name.startswith(n + ":")), name.split(":")[0])
            groups.setdefault(key, []).append(_Instance(node, term))
    return groups


def _rel(a: np.ndarray, b: np.ndarray, floor: float = 1e-12) -> float:
    """``‖a − b‖ / max(‖b‖, floor)`` (max norms)."""
    d = float(np.max(np.abs(a - b))) if a.size else 0.0
    s = float(np.max(np.abs(b))) if b.size else 0.0
    return d / max(s, floor) if d > 0 else 0.0


def _metrics(ch: Channels) -> list[tuple[str, np.ndarray]]:
    return [
        (name, s.M)
        for name, s in (("geometry", ch.geometry), ("energy", ch.energy), ("forcing", ch.forcing))
        if s is not None
    ]


def _fmt(v: np.ndarray) -> str:
    return np.array2string(np.asarray(v), precision=3, max_line_width=200, threshold=8, suppress_small=True)


def _psd_error(M: np.ndarray) -> float:
    if not np.all(np.isfinite(M)):
        return math.inf
    if M.ndim == 1:
        scale = max(1.0, float(np.max(np.abs(M))) if M.size else 0.0)
        return max(0.0, -float(np.min(M))) / scale if M.size else 0.0
    scale = max(1.0, float(np.max(np.abs(M))))
    asym = float(np.max(np.abs(M - M.T))) / scale
    neg = max(0.0, -float(np.min(np.linalg.eigvalsh(0.5 * (M + M.T))))) / scale
    return max(asym, neg)


def _static_checks(inst: _Instance, x: np.ndarray, xd: np.ndarray, rep: TermReport, rng: np.random.Generator,
                   scaled: Callable[[float], Channels]) -> None:  # fmt: skip
    """The per-state properties; ``scaled(λ)``: the term's channels with the root velocity scaled by ``λ``."""
    term = inst.term
    ch = term.evaluate(x, xd)
    where = f"x={_fmt(x)}, ẋ={_fmt(xd)}"
    geo, hd0, psd, grad = (rep.results[p] for p in PROPERTIES[:4])
    for lam in LAMBDAS:
        chl = scaled(lam)
        if ch.geometry is not None and chl.geometry is not None:
            f0 = lam**2 * ch.geometry.f
            geo.record(_rel(chl.geometry.f, f0), TOL_HD, f"f(x, {lam:g}ẋ) vs {lam:g}² f(x, ẋ) at {where}")
        for (name, M0), (_, Ml) in zip(_metrics(ch), _metrics(chl), strict=False):
            hd0.record(_rel(Ml, M0), TOL_HD, f"{name} metric M(x, {lam:g}ẋ) vs M(x, ẋ) at {where}")
    for name, M in _metrics(ch):
        psd.record(_psd_error(M), TOL_PSD, f"{name} metric at {where}: smallest eigenvalue {_min_eig(M):.3g}")
    if ch.forcing is not None and np.any(ch.forcing.f != 0):
        F = ch.forcing.f
        for label, v in (("−ẋ", -xd), ("2ẋ", 2.0 * xd), ("another ẋ", rng.normal(size=xd.shape))):
            Fv = term.evaluate(x, v).forcing
            Fv = np.zeros_like(F) if Fv is None else Fv.f
            grad.record(_rel(Fv, F), TOL_HD, f"force depends on the velocity: f_f(x, {label}) ≠ f_f(x, ẋ) at {where}")
        if x.size > 1:
            J = _force_jacobian(term, x, xd)
            scale = max(float(np.max(np.abs(J))), 1e-12)
            grad.record(
                float(np.max(np.abs(J - J.T))) / scale,
                TOL_CURL,
                f"∂f_f/∂x is not symmetric (curl ≠ 0: no potential) at {where}",
            )


def _min_eig(M: np.ndarray) -> float:
    if not np.all(np.isfinite(M)):
        return math.nan
    if M.ndim == 1:
        return float(np.min(M)) if M.size else 0.0
    return float(np.min(np.linalg.eigvalsh(0.5 * (M + M.T))))


def _force_jacobian(term: Term, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
    h = 1e-6 * max(1.0, float(np.max(np.abs(x))))
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        fp, fm = term.evaluate(x + e, xd).forcing, term.evaluate(x - e, xd).forcing
        cols.append(((fp.f if fp else 0.0) - (fm.f if fm else 0.0)) / (2 * h))
    return np.stack(cols, axis=1)


class _System:
    """What the energy check integrates: ``q̈ = π₀ + α_Le q̇`` (``EnergizedGeometry``), its energy and valid
    region; either a whole tree (root coordinates) or one term alone on its own space."""

    def __init__(self, tree: TransformTree | None = None, term: Term | None = None, barrier: bool = False):
        self.tree, self.term, self.barrier, self.law = tree, term, barrier, EnergizedGeometry()
        self._x: np.ndarray | None = None

    @staticmethod
    def of_term(inst: _Instance) -> _System:
        """The term alone on its own space: ``x`` is the configuration, so that the metric is full rank where
        the term is on and the check is about the term, not about the map that carries it."""
        return _System(term=inst.term, barrier=isinstance(inst.node.map, _barrier_maps()))

    def accel(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        if self.tree is not None:
            return self.law.accel(self.tree.evaluate(q, qd), qd, 1.0)
        ch = self.term.evaluate(q, qd)
        if all(s is None or s.M.ndim == 2 for s in ch._parts()):
            return self.law.accel(ch.filled(q.size), qd, 1.0)
        return _diagonal_energized(ch, qd)  # a bank of 1-D terms: the same law, element-wise

    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        if self.tree is None:
            self._x = q
            return float(self.term.energy_value(q, qd))
        self.tree.forward(q, qd)
        return float(sum(t.energy_value(n.x, n.xd) for n in self.tree.nodes() for t in n.terms))

    def valid(self) -> bool:
        """After ``energy``: the state is finite and clear of barriers."""
        if self.tree is not None:
            return _valid(self.tree)
        x = self._x
        return bool(np.all(np.isfinite(x)) and (not self.barrier or float(np.min(x)) > 0.0))


def _diagonal_energized(ch: Channels, qd: np.ndarray) -> np.ndarray:
    """``π₀ + α_Le ẋ`` for diagonal (1-D array) metrics: ``π₀ = −f_g / (M_g + M_f)`` where the metric is on."""
    n = qd.size
    zero = np.zeros(n)

    def diag(s: Any) -> tuple[np.ndarray, np.ndarray]:
        if s is None:
            return zero, zero
        return (np.diag(s.M) if s.M.ndim == 2 else s.M), s.f

    (mg, fg), (mf, _), (me, fe) = diag(ch.geometry), diag(ch.forcing), diag(ch.energy)
    m = mg + mf
    pi0 = np.where(m > 1e-300, -fg / np.where(m > 1e-300, m, 1.0), 0.0)
    denom = float(qd @ (me * qd))
    alpha = 0.0 if denom <= 1e-12 else float(-(qd @ (me * pi0 + fe)) / denom)
    return pi0 + alpha * qd


def _energy_drift(sys: _System, q0: np.ndarray, qd0: np.ndarray, steps: int) -> tuple[float, int, bool]:
    """Relative change of the energy along the energized geometry over ``HORIZON``; returns
    ``(drift, discontinuities stepped over, trajectory left the valid region)``. A term alone leaves its metric's
    support where the metric falls to zero continuously (a C¹ switch): ``Le = G‖ẋ‖²`` held while ``G → 0`` drives
    ``‖ẋ‖ → ∞``, so the run stops where the metric scale ``Le/‖ẋ‖²`` has fallen below 1 % of its start."""
    dt = HORIZON / steps
    e0 = sys.energy(q0, qd0)
    g0 = e0 / max(float(qd0 @ qd0), 1e-300)
    q, qd, e = q0, qd0, e0
    change, jumps, left = 0.0, 0, False
    scale = abs(e0)
    seen: list[float] = []  # |ΔLe| of the steps so far: a jump stands out from them
    for _ in range(steps):
        with np.errstate(all="ignore"):
            try:
                q1, qd1 = rk4(sys.accel, q, qd, dt)
            except np.linalg.LinAlgError:
                left = True
                break
        if not (np.all(np.isfinite(q1)) and np.all(np.isfinite(qd1))):
            left = True
            break
        e1 = sys.energy(q1, qd1)
        if not sys.valid() or not math.isfinite(e1) or e1 < 0.01 * g0 * float(qd1 @ qd1):
            left = True
            break
        step = abs(e1 - e)
        spike = step > 1e-4 * max(scale, abs(e1)) and (len(seen) < 3 or step > 20.0 * float(np.median(seen)))
        if spike and _jumps(sys, (q, qd), (q1, qd1), e, e1):
            jumps += 1
        else:
            change += e1 - e
            seen.append(step)
        q, qd, e = q1, qd1, e1
        scale = max(scale, abs(e1))
    return abs(change) / max(scale, 1e-300), jumps, left


def _jumps(sys: _System, a: tuple, b: tuple, ea: float, eb: float) -> bool:
    """Whether the energy is discontinuous between two states: bisection on the segment joining them keeps
    an energy difference of at least half the step's change down to a 1e-9 fraction of the step."""
    if abs(eb - ea) <= 1e-6 * max(abs(ea), abs(eb), 1e-300):
        return False
    lo, hi, elo, ehi = 0.0, 1.0, ea, eb
    jump = abs(eb - ea)

    def at(s: float) -> float:
        return sys.energy(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]))

    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        em = at(mid)
        if abs(em - elo) >= abs(ehi - em):
            hi, ehi = mid, em
        else:
            lo, elo = mid, em
    return abs(ehi - elo) > 0.5 * jump


def _energy_check(
    candidates: Sequence[tuple[_System, np.ndarray, np.ndarray]], res: PropertyResult, trajectories: int
) -> None:
    """Up to ``trajectories`` runs from the candidate ``(system, state)`` pairs where the energy is not zero
    (``ẋ`` is also tried reversed: a velocity gate may be off one way)."""
    used = 0
    for sys, q, v in candidates:
        if used >= trajectories:
            break
        qd = next((w for w in (v, -v) if sys.energy(q, w) > 1e-12), None)
        if qd is None:
            continue  # the metric is off here (gate / switch): nothing to conserve
        used += 1
        # RK4's error shrinks (~256x) with a 4x smaller step, a real drift does not: refine while it shrinks
        steps = STEPS
        drift, jumps, left = _energy_drift(sys, q, qd, steps)
        converging = False
        while drift > TOL_ENERGY and steps < 16 * STEPS:
            steps *= 4
            finer, jumps, left = _energy_drift(sys, q, qd, steps)
            converging = finer < 0.25 * drift
            drift = finer
            if not converging:
                break
        detail = f"relative change of Le over {HORIZON:g} s (RK4, {steps} steps) from x={_fmt(q)}, ẋ={_fmt(qd)}"
        stiff = drift > TOL_ENERGY and converging
        res.record(drift, math.inf if stiff else TOL_ENERGY, detail)
        if stiff:
            res.notes.append(f"stiff: the change still shrinks with the step ({steps} RK4 steps: {drift:.1e})")
        if jumps:
            res.notes.append(f"stepped over {jumps} discontinuit{'y' if jumps == 1 else 'ies'} of the metric")
        if left:
            res.notes.append("a trajectory reached an obstacle or limit, or left the metric's support"
                             "; checked up to there")
    if used == 0 and res.status == "n/a":
        res.detail = "the energy is zero on every sampled state"


def check_fabric(
    tree: TransformTree,
    states: Sequence[tuple[np.ndarray, np.ndarray]],
    loaded: LoadedBehavior | None = None,
    *,
    trajectories: int = 4,
    rng: np.random.Generator | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[TermReport]:
    """Per-term reports (and a whole-fabric one) for a compiled tree on the given root states."""
    rng = rng or np.random.default_rng(0)
    types = {t.name: t.type for _, t in loaded.terms()} if loaded is not None else {}
    layers = {t.name: layer for layer, t in loaded.terms()} if loaded is not None else {}
    reports = []
    for name, instances in _group(tree, loaded).items():
        first = instances[0].term
        rep = TermReport(
            name,
            layers.get(name, getattr(first, "layer", "")),
            types.get(name, type(first).__name__),
            str(getattr(first, "channel", "geometry")),
            len(instances),
        )
        if progress:
            progress(name)
        local: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in instances]
        for q, qd in states:
            tree.forward(q, qd)
            for k, inst in enumerate(instances):
                x, xd = inst.node.x.copy(), inst.node.xd.copy()
                local[k].append((x, xd))
                _static_checks(inst, x, xd, rep, rng, _scaling(tree, q, qd, inst, x, xd))
        # energy: the instances in turn, each from a different sampled state; a smooth gate reads its space's
        # speeds, so it has no term-alone system (and Le changes by g ẋ² Ṡ in its band, terms/separable.py): the
        # whole fabric's row checks it
        kept = [k for k, inst in enumerate(instances) if not getattr(inst.term, "gate_band", 0.0) > 0.0]
        if len(kept) < len(instances):
            rep.results["energy conserved"].notes.append("smooth gates: checked with the whole fabric")
        systems = [_System.of_term(instances[k]) for k in kept]
        local = [local[k] for k in kept]
        n = len(kept)
        order = [(i, (i + r) % n) for r in range(n) for i in range(len(states))]
        candidates = [(systems[k], *local[k][i]) for i, k in order]
        _energy_check(candidates, rep.results["energy conserved"], trajectories)
        reports.append(rep)
    reports.append(_whole(tree, states, max(1, trajectories // 2)))
    return reports


def _scaling(tree: TransformTree, q: np.ndarray, qd: np.ndarray, inst: _Instance, x: np.ndarray,
             xd: np.ndarray) -> Callable[[float], Channels]:  # fmt: skip
    """``λ ↦`` the term's channels at ``(q, λq̇)``: at ``(x, λẋ)`` in its own space (a map's velocity is linear in
    its parent's), or, for a term that also reads its space's ``gate_speeds`` (a smooth gate), with the tree pushed
    forward at ``λq̇`` (the speeds scale too) and back."""
    if not getattr(inst.term, "gate_band", 0.0) > 0.0:
        return lambda lam: inst.term.evaluate(x, lam * xd)

    def scaled(lam: float) -> Channels:
        tree.forward(q, lam * qd)
        ch = inst.term.evaluate(inst.node.x, inst.node.xd)
        tree.forward(q, qd)
        return ch

    return scaled


def _whole(tree: TransformTree, states: Sequence[tuple[np.ndarray, np.ndarray]], trajectories: int) -> TermReport:
    rep = TermReport("(whole fabric)", "", "root", "all", sum(len(n.terms) for n in tree.nodes()))
    geo, hd0, psd = rep.results["geometry HD2"], rep.results["metric HD0"], rep.results["metric PSD"]
    for q, qd in states:
        ch = tree.evaluate(q, qd)
        r0 = resolve(ch, qd).pi0
        where = f"q={_fmt(q)}, q̇={_fmt(qd)}"
        for lam in LAMBDAS:
            chl = tree.evaluate(q, lam * qd)
            rl = resolve(chl, lam * qd).pi0
            geo.record(_rel(rl, lam**2 * r0, 1e-9), 1e-6, f"root π₀(q, {lam:g}q̇) vs {lam:g}² π₀(q, q̇) at {where}")
            for (name, M0), (_, Ml) in zip(_metrics(ch), _metrics(chl), strict=False):
                hd0.record(_rel(Ml, M0), TOL_HD, f"root {name} metric M(q, {lam:g}q̇) vs M(q, q̇) at {where}")
        for name, M in _metrics(ch):
            psd.record(_psd_error(M), TOL_PSD, f"root {name} metric at {where}: smallest eigenvalue {_min_eig(M):.3g}")
    root = _System(tree=tree)
    _energy_check([(root, q, qd) for q, qd in states], rep.results["energy conserved"], trajectories)
    return rep


# ============================================================================================ the command


def run_check(
    behavior: str | Path,
    scene: str | Path,
    *,
    samples: int = 20,
    seed: int = 0,
    sets: Sequence[str] = (),
    trajectories: int | None = None,
) -> CheckReport:
    """``fabricctl check``: load and check both files, compile the first problem, sample ``samples`` states and
    run every check on every term; energy conservation on ``trajectories`` states (default ``max(2, N/5)``)."""
    loaded, runtime, fabric, problem = load_for_scene(scene, behavior, sets)
    rng = np.random.default_rng(seed)
    states = sample_states(fabric.tree, runtime, _problems(runtime), samples, rng)
    if not states:
        raise ValueError(
            f"no valid state found in scene {runtime.config.name!r} (every sample hit an obstacle or limit)"
        )
    n_traj = trajectories if trajectories is not None else max(2, samples // 5)
    reports = check_fabric(fabric.tree, states, loaded, trajectories=n_traj, rng=rng)
    return CheckReport(str(behavior), str(scene), problem.id, len(states), reports)


def check_table(report: CheckReport) -> Any:
    """A rich renderable: the per-term table and, under it, what failed where."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    t = Table(
        title=f"design check · {report.behavior} on {report.scene} (problem {report.problem}, {report.states} states)",
        title_justify="left",
    )
    for col in ("term", "layer", "type", "channel", "n"):
        t.add_column(col, justify="right" if col == "n" else "left")
    for p in PROPERTIES:
        t.add_column(p, justify="center")
    for rep in report.terms:
        cells = []
        for p in PROPERTIES:
            r = rep.results[p]
            mark = {"pass": "[green]✓[/]", "fail": "[bold red]✗[/]", "n/a": "[dim]–[/]"}[r.status]
            cells.append(mark if r.status == "n/a" else f"{mark} {r.worst:.0e}" + ("*" if r.notes else ""))
        t.add_row(rep.term, rep.layer, rep.type, rep.channel, str(rep.instances), *cells)
    lines = []
    for rep in report.terms:
        for p, r in rep.failures():
            lines.append(Text.from_markup(f"[bold red]FAIL[/] term [bold]{rep.term}[/] ({rep.type}): {p}: {r.detail}"))
            lines.append(Text(f"     worst relative error {r.worst:.3g}"))
        for p, r in rep.results.items():
            for note in dict.fromkeys(r.notes):
                lines.append(Text(f"note term {rep.term}: {p}: {note}", style="dim"))
    verdict = (
        "[green]all terms pass[/]" if report.ok else f"[bold red]{sum(not r.ok for r in report.terms)} term(s) fail[/]"
    )
    t.caption = f"✓ pass · ✗ fail · – not applicable; numbers are worst relative errors · {verdict}"
    return Group(t, *lines)
