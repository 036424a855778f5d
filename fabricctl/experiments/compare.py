"""Behaviours side by side (``fabricctl compare``): each behaviour, optionally on several layer subsets, at each
desired speed; success, speed statistics over the cruise phase and path consistency across the speeds."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabricctl.config.load import load_behavior
from fabricctl.experiments.runs import (
    SpeedRuns,
    consistency,
    damping_radius,
    min_clearance,
    run_speeds,
    speed_profile,
)
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.sim.runner import RunResult


def speed_stats(results: Sequence[RunResult], v_d: float | None, brake: float) -> dict:
    """Speed over the cruise phase — from 1 s after the start until the point is within ``brake`` of its final
    position (the damping region) — averaged over problems, and the mean time to first reach 90 % of ``v_d``."""
    stds, means, rise = [], [], []
    for r in results:
        t, v = speed_profile(r)
        d = np.linalg.norm(r.trajectory["point"] - r.trajectory["point"][-1], axis=1)
        cruise = (t >= 1.0) & (d > brake)
        if cruise.sum() > 10:
            stds.append(float(np.std(v[cruise])))
            means.append(float(np.mean(v[cruise])))
        if v_d is not None:
            hit = np.flatnonzero(v >= 0.9 * v_d)
            if hit.size:
                rise.append(float(t[hit[0]]))
    out = {
        "cruise_mean": float(np.mean(means)) if means else None,
        "cruise_std": float(np.mean(stds)) if stds else None,
    }
    if v_d is not None:
        out["rise_time_90"] = float(np.mean(rise)) if rise else None
        out["cruise_within_10pct"] = bool(abs(np.mean(means) - v_d) <= 0.1 * v_d) if means else None
    return out


@dataclass
class CompareEntry:
    """One behaviour (on one layer subset) at each of its execution settings."""

    behavior: Path
    name: str
    runs: list[SpeedRuns]

    def document(self, brake: float) -> dict:
        doc = {"behavior": str(self.behavior), "name": self.name, "runs": []}
        for sr in self.runs:
            doc["runs"].append({
                "v_d": sr.speed,
                "execution": sr.label,
                "success_rate": sum(r.success for r in sr.results) / len(sr.results),
                "n": len(sr.results),
                "failures": {r.id: r.reason for r in sr.results if not r.success},
                "min_clearance": min_clearance(sr.results),
                "speed": speed_stats(sr.results, sr.speed, brake),
            })
        if len(self.runs) > 1:
            table, _ = consistency(self.runs)
            doc["consistency"] = {
                "executions": [sr.label for sr in self.runs],
                "table": table.tolist(),
                "mean_offdiagonal": float(table[~np.eye(len(table), dtype=bool)].mean()),
            }
        return doc


@dataclass
class Comparison:
    scene: str
    brake: float
    """The cruise phase ends this far from the final position (the same for every behaviour)."""
    entries: list[CompareEntry]

    def document(self) -> dict:
        return {
            "scene": self.scene,
            "cruise_until_distance": self.brake,
            "behaviors": [e.document(self.brake) for e in self.entries],
        }


def run_comparison(
    runtime: SceneRuntime,
    scene: Path,
    behaviors: Sequence[Path],
    speeds: Sequence[float] | None,
    sets: Sequence[str],
    problem_ids: Sequence[str] | None,
    layer_sets: Sequence[Sequence[int] | None] = (None,),
    on_result: Callable[[RunResult], None] | None = None,
) -> Comparison:
    """Run every behaviour × layer subset × speed on the problems (in that order)."""
    laws = [load_behavior(b, sets).config.execution for b in behaviors]
    brake = max((d for d in map(damping_radius, laws) if d is not None), default=0.5)
    entries = []
    for bpath in behaviors:
        for keep in layer_sets:
            name, runs = run_speeds(runtime, bpath, speeds, sets, problem_ids, on_result, layers=keep)
            if keep is not None:
                name = f"{name} · layers {','.join(map(str, keep))}"
            entries.append(CompareEntry(bpath, name, runs))
    return Comparison(str(scene), brake, entries)
