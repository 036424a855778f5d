"""Load time of the largest scene a user can import, to its first step (issue 22 item 3).

    python benchmarks/bench_load.py                  # builds the scenes in a temporary directory, prints a table
    python benchmarks/bench_load.py --json --repeat 3
    python benchmarks/bench_load.py --repo /path/to/an/older/checkout      # the same scenes, another version

The scene: every problem of ``../shared/data/robometrics/mb_train.yaml`` (19 sets, the MπNets and
MotionBenchMaker sample), repeated and imported as one set (``fabricctl import robometrics``) up to the loader's
limit of 20,000 values; then the same scene padded to the 2 MB file limit with longer obstacle names (the values
limit binds first on real data: a scene of 20,000 values is about 1 MB). Each is timed in a fresh process, after
the imports (reported apart), through what ``fabricctl run`` does before its first step: the preflight (read,
validate, build the scene, check the default behaviour against it), the behaviour loaded, the first problem's
fabric compiled (flat plan) and its first evaluation (``total``). Reported apart: the runner's first reference
(the fabric integrated over its first 0.3 s horizon for the rated-limit clock), which the first MuJoCo step also
waits for and which costs what the fabric's evaluations cost (issue 22 items 1–2).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "robometrics" / "mb_train.yaml"

_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.runs import default_behavior_path
from fabricctl.experiments.scene_runtime import SceneRuntime
from pathlib import Path
try:
    from fabricctl.experiments.checks import preflight
except ImportError:  # before: the preflight in config/load.py, and the command built the scene again
    from fabricctl.config.load import preflight
t1 = time.perf_counter()
scene = Path(sys.argv[1])
checked = preflight(scene)
if checked is None:
    cfg, _ = load_scene(scene)
    checked = type("Checked", (), {"config": cfg, "runtime": SceneRuntime.build(cfg, scene.resolve().parent)})
t2 = time.perf_counter()
rt = checked.runtime
b = load_behavior(default_behavior_path(checked.config, scene))
problem = rt.problems()[0]
fabric = rt.compile(b.config, problem)
q0 = np.array(problem.start, dtype=float)
fabric.accel(q0, np.zeros_like(q0))
t3 = time.perf_counter()
# the runner's first reference (its first horizon), what the first MuJoCo step waits for; as sim/runner.py builds it
from fabricctl.fabric.integrators import ErrorControl
from fabricctl.fabric.time_scaling import TimeScaling
from fabricctl.sim.reference import Reference
s = rt.settings
control = ErrorControl(s.atol, s.rtol, max_dt=s.dt, min_dt=s.min_dt) if s.method == "rk43" else None
scaling = None if s.rated is None or not s.time_scaling else TimeScaling(s.rated.velocity, s.rated.acceleration,
                                                                        s.rated.tool_speed)
tool = rt.sim.tool_speed if s.rated is not None and s.rated.tool_speed is not None else None
Reference(fabric.accel, q0, dt=s.dt, method=s.method, control=control, scaling=scaling, tool_speed=tool,
          max_speed=s.max_speed)
t4 = time.perf_counter()
print(json.dumps({"imports_s": t1 - t0, "preflight_s": t2 - t1, "first_eval_s": t3 - t2, "total_s": t3 - t1,
                  "first_horizon_s": t4 - t3}))
"""


def make_scenes(out: Path) -> list[Path]:
    """The largest importable scene (``big.yaml``) and it padded to 2 MB (``big_2mb.yaml``)."""
    from fabricctl.config.source import MAX_NODES
    from fabricctl.experiments.robometrics import _nodes, convert, write_scene

    data = yaml.load(DATA.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    every = [p for problems in data.values() for p in problems]
    pool = out / "pool.yaml"
    pool.write_text(yaml.dump({"all": every * 8}, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper)))
    robot, behavior = ROOT / "behaviors/robots/panda.yaml", ROOT / "behaviors/franka/generic.yaml"
    big = out / "big.yaml"
    lo, hi = 1, len(every) * 8
    while lo < hi:  # the most problems under the values limit
        mid = (lo + hi + 1) // 2
        if _nodes(convert(pool, "all", mid, big, robot, behavior)) <= MAX_NODES:
            lo = mid
        else:
            hi = mid - 1
    scene = convert(pool, "all", lo, big, robot, behavior)
    write_scene(scene, big, pool, "all")
    padded = out / "big_2mb.yaml"
    size, n_obs = big.stat().st_size, len(scene["obstacles"])
    extra = int((2.0 * 2**20 - 4096 - size) / (2 * n_obs))  # each name is written twice (obstacle, problem list)
    for ob in scene["obstacles"]:
        ob["name"] = ob["name"] + "_" + "x" * extra
    for p in scene["problems"]:
        p["obstacles"] = [o + "_" + "x" * extra for o in p["obstacles"]]
    write_scene(scene, padded, pool, "all")
    return [big, padded]


def time_scene(scene: Path, repo: Path = ROOT) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(scene)], cwd=repo, capture_output=True, text=True,
                         check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per scene (the best is reported)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repo", type=Path, default=ROOT, help="checkout whose fabricctl is timed (e.g. an older one)")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for scene in make_scenes(Path(tmp)):
            runs = [time_scene(scene, args.repo) for _ in range(args.repeat)]
            best = min(runs, key=lambda r: r["total_s"])
            text = scene.read_text()
            n_problems = len(yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))["problems"])
            rows.append({"scene": scene.name, "bytes": len(text.encode()), "problems": n_problems,
                         **{k: round(v, 3) for k, v in best.items()}})  # fmt: skip
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'scene':14} {'MB':>6} {'problems':>8} {'imports':>8} {'preflight':>9} {'1st eval':>8} {'total':>7} "
          f"{'1st horizon':>11}")  # fmt: skip
    for r in rows:
        print(f"{r['scene']:14} {r['bytes'] / 2**20:6.2f} {r['problems']:8d} {r['imports_s']:8.2f} "
              f"{r['preflight_s']:9.2f} {r['first_eval_s']:8.2f} {r['total_s']:7.2f} {r['first_horizon_s']:11.2f}")


if __name__ == "__main__":
    main()
