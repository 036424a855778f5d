"""Run a few problems of a split by id (e.g. the failures of a ``stress`` sweep), in this process, one at a time.

    python benchmarks/split_problems.py scenes/franka_cubbies.yaml --split stress \
        --id 'v090:front_bottom_left->right_low@dx=0.1262,dy=0.0606,dth=0.297' [--id ...] [-b BEHAVIOUR]

Prints one line per problem (success, reason, min clearance) and, with ``--json``, their records.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fabricctl.config.load import load_behavior, load_scene  # noqa: E402
from fabricctl.experiments.scene_runtime import SceneRuntime  # noqa: E402
from fabricctl.experiments.splits import resolve_split  # noqa: E402
from fabricctl.experiments.sweep import SweepJob, Worker  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--split", required=True)
    ap.add_argument("--id", action="append", required=True, dest="ids")
    ap.add_argument("-b", "--behavior")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    scene = Path(args.scene).resolve()
    cfg, _ = load_scene(scene)
    rt = SceneRuntime.build(cfg, scene.parent)
    problems = {p.id: p for p in resolve_split(cfg, args.split, list(rt.cubbies))}
    missing = [i for i in args.ids if i not in problems]
    if missing:
        raise SystemExit(f"not in split {args.split!r}: {missing}")
    behavior = Path(args.behavior) if args.behavior else scene.parent / cfg.behavior
    worker = Worker(SweepJob(cfg, str(scene.parent), load_behavior(behavior).config))
    records = []
    for i in args.ids:
        rec = worker.run(problems[i])
        records.append(rec)
        print(f"{i}: {'ok' if rec['success'] else 'FAIL'} {rec.get('reason')} "
              f"min_clearance={rec.get('min_clearance')}", file=sys.stderr)
    if args.json:
        print(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()
