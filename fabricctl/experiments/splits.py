"""Problem sets from a scene's ``splits:``: cubby pairs or listed problems, each optionally under base offsets.

A split resolves to an ordered list of :class:`SplitProblem` — plain, picklable descriptions that a worker turns
into a :class:`~fabricctl.config.scene.ProblemConfig` on a runtime built for the problem's base pose. Ids are
unique within a split and stable (they depend only on the problem, never on its position in the split):

- ``front_top_left->right_low`` — a cubby pair with the scene's base pose,
- ``front_top_left->right_low@dx=-0.1,dy=0.1,dth=0.5236`` — the same pair with the base moved by
  ``(Δx, Δy, Δθ)`` (values rounded to 4 decimals in the id, never in the run),
- ``p03`` / ``p03@dx=…`` — a problem listed in the scene,
- ``v017:left_high->front_top_left@dx=…`` — a cubby pair on variant 17 of a ``family`` split (a stress family: cubby
  scenes drawn around the scene's own from ranges, with a seed).

A scene with no split named ``default`` has an implicit one: its ``cubbies.default`` pairs or its listed problems.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from fabricctl.config.errors import ConfigError, unknown_name_hint
from fabricctl.config.scene import FamilyConfig, OffsetGridConfig, PointSystemConfig, SceneConfig, SplitConfig
from fabricctl.config.source import Source
from fabricctl.maps.cubbies import CubbySet

Offset = tuple[float, float, float]
ZERO: Offset = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SplitProblem:
    """One problem of a split: a cubby pair (``start_cubby → goal_cubby``) or a scene problem (``problem``),
    run with the robot base moved by ``base_offset`` — on the scene's own cubbies, or on ``world`` (a family
    variant's ``cubbies`` block, as JSON)."""

    id: str
    base_offset: Offset = ZERO
    start_cubby: str | None = None
    goal_cubby: str | None = None
    problem: str | None = None
    world: str | None = None
    start: tuple[float, ...] | None = None
    """A family's start band: ``(clearance, joint, gap, seed)`` for :meth:`SceneRuntime.banded_start` (``nan``
    clearance, joint ``-1``: not drawn)."""
    dynamic: str | None = None
    """A family's moving world: its ``dynamic`` block and the problem's seed, as JSON (``experiments/dynamic.py``)."""

    def as_dict(self) -> dict:
        d = asdict(self)
        d["base_offset"] = list(self.base_offset)
        if d["dynamic"] is None:
            del d["dynamic"]
        if d["start"] is None:
            del d["start"]
        else:
            d["start"] = list(self.start)
        return d


def _num(v: float) -> str:
    r = round(float(v), 4)
    return f"{0.0 if r == 0 else r:g}"


_ROW_NAMES = {1: ["mid"], 2: ["top", "bottom"], 3: ["top", "middle", "bottom"]}


def _start_band(f: FamilyConfig, rng: np.random.Generator) -> tuple[float, ...] | None:
    """A problem's start draw ``(clearance, joint, gap, seed)`` (``SplitProblem.start``), or ``None``."""
    if f.start_band is None and f.joint_gap is None:
        return None
    clearance = float(rng.uniform(*f.start_band)) if f.start_band is not None else math.nan
    joint, gap = -1, 0.0
    if f.joint_gap is not None and rng.random() < f.joint_probability:
        joint, gap = int(rng.integers(7)), float(rng.uniform(*f.joint_gap))
    return (clearance, float(joint), gap, float(rng.integers(2**31)))


def problem_id(base: str, offset: Offset) -> str:
    """``base`` for a zero offset, else ``base@dx=…,dy=…,dth=…``."""
    if not any(offset):
        return base
    dx, dy, dth = offset
    return f"{base}@dx={_num(dx)},dy={_num(dy)},dth={_num(dth)}"


def split_names(scene: SceneConfig) -> list[str]:
    names = list(scene.splits)
    return names if "default" in names else [*names, "default"]


def _implicit_default(scene: SceneConfig) -> SplitConfig:
    if scene.problems or scene.cubbies is None:
        return SplitConfig(problems="all")
    return SplitConfig(pairs=[tuple(p) for p in scene.cubbies.default])


class _Resolver:
    def __init__(self, scene: SceneConfig, cubby_names: Sequence[str], src: Source | None, path: str):
        self.scene, self.cubbies, self.src, self.path = scene, list(cubby_names), src, path

    def error(self, keypath: tuple, message: str, hint: str | None = None) -> ConfigError:
        if self.src is not None:
            return ConfigError.at(self.src, keypath, message, hint)
        return ConfigError.simple(self.path, message, hint, keypath=".".join(str(k) for k in keypath))

    def split(self, name: str) -> SplitConfig:
        if name in self.scene.splits:
            return self.scene.splits[name]
        if name == "default":
            return _implicit_default(self.scene)
        raise ValueError(
            f"{self.path}: no split named {name!r}; " + unknown_name_hint(name, split_names(self.scene), what="splits")
        )

    def bases(self, name: str, chain: tuple[str, ...] = ()) -> list[SplitProblem]:
        """The split's problems before base offsets (ids without ``@``)."""
        if name in chain:
            raise self.error(("splits", name), f"splits refer to each other in a circle: {' -> '.join([*chain, name])}")
        sc = self.split(name)
        kp = ("splits", name)
        if sc.pairs is not None:
            if self.scene.cubbies is None:
                raise self.error((*kp, "pairs"), "`pairs` needs a cubby scene", "list problem ids with `problems:`")
            if isinstance(sc.pairs, str):
                if sc.pairs == "all":
                    return [self.pair(a, b) for a in self.cubbies for b in self.cubbies if a != b]
                if sc.pairs not in split_names(self.scene):
                    raise self.error(
                        (*kp, "pairs"),
                        f"`pairs` is `all` or a split's name, not {sc.pairs!r}",
                        unknown_name_hint(sc.pairs, [n for n in split_names(self.scene) if n != name], what="splits"),
                    )
                out = self.bases(sc.pairs, (*chain, name))
                if any(p.start_cubby is None for p in out):
                    raise self.error((*kp, "pairs"), f"split {sc.pairs!r} lists problems, not cubby pairs")
                return out
            out = []
            for i, (a, b) in enumerate(sc.pairs):
                for j, c in enumerate((a, b)):
                    if c not in self.cubbies:
                        raise self.error(
                            (*kp, "pairs", i, j),
                            f"unknown cubby {c!r}",
                            unknown_name_hint(c, self.cubbies, what="cubbies"),
                        )
                if a == b:
                    raise self.error((*kp, "pairs", i), f"a pair needs two different cubbies, got {a!r} twice")
                out.append(self.pair(a, b))
            return out
        ids = [p.id for p in self.scene.problems]
        if isinstance(sc.problems, str):
            if sc.problems == "all":
                if not ids:
                    raise self.error((*kp, "problems"), "the scene lists no problems", "cubby scenes use `pairs:`")
                return [SplitProblem(id=i, problem=i) for i in ids]
            if sc.problems not in split_names(self.scene):
                raise self.error(
                    (*kp, "problems"),
                    f"`problems` is `all`, a split's name or a list of problem ids, not {sc.problems!r}",
                    unknown_name_hint(sc.problems, [n for n in split_names(self.scene) if n != name], what="splits"),
                )
            return self.bases(sc.problems, (*chain, name))
        out = []
        for i, pid in enumerate(sc.problems):
            if pid not in ids:
                raise self.error(
                    (*kp, "problems", i), f"unknown problem {pid!r}", unknown_name_hint(pid, ids, what="problems")
                )
            out.append(SplitProblem(id=pid, problem=pid))
        return out

    @staticmethod
    def pair(a: str, b: str) -> SplitProblem:
        return SplitProblem(id=f"{a}->{b}", start_cubby=a, goal_cubby=b)

    def offsets(self, name: str) -> list[Offset]:
        sc = self.split(name)
        if sc.base_offsets is None:
            return [tuple(map(float, sc.base_offset)) if sc.base_offset is not None else ZERO]
        if isinstance(sc.base_offsets, OffsetGridConfig):
            g = sc.base_offsets
            return [(float(x), float(y), float(t)) for x, y, t in itertools.product(g.dx, g.dy, g.dtheta)]
        return [tuple(map(float, o)) for o in sc.base_offsets]

    def family(self, name: str, f: FamilyConfig) -> list[SplitProblem]:
        """``f.variants`` scenes, each with every shelf moved by ``distance`` along its opening's normal and by
        ``height`` up, cubbies of ``size``, the optional sets each kept with ``keep_probability``, a base offset
        ``(dx, dy, dtheta)``, and ``f.pairs`` distinct cubby pairs (or the pairs of split ``f.pairs`` whose cubbies
        the variant has); variant ``v`` drawn from a generator seeded
        ``(f.seed, v)``, so the first variants of a family are those of a larger one with the same seed."""
        base = self.scene.cubbies
        if base is None:
            raise self.error(("splits", name, "family"), "a `family` needs a cubby scene")
        unknown = [n for n in f.optional_sets if n not in {sc.name for sc in base.sets}]
        if unknown:
            raise self.error(("splits", name, "family", "optional_sets"), f"unknown cubby sets {unknown}")
        fixed = None
        if isinstance(f.pairs, str) and f.pairs != "all":
            if f.pairs not in split_names(self.scene) or f.pairs == name:
                raise self.error(
                    ("splits", name, "family", "pairs"),
                    f"`pairs` is a number of pairs or another split's name, not {f.pairs!r}",
                    unknown_name_hint(f.pairs, [n for n in split_names(self.scene) if n != name], what="splits"),
                )
            fixed = [(p.start_cubby, p.goal_cubby) for p in self.bases(f.pairs, (name,)) if p.start_cubby]
            if not fixed:
                raise self.error(("splits", name, "family", "pairs"), f"split {f.pairs!r} has no cubby pairs")
        elif isinstance(f.pairs, int) and not 1 <= f.pairs <= 1000:
            raise self.error(("splits", name, "family", "pairs"), f"`pairs` must be 1 to 1000, not {f.pairs}")
        out = []
        for v in range(f.variants):
            rng = np.random.default_rng([f.seed, v])  # variant v is the same whatever the split's size
            size, dist, up = (float(rng.uniform(*r)) for r in (f.size, f.distance, f.height))
            kept = {n: bool(rng.random() < f.keep_probability) for n in f.optional_sets}
            offset = tuple(float(rng.uniform(*r)) for r in (f.dx, f.dy, f.dtheta))
            first: dict = {}
            if f.layouts:  # drawn after the draws above, so a family without layouts keeps its variants
                rows, cols = f.layouts[int(rng.integers(len(f.layouts)))]
                first = {"rows": rows, "cols": cols, "row_names": _ROW_NAMES[rows]}
            if f.posts_probability > 0.0:
                first["posts"] = bool(rng.random() < f.posts_probability)
            sets = []
            for i, sc in enumerate(base.sets):
                if kept.get(sc.name, True):
                    n = (math.cos(sc.yaw), math.sin(sc.yaw))
                    o = sc.opening
                    moved = {"opening": [o[0] - dist * n[0], o[1] - dist * n[1], o[2] + up]}
                    sets.append(sc.model_copy(update={**moved, **(first if i == 0 else {})}))
            names = [
                c.name
                for sc in sets
                for c in CubbySet(sc.name, sc.rows, sc.cols, np.array(sc.opening), sc.yaw, tuple(sc.row_names),
                                  size, base.wall, base.target_depth, sc.posts).cubbies()
            ]
            pairs = [(a, b) for a in names for b in names if a != b]
            update = {"size": size, "sets": sets, "default": [pairs[0]], "consistency_targets": []}
            if f.start_clearance is not None:
                update["start_clearance"] = f.start_clearance
            world = base.model_copy(update=update).model_dump_json()
            if fixed is not None:
                chosen = [(a, b) for a, b in fixed if a in names and b in names]
            elif f.pairs == "all":
                chosen = pairs
            else:
                chosen = [pairs[int(i)] for i in rng.choice(len(pairs), size=min(f.pairs, len(pairs)), replace=False)]
            for i, (a, b) in enumerate(chosen):
                start = _start_band(f, np.random.default_rng([f.seed, v, 1 + i]))
                pid = problem_id(f"v{v:03d}:{a}->{b}", offset)
                dynamic = None
                if f.dynamic is not None:  # a seed of its own: a family with dynamics keeps its shelves and starts
                    seed = int(np.random.default_rng([f.seed, v, 1 + i, 7]).integers(2**31))
                    dynamic = json.dumps({"config": f.dynamic.model_dump(), "seed": seed})
                out.append(SplitProblem(pid, offset, a, b, world=world, start=start, dynamic=dynamic))
        return out

    def resolve(self, name: str) -> list[SplitProblem]:
        sc = self.split(name)
        if sc.family is not None:
            if isinstance(self.scene.system, PointSystemConfig):
                raise self.error(("splits", name, "family"), "a `family` needs a robot among cubbies")
            return self.family(name, sc.family)
        bases = self.bases(name)
        offsets = self.offsets(name)
        kp = ("splits", name)
        if isinstance(self.scene.system, PointSystemConfig) and any(any(o) for o in offsets):
            raise self.error(kp, "base offsets need a robot system; this scene's system is a point")
        out, seen = [], {}
        for base in bases:
            for o in offsets:
                p = SplitProblem(problem_id(base.id, o), o, base.start_cubby, base.goal_cubby, base.problem)
                if p.id in seen:
                    raise self.error(
                        kp,
                        f"problem {p.id!r} appears twice"
                        + ("" if seen[p.id] == p else " (offsets that differ below 1e-4 give the same id)"),
                        "list each pair and each base offset once",
                    )
                seen[p.id] = p
                out.append(p)
        if not out:
            raise self.error(kp, "the split has no problems")
        return out


def resolve_split(
    scene: SceneConfig,
    name: str,
    cubby_names: Sequence[str] = (),
    src: Source | None = None,
    path: str = "<scene>",
) -> list[SplitProblem]:
    """The problems of split ``name``, in order (pairs in the order listed — ``all``: start-major in the scene's
    cubby order — each repeated for every base offset). ``cubby_names``: the scene's cubbies, in order (from
    :class:`~fabricctl.experiments.scene_runtime.SceneRuntime`). Errors name the scene file and line if ``src``
    is given."""
    return _Resolver(scene, cubby_names, src, path).resolve(name)
