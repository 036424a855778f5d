"""Joint-space paths for the planner-guided layer (``terms/planned_path.py``, issue 24): goal configurations by IK,
a collision-free path to the nearest of them by RRT-Connect (Kuffner & LaValle 2000), shortened and densified.

A configuration is *valid* where it lies within the joint bounds and the caller's ``clearance(q)`` (the smallest
sphere–obstacle or self-pair gap: ``terms/planned_path._clearance``) reaches the plan's level; a straight segment is
valid where its points ``step`` apart are. RRT-Connect grows a tree from each end, each extension by at most
``step_max`` towards a random configuration (uniform within the limits), the other tree connecting greedily towards
the new node; the path found is shortened by random shortcuts and resampled every ``step`` rad (joint-space
Euclidean arc length).

Written here rather than taken from OMPL (whose wheels install): OMPL's random generator is process-global, so a
plan would depend on the problems a sweep worker planned before it; here every plan draws from its own seed and
``fabricctl run`` and ``fabricctl sweep`` plan the same path."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

Validity = Callable[[np.ndarray], bool]


@dataclass
class Plan:
    """A planned path ``(k, n)`` (``None`` if none was found), the goal configuration, and what it cost."""

    path: np.ndarray | None
    goal: np.ndarray | None
    seconds: float
    checks: int
    note: str = ""


@dataclass
class RRTConnect:
    """RRT-Connect between two configurations within ``[lower, upper]`` (module docstring)."""

    valid: Validity
    lower: np.ndarray
    upper: np.ndarray
    step: float = 0.02
    step_max: float = 0.3
    max_nodes: int = 4000
    shortcuts: int = 100
    seed: int = 0
    checks: int = field(default=0, init=False)

    def check(self, q: np.ndarray) -> bool:
        self.checks += 1
        return bool(self.valid(q))

    def between(self, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
        """The points of the straight segment ``a → b`` at most ``step`` apart, ``b`` included, ``a`` not."""
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / self.step)))
        return [a + (b - a) * (i / n) for i in range(1, n + 1)]

    def segment(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the straight segment ``a → b`` is valid (its end ``b`` included, ``a`` assumed)."""
        return all(self.check(q) for q in self.between(a, b))

    def solve(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """A valid path ``start → goal`` (rows), or ``None`` within ``max_nodes`` nodes."""
        rng = np.random.default_rng(self.seed)
        if self.segment(start, goal):
            return self.densify(np.array([start, goal]))
        trees = [([start], [-1]), ([goal], [-1])]
        for it in range(self.max_nodes):
            grow, other = trees[it % 2], trees[(it + 1) % 2]
            target = rng.uniform(self.lower, self.upper)
            new = self._extend(grow, target)
            if new is None:
                continue
            reached = self._connect(other, grow[0][new])
            if reached is not None:
                a, b = self._branch(grow, new), self._branch(other, reached)
                path = a[::-1] + b[1:] if it % 2 == 0 else b[::-1] + a[1:]  # the meeting node once
                return self.densify(self.shorten(np.array(path), rng))
        return None

    def _nearest(self, tree, q) -> int:
        nodes = np.asarray(tree[0])
        return int(np.argmin(np.einsum("ij,ij->i", nodes - q, nodes - q)))

    def _extend(self, tree, target) -> int | None:
        """Add the node ``step_max`` from the nearest towards ``target`` if the segment is valid; its index."""
        i = self._nearest(tree, target)
        q = tree[0][i]
        d = target - q
        dist = float(np.linalg.norm(d))
        new = target if dist <= self.step_max else q + d * (self.step_max / dist)
        if not self.segment(q, new):
            return None
        tree[0].append(new)
        tree[1].append(i)
        return len(tree[0]) - 1

    def _connect(self, tree, target) -> int | None:
        """Extend ``tree`` towards ``target`` until it reaches it (its node index) or a segment is invalid."""
        while True:
            i = self._extend(tree, target)
            if i is None:
                return None
            if np.array_equal(tree[0][i], target):
                return i

    @staticmethod
    def _branch(tree, i) -> list[np.ndarray]:
        out = []
        while i >= 0:
            out.append(tree[0][i])
            i = tree[1][i]
        return out

    def shorten(self, path: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``shortcuts`` random shortcuts: two points on the path joined straight where that segment is valid."""
        for _ in range(self.shortcuts):
            if len(path) < 3:
                break
            i, j = sorted(rng.choice(len(path), 2, replace=False))
            if j - i > 1 and self.segment(path[i], path[j]):
                path = np.concatenate([path[: i + 1], path[j:]])
        return path

    def densify(self, path: np.ndarray) -> np.ndarray:
        """The path resampled so that consecutive rows are at most ``step`` apart."""
        out = [path[0]]
        for a, b in zip(path[:-1], path[1:], strict=True):
            out.extend(self.between(a, b))
        return np.array(out)


def plan_path(clearance: Callable[[np.ndarray], float], start: np.ndarray, goals: list[np.ndarray],
              lower: np.ndarray, upper: np.ndarray, required: float, *, seed: int = 0, **options) -> Plan:  # fmt: skip
    """A path from ``start`` to the goal configuration nearest it among those clear by ``required`` (else the
    clearest), valid where ``clearance(q) ≥ min(required, the start's, that goal's)`` and ``q`` is within
    ``[lower, upper]`` widened to the start and that goal (a start inside an obstacle margin or at a joint limit, as
    public benchmark starts are, leaves as clear as it is; a goal may be as near its limits as IK put it)."""
    t0 = time.perf_counter()
    if not goals:
        return Plan(None, None, time.perf_counter() - t0, 0, "no IK solution reaches the goal")
    scores = np.array([clearance(g) for g in goals])
    clear = [i for i in range(len(goals)) if scores[i] >= required]
    if clear:  # the nearest of the goal configurations clear by `required`, else the clearest
        best = min(clear, key=lambda i: float(np.linalg.norm(goals[i] - start)))
    else:
        best = int(np.argmax(scores))
    goal = goals[best]
    lo, hi = np.minimum(np.minimum(lower, start), goal), np.maximum(np.maximum(upper, start), goal)
    level = min(required, clearance(start), float(scores[best]))
    planner = RRTConnect(lambda q: clearance(q) >= level, lo, hi, seed=seed, **options)
    path = planner.solve(start, goal)
    note = "" if path is not None else "no path within the node budget"
    return Plan(path, goal, time.perf_counter() - t0, planner.checks + len(goals) + 1, note)
