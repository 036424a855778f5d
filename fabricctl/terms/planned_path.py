"""Planner-guided way-points (issue 24): a collision-free joint path from the start to a goal configuration
(``fabricctl/planner.py``), followed as a moving attractor in the configuration space.

When a reference starts from ``q₀`` (``Fabric.begin``) the term solves IK for the goal (the objective's frame at
the goal position, and its orientation for a pose goal) from ``seeds`` seeds and plans a path to the nearest
solution whose collision spheres clear every static obstacle and each other by ``clearance`` (else the clearest;
``planner.plan_path``), the joints ``joint_margin`` from their limits. Then ``x = w (q − c(q))``: ``c`` the path
point ``lookahead`` (rad of joint-space arc length) past the point of the path nearest ``q``, ``w`` fading from 1 to 0
over the path's last ``release``, with metric ``λ I`` and the potential of Eq. 15 on ``x`` as a forcing term
(``π = −∇ψ₁``). ``c`` and ``w`` are not differentiated (``J = w I``): the term is a forcing policy of bounded
force (``‖∇ψ₁‖ ≤ k``), not a potential's gradient, so the fabric keeps the guarantees of a forced fabric with a
bounded force (no divergence, barriers intact), not convergence to the path; once ``w = 0`` it is gone and the
objective's potential alone decides the approach. Without a plan (no IK solution or no path within the node
budget), before a start and after a goal update until the next start ``x ≡ 0``: the fabric runs as without the
layer. Moving obstacles are planned around where they are at the start (the fabric's barriers react to their
motion)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from fabricctl.fabric.tree import TaskMap
from fabricctl.geometry import rotation_angle_deg
from fabricctl.maps.shapes import SpheresToShapes
from fabricctl.planner import Plan, plan_path
from fabricctl.robots.ik import solve_ik
from fabricctl.terms.base import Params, Placement, TermType, register
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import Constant, SmoothNorm

SOFTNESS = 0.02
"""``ε`` (rad) of the carrot's soft nearest segment (:meth:`PathCarrot.carrot`), chosen a priori (a fifteenth of
the 0.3 rad lookahead); a segment whose ``dᵢ²`` exceeds the nearest's by ``4ε²`` carries ``< e⁻⁴`` of its weight."""


class PlannedPathParams(Params):
    lambda_p: float = Field(5.0, gt=0, le=1000, description="metric gain λ of the path attractor (5 and k 60: "
                            "chosen on the public worlds' tuning part, layer_planner.yaml)")
    k: float = Field(60.0, gt=0, le=10000, description="gradient strength of ψ₁ (Eq. 15)")
    alpha_psi: float = Field(10.0, gt=0, le=1000, description="transition rate of ∇ψ₁ (Eq. 15)")
    lookahead: float = Field(0.3, gt=0, le=10, description="how far ahead on the path the attractor is (rad)")
    release: float = Field(
        0.3, ge=0, le=10, description="arc length (rad) before the path's end over which the attractor fades out, "
        "leaving the approach to the objective (0: held to the goal configuration)"
    )
    clearance: float = Field(
        0.03, ge=0, le=1, description="clearance (m) of every collision sphere a valid configuration keeps (less "
        "where the start or the clearest goal configuration has less)"
    )
    joint_margin: float = Field(0.05, ge=0, le=1, description="distance a valid configuration keeps from the limits")
    seeds: int = Field(64, ge=1, le=1000, description="IK seeds for the goal configurations")
    max_nodes: int = Field(4000, ge=10, le=100000, description="RRT-Connect's node budget")
    seed: int = Field(0, ge=0, description="the planner's random seed (its plans are reproducible)")


@dataclass
class PathCarrot(TaskMap):
    """``x = w (q − c(q))``, ``J = w I``, ``J̇q̇ = 0`` (``c`` and ``w`` not differentiated); ``c`` the point of the
    planned path ``lookahead`` past the point of the path nearest ``q`` (on its segments: continuous in ``q``),
    ``w`` fading from 1 to 0 over the path's last ``release`` (``x = 0`` while there is no path)."""

    dim: int
    lookahead: float
    release: float = 0.0
    result: Plan | None = None
    _arc: np.ndarray | None = field(default=None, init=False, repr=False)

    def follow(self, result: Plan | None) -> None:
        """Follow ``result``'s path (``None``: none)."""
        self.result = result
        path = None if result is None else result.path
        self._arc = None if path is None else np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0),
                                                                                             axis=1))])  # fmt: skip

    def carrot(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        """``c(q)`` and ``w = min(1, (S − s)/release)²`` at the progress ``s(q) = Σᵢ ωᵢ sᵢ / Σᵢ ωᵢ``: ``sᵢ`` the arc
        length (of ``S``) of ``q`` projected on segment ``i`` (clipped to it) at the distance ``dᵢ``, weighted by
        ``ωᵢ = exp(−(dᵢ² − min d²)/ε²)`` (:data:`SOFTNESS`), so ``c`` and ``w`` move continuously with ``q``: the
        nearest vertex jumped by a segment's length, the nearest segment where ``q`` crosses the inside of a bend;
        ``(q, 0)`` without a path."""
        if self._arc is None:
            return q, 0.0
        path, arc = self.result.path, self._arc
        if len(path) == 1:
            return path[0], 0.0
        seg = np.diff(path, axis=0)
        length2 = np.einsum("ij,ij->i", seg, seg)
        t = np.clip(np.einsum("ij,ij->i", q - path[:-1], seg) / np.maximum(length2, 1e-300), 0.0, 1.0)
        d = path[:-1] + t[:, None] * seg - q
        d2 = np.einsum("ij,ij->i", d, d)
        soft = np.exp(-(d2 - d2.min()) / SOFTNESS**2)  # a soft nearest segment: continuous across the medial axis
        progress = float(soft @ (arc[:-1] + t * np.diff(arc)) / soft.sum())
        w = min(1.0, (arc[-1] - progress) / self.release) ** 2 if self.release > 0 else 1.0
        s = min(progress + self.lookahead, arc[-1])
        j = min(max(int(np.searchsorted(arc, s)), 1), len(arc) - 1)
        f = (s - arc[j - 1]) / max(arc[j] - arc[j - 1], 1e-12)
        return path[j - 1] + f * (path[j] - path[j - 1]), w

    def __call__(self, y, yd):
        c, w = self.carrot(y)
        return w * (y - c), w * np.eye(self.dim), np.zeros(self.dim)


@register
class PlannedPath(TermType):
    name = "planned_path"
    Params = PlannedPathParams
    role = "forcing"

    def place(self, p, ctx, term, layer, role, form):
        robot = ctx.system.robot
        clearance = _clearance(ctx, robot)  # its own pin.Data: planning never moves the fabric's kinematics
        lower, upper = (np.asarray(v, dtype=float) for v in ctx.joint_limits())
        lo, hi = lower + p.joint_margin, upper - p.joint_margin

        carrot = PathCarrot(ctx.nq, p.lookahead, p.release)

        def plan(q0: np.ndarray) -> str:
            t0 = time.perf_counter()
            goals = _goal_configurations(robot, ctx, q0, p.seeds, p.seed)
            result = plan_path(clearance, q0, goals, lo, hi, p.clearance, seed=p.seed, max_nodes=p.max_nodes)
            carrot.follow(result)
            took = time.perf_counter() - t0
            if result.path is None:
                return f"{term}: no planned path ({result.note}; {took:.2f} s)"
            return (f"{term}: planned a path of {len(result.path)} points in {took:.2f} s ({len(goals)} IK solutions, "
                    f"{result.checks} clearance checks)")  # fmt: skip

        ctx.on_start(plan)
        ctx.on_goal(lambda goal, R: carrot.follow(None), carrot)  # a moved goal: no path until the next start
        space = ctx.add_space(f"path/{term}", "root", carrot)
        t = FabricTerm(term, layer, Constant(p.lambda_p), SmoothNorm(p.k, p.alpha_psi), role, form)
        return [Placement(space, t)]


def _clearance(ctx, robot) -> Callable[[np.ndarray], float]:
    """``q ↦`` the smallest gap (m) between a collision sphere and a static obstacle or between the spheres of a
    self-collision pair: sphere centres from one Pinocchio placement pass (no Jacobians), boxes in closed form,
    other solids by ``SpheresToShapes.pairs`` (compiled primitives, coal for meshes)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    spheres = list(ctx.collision_spheres(fixed=True))
    moving = {c.name for c in ctx.collision_spheres()}
    ids = [robot.frame_id(c.name) for c in spheres]
    radii = np.array([c.radius for c in spheres])
    world = np.array([c.name in moving for c in spheres])
    boxes = list(ctx.boxes())
    if boxes:
        centers = np.array([b.center for b in boxes])
        rotations = np.array([b.rotation() for b in boxes])
        half = np.array([0.5 * b.size for b in boxes])
    solids = SpheresToShapes(robot.kinematics(), [c.name for c in spheres if c.name in moving], radii[world],
                             list(ctx.solids())) if ctx.solids() else None  # fmt: skip
    index = {c.name: i for i, c in enumerate(spheres)}
    pairs = np.array([(index[a], index[b]) for a, b in ctx.self_collision_pairs()], dtype=np.int64).reshape(-1, 2)

    def clearance(q: np.ndarray) -> float:
        pin.framesForwardKinematics(model, data, q)
        P = np.array([data.oMf[i].translation for i in ids])
        gap = np.inf
        Pw, rw = P[world], radii[world]
        if boxes:
            u = np.einsum("kbi,bij->kbj", Pw[:, None, :] - centers[None], rotations)
            d = np.linalg.norm(u - np.clip(u, -half[None], half[None]), axis=2)
            gap = min(gap, float((d - rw[:, None]).min()))
        if solids is not None:
            zero = np.zeros_like(Pw)
            gap = min(gap, float(solids.pairs(Pw, zero, zero)[0].min()))
        if len(pairs):
            d = np.linalg.norm(P[pairs[:, 0]] - P[pairs[:, 1]], axis=1)
            gap = min(gap, float((d - radii[pairs[:, 0]] - radii[pairs[:, 1]]).min()))
        return gap

    return clearance


def _goal_configurations(robot, ctx, q0: np.ndarray, seeds: int, seed: int) -> list[np.ndarray]:
    """IK solutions for the objective's goal (position, and orientation for a pose goal) within the joint limits,
    from ``q0``, the robot's default configuration and random seeds; those within 1 cm (and 5° of a pose goal):
    near enough, the objective's own attraction finishing the approach once the path attractor has faded."""
    frame = ctx.goal_frame() or "tcp"
    rotation = ctx.goal_rotation()
    target = np.asarray(ctx.goal(), dtype=float)
    rng = np.random.default_rng(seed)
    lower, upper = robot.lower, robot.upper
    starts = [q0, np.asarray(robot.description.default_configuration, dtype=float)]
    starts += [rng.uniform(lower, upper) for _ in range(max(0, seeds - 2))]
    kin = robot.kinematics()
    out = []
    for s in starts:
        q, err = solve_ik(robot, frame, target, None, s, margin=0.0, rotation=rotation, axis_weight=1.0)
        if err > 0.01:
            continue
        if rotation is not None:
            kin.update(q, np.zeros_like(q))
            if rotation_angle_deg(np.asarray(rotation), kin.placement(frame).rotation) > 5.0:
                continue
        out.append(q)
    return out
