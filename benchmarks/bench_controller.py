"""Latency of the public controller (issue 23): one control tick (``Controller.accel`` with its input checks) and a
goal change: ``Controller.with_goal`` (a recompile) and the runtime inputs ``set_goal`` / ``set_obstacle_pose``
(p50/p99, each update's p50 also per tick p50: at most 1, an update costs less than an evaluation), and the tick
again once the goal and the world moved (the same cost per step).

    python benchmarks/bench_controller.py            # a table
    python benchmarks/bench_controller.py --json

The states are a reference's (the fabric's own path from the Panda's ready pose), so the terms see what they see in
a run. Behaviours: the cubby fabric on the first validation problem of ``scenes/franka_cubbies.yaml``, and the
generic Panda fabric with a position goal among 8 boxes and with a pose goal among the same boxes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import fabricctl

ROOT = Path(__file__).resolve().parents[1]
START = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
BOXES = [{"type": "box", "center": [0.6 + 0.1 * (i % 2), -0.45 + 0.13 * i, 0.15 + 0.1 * (i % 3)],
          "size": [0.08, 0.06, 0.3], "rpy": [0.0, 0.0, 0.3 * i]} for i in range(8)]  # fmt: skip


def ticks(ctl: fabricctl.Controller, q0: np.ndarray, n: int) -> np.ndarray:
    """Seconds per ``accel`` call on ``n`` states along the controller's own reference."""
    stream = ctl.stream(q0, period=0.002)
    states = [stream.step()[:2] for _ in range(n)]
    ctl.accel(*states[0])
    out = np.empty(n)
    for k, (q, qd) in enumerate(states):
        t0 = time.perf_counter()
        ctl.accel(q, qd)
        out[k] = time.perf_counter() - t0
    return out


def cubby() -> tuple[fabricctl.Controller, np.ndarray]:
    from fabricctl.config.load import load_behavior
    from fabricctl.experiments.checks import load_scene_runtime

    scene = ROOT / "scenes/franka_cubbies.yaml"
    cfg, _, runtime = load_scene_runtime(scene)
    problem = runtime.problem("front_top_left->right_low")
    ctl = runtime.controller(load_behavior(scene.parent / cfg.behavior).config, problem)
    return ctl, np.array(problem.start)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--updates", type=int, default=200, help="set_goal / set_obstacle_pose calls timed")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    generic, panda = ROOT / "behaviors/franka/generic.yaml", ROOT / "behaviors/robots/panda.yaml"
    cases = {
        "cubby (validation pair)": cubby(),
        "generic, 8 boxes, position goal": (
            fabricctl.Controller.from_files(generic, panda, goal=[0.5, 0.25, 0.45], obstacles=BOXES), START),
        "generic, 8 boxes, pose goal": (
            fabricctl.Controller.from_files(generic, panda, goal=[0.5, 0.25, 0.45], frame="panda_hand",
                                            orientation=[0.0, 1.0, 0.0, 0.0], obstacles=BOXES), START),
    }  # fmt: skip
    rows = []
    for name, (ctl, q0) in cases.items():
        t = ticks(ctl, q0, args.ticks) * 1e6
        row = {"case": name, "tick_p50_us": round(float(np.percentile(t, 50)), 1),
               "tick_p99_us": round(float(np.percentile(t, 99)), 1)}  # fmt: skip
        assert ctl.goal is not None
        goal, center = np.array(ctl.goal.position), np.array(ctl.world[0].center)
        goals = [goal + [0.0, -0.002 * k, 0.001 * k] for k in range(10)]
        if ctl._build:
            w = []
            for g in goals:
                t0 = time.perf_counter()
                ctl.with_goal(g, frame=ctl.goal.frame, orientation=ctl.goal.orientation)
                w.append(time.perf_counter() - t0)
            row["with_goal_p50_ms"] = round(float(np.percentile(np.array(w) * 1e3, 50)), 2)
        sg, so = [], []
        for k in range(args.updates):  # runtime inputs: the goal moved, then the first obstacle
            t0 = time.perf_counter()
            ctl.set_goal(goals[k % 10])
            t1 = time.perf_counter()
            ctl.set_obstacle_pose(0, center + [0.0, 0.0, 0.001 * (k % 10)])
            so.append(time.perf_counter() - t1)
            sg.append(t1 - t0)
        for key, v in (("set_goal", sg), ("set_obstacle", so)):
            us = np.array(v) * 1e6
            row[f"{key}_p50_us"] = round(float(np.percentile(us, 50)), 1)
            row[f"{key}_p99_us"] = round(float(np.percentile(us, 99)), 1)
            row[f"{key}_per_tick"] = round(float(np.percentile(us, 50)) / row["tick_p50_us"], 2)  # ≤ 1: cheaper
        after = ticks(ctl, q0, args.ticks) * 1e6  # the same cost per step once the goal and the world moved
        row["tick_after_updates_p50_us"] = round(float(np.percentile(after, 50)), 1)
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    cols = [("tick_p50_us", "tick p50"), ("tick_p99_us", "tick p99"), ("set_goal_p50_us", "set_goal p50"),
            ("set_goal_p99_us", "set_goal p99"), ("set_obstacle_p50_us", "obstacle p50"),
            ("set_obstacle_p99_us", "obstacle p99"), ("tick_after_updates_p50_us", "tick after"),
            ("with_goal_p50_ms", "with_goal ms")]  # fmt: skip
    print(f"{'case (µs unless ms)':34}" + "".join(f"{h:>14}" for _, h in cols))
    for r in rows:
        print(f"{r['case']:34}" + "".join(f"{r.get(k, '-'):>14}" for k, _ in cols))

if __name__ == "__main__":
    main()
