"""Transform tree of task spaces and its four channels (paper Sec. VI, Fig. 2).

Forward pass: the state ``(q, q̇)`` flows from the root to the leaves through each edge's map
``x = φ(y)``, ``ẋ = J ẏ``. Backward pass: every node evaluates its terms and sums them with its
children's channels pulled back through the edge, ``(Jᵀ M J, Jᵀ (f + M J̇ẏ))``, separately for the
geometry, energy, forcing and execution-energy channels.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np

from fabricctl.fabric.spec import Spec


def plan_term(term: Term) -> str | None:
    """The plan form ``term``'s own class declares (``Term.plan_term``), else ``None``."""
    return vars(type(term)).get("plan_term")


PlanRole = Literal["offset", "limit", "point", "boxes", "shapes", "moving_shapes", "sphere_distance", "sphere_pairs"]


class TaskMap(ABC):
    """A differentiable map ``x = φ(y)`` from a parent space to a child space of dimension ``dim``.

    ``plan_role`` names the compiled block of the flat plan (``plan.py``) that evaluates the map's kind;
    ``None``: the plan evaluates its subtree with this code."""

    dim: int
    plan_role: ClassVar[PlanRole | None] = None

    @abstractmethod
    def __call__(self, y: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``x = φ(y)``, ``J = ∂φ/∂y`` and the curvature term ``J̇ẏ`` (of a time-varying map
        ``x = φ(y, t)``: ``ẍ − J ÿ = J̇ẏ + 2 ∂J/∂t ẏ + ∂²φ/∂t²``)."""

    def time_rate(self) -> np.ndarray | None:
        """``∂φ/∂t`` at the last call (a map of a moving world: ``ẋ = J ẏ + ∂φ/∂t``); ``None``: ``φ`` does not
        depend on time."""
        return None

    def gate_speeds(self) -> np.ndarray | None:
        """Per coordinate, at the last call, the speed ``v`` of what the coordinate measures (a sphere's speed
        relative to the obstacle; the root's ``‖q̇‖`` for a joint coordinate): HD1 in ``ẏ``, ``|ẋᵢ| ≤ vᵢ``, the
        reference of the smooth velocity gates (``terms.fabric_term.smooth_gate``); ``None``: no such speed."""
        return getattr(self, "_speeds", None)


@dataclass(frozen=True)
class Channels:
    """The four root channels of a forced geometric fabric; ``None`` means empty."""

    geometry: Spec | None = None
    energy: Spec | None = None
    forcing: Spec | None = None
    execution: Spec | None = None

    def __add__(self, other: Channels) -> Channels:
        return Channels(*(_add(a, b) for a, b in zip(self._parts(), other._parts(), strict=True)))

    def pull(self, J: np.ndarray, Jdqd: np.ndarray) -> Channels:
        return Channels(*(None if s is None else s.pull(J, Jdqd) for s in self._parts()))

    def filled(self, n: int) -> Channels:
        """All four channels, empty ones as zero specs of dimension ``n``."""
        return Channels(*(Spec.zero(n) if s is None else s for s in self._parts()))

    def _parts(self) -> tuple[Spec | None, ...]:
        return (self.geometry, self.energy, self.forcing, self.execution)


def _add(a: Spec | None, b: Spec | None) -> Spec | None:
    if a is None:
        return b
    if b is None:
        return a
    return a + b


class Term(ABC):
    """A fabric term on one space of the tree: contributes specs to the channels at ``(x, ẋ)``.

    ``plan_term`` names the form the flat plan's kernels evaluate it in, declared by the class itself (a subclass
    inherits none): ``"isotropic"`` (``Le = s g(x)‖ẋ‖²`` with a potential ``ψ₁``; on a 1-D space also a bank term),
    ``"bank"`` (a bank of 1-D terms, one per coordinate), ``"moving"`` (the moving-obstacle barrier on a
    ``moving_shapes`` map: its own compiled row, ``terms/moving_barrier.py``); ``None``: the plan runs
    :meth:`evaluate`."""

    name: str
    layer: str
    plan_term: ClassVar[Literal["isotropic", "bank", "moving"] | None] = None

    @abstractmethod
    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> Channels:
        """Channel contributions in the term's own space."""

    def energy_value(self, x: np.ndarray, xd: np.ndarray) -> float:
        """Finsler energy ``Le(x, ẋ)`` of the term (0 if it carries none)."""
        return 0.0

    def potential_value(self, x: np.ndarray) -> float:
        """Forcing potential ``ψ(x)`` whose gradient the term's force is (0 if unforced)."""
        return 0.0

    channel: str = "geometry"
    """The channel that carries the term's policy, for reports."""


@dataclass
class Node:
    """A task space: reached from its parent through ``map``; carries terms and children."""

    name: str
    dim: int
    map: TaskMap | None = None
    parent: Node | None = None
    children: list[Node] = field(default_factory=list)
    terms: list[Term] = field(default_factory=list)
    # state of the last forward pass
    x: np.ndarray | None = None
    xd: np.ndarray | None = None
    J: np.ndarray | None = None
    Jdyd: np.ndarray | None = None


class TransformTree:
    """A tree of task spaces rooted at the configuration space.

    ``prepare(q, q̇)`` runs once per forward pass before any map (e.g. one kinematics pass for all frames).
    """

    def __init__(self, dim: int, prepare: Callable[[np.ndarray, np.ndarray], None] | None = None):
        self.root = Node("root", dim)
        self.prepare = prepare
        self._nodes: dict[str, Node] = {"root": self.root}

    @property
    def dim(self) -> int:
        return self.root.dim

    def add_space(self, name: str, parent: str, task_map: TaskMap) -> Node:
        if name in self._nodes:
            raise ValueError(f"space {name!r} already exists")
        p = self._nodes[parent]
        node = Node(name, task_map.dim, task_map, p)
        p.children.append(node)
        self._nodes[name] = node
        return node

    def add_term(self, space: str, term: Term) -> None:
        self._nodes[space].terms.append(term)

    def node(self, name: str) -> Node:
        return self._nodes[name]

    def has_space(self, name: str) -> bool:
        return name in self._nodes

    def nodes(self) -> list[Node]:
        return list(self._nodes.values())

    def forward(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Populate every node with its state, from the root to the leaves."""
        if self.prepare is not None:
            self.prepare(q, qd)
        self.root.x, self.root.xd = q, qd
        stack = list(self.root.children)
        while stack:
            node = stack.pop()
            p = node.parent
            x, J, Jdyd = node.map(p.x, p.xd)
            node.x, node.J, node.Jdyd = x, J, Jdyd
            rate = node.map.time_rate()
            node.xd = J @ p.xd if rate is None else J @ p.xd + rate
            stack.extend(node.children)

    def backward(self) -> Channels:
        """Evaluate every term and pull the four channels back to the root (after ``forward``)."""
        return self._collect(self.root).filled(self.dim)

    def _collect(self, node: Node) -> Channels:
        total = Channels()
        for term in node.terms:
            total = total + term.evaluate(node.x, node.xd)
        for child in node.children:
            total = total + self._collect(child).pull(child.J, child.Jdyd)
        return total

    def evaluate(self, q: np.ndarray, qd: np.ndarray) -> Channels:
        self.forward(q, qd)
        return self.backward()

    def lyapunov(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Total energy ``H_e + ψ = Σ Le(x, ẋ) + ψ(x)`` over all terms (``H_e = Le`` for HD2 energies)."""
        self.forward(q, qd)
        return sum(t.energy_value(n.x, n.xd) + t.potential_value(n.x) for n in self._nodes.values() for t in n.terms)
