"""Library-driven runs equal CLI runs, bit for bit, on a whole split (issue 23).

    python benchmarks/library_equals_cli.py --split validation --cli runs/reproduce/validation/results.json

Each problem of the split is run through the public API — ``fabricctl.load_scene``, ``Scene.problems``,
``fabricctl.run_problem`` (the scene's ``Controller`` tracked in MuJoCo) — and its trajectory digest compared with
the CLI's (``fabricctl sweep`` results).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import fabricctl

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", type=Path, default=ROOT / "scenes/franka_cubbies.yaml")
    ap.add_argument("--split", default="validation")
    ap.add_argument("--cli", type=Path, required=True, help="results.json of `fabricctl sweep` on that split")
    args = ap.parse_args()
    cli = {p["id"]: p["trajectory_sha1"] for p in json.loads(args.cli.read_text())["problems"]}
    scene = fabricctl.load_scene(args.scene)
    problems = scene.problems(args.split)
    differ = [p.id for p in problems if fabricctl.run_problem(scene, p)["trajectory_sha1"] != cli.get(p.id)]
    print(json.dumps({"split": args.split, "problems": len(problems), "bit_equal": len(problems) - len(differ),
                      "differ": differ}))  # fmt: skip
    raise SystemExit(1 if differ else 0)


if __name__ == "__main__":
    main()
