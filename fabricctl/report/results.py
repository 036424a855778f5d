"""The run JSON contract and result files.

``{"scene", "behavior", "problems": [{"id", "success", "reason", "final_error", "duration_s", "path_length", ...}],
"success_rate", "n"}``
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fabricctl.sim.runner import RunResult


def run_document(scene: str, behavior: str, results: list[RunResult], **extra) -> dict:
    n = len(results)
    ok = sum(r.success for r in results)
    return {
        "scene": scene,
        "behavior": behavior,
        "problems": [r.summary() for r in results],
        "success_rate": ok / n if n else 0.0,
        "n": n,
        **extra,
    }


def write_run(out: Path, document: dict, results: list[RunResult], effective: dict | None = None) -> None:
    """``out/results.json``, ``out/trajectories/<id>.npz`` and the effective configuration."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(document, indent=2))
    traj_dir = out / "trajectories"
    traj_dir.mkdir(exist_ok=True)
    for r in results:
        np.savez_compressed(traj_dir / f"{r.id}.npz", **r.trajectory)
    if effective is not None:
        (out / "effective_config.json").write_text(json.dumps(effective, indent=2))
