"""Library-driven runs equal CLI runs, bit for bit, on a whole split (issue 23).

    python benchmarks/library_equals_cli.py --split validation --cli runs/reproduce/validation/results.json

Each problem of the split is compiled into a ``fabricctl.Controller`` by the scene (``SceneRuntime.controller``),
its reference built by ``Controller.reference`` and tracked in MuJoCo by ``sim.runner.run`` — the library's
calls, in a loop written here — and its trajectory digest compared with the CLI's (``fabricctl sweep`` results).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fabricctl.config.load import load_behavior
from fabricctl.experiments.checks import load_scene_runtime
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.sweep import trajectory_digest
from fabricctl.sim.runner import run

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", type=Path, default=ROOT / "scenes/franka_cubbies.yaml")
    ap.add_argument("--split", default="validation")
    ap.add_argument("--cli", type=Path, required=True, help="results.json of `fabricctl sweep` on that split")
    args = ap.parse_args()
    cli = {p["id"]: p["trajectory_sha1"] for p in json.loads(args.cli.read_text())["problems"]}
    cfg, src, runtime = load_scene_runtime(args.scene)
    behaviour = load_behavior(args.scene.parent / cfg.behavior).config
    same = []
    for sp in resolve_split(cfg, args.split, list(runtime.cubbies), src, str(args.scene)):
        problem = runtime.problem(sp.id)
        controller = runtime.controller(behaviour, problem)
        runtime.sim.enable_obstacles([g for i in runtime.world_indices(problem) for g in runtime.obstacle_geoms[i]])
        runtime.sim.site = runtime.tcp_site
        result = run(problem.id, controller, runtime.sim, np.array(problem.start), np.array(problem.position()),
                     runtime.settings)  # fmt: skip
        same.append(trajectory_digest(result.trajectory) == cli[sp.id])
    print(json.dumps({"split": args.split, "problems": len(same), "bit_equal": sum(same)}))


if __name__ == "__main__":
    main()
