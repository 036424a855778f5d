"""Cost of a control tick in a moving world (issue 25): the cubby fabric with a moving obstacle.

    PYTHONPATH=. python benchmarks/bench_dynamic.py [--periods 300]

For the first problems of the ``dynamic`` family that have a moving obstacle and whose reference integrates over
the periods timed (their shelf and start, the obstacle added, the goal kept), it times

- ``accel``: one fabric evaluation at the start, with the world static and with the obstacle's pose and velocity
  set before it (``Controller.set_obstacle_pose`` + ``Controller.accel``: a library user's tick);
- ``reference``: the runner's per-control-period work without MuJoCo — the world observed
  (``sim/motion.World.observe``) and the reference read at the period's ten MuJoCo steps — over ``--periods``
  periods of 10 ms, for the moving world and for the same problem with the obstacle held still (``motion``
  removed), with the re-plans counted.

Medians over the problems; wall-clock times on this machine (not asserted anywhere).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fabricctl.config.load import load_behavior
from fabricctl.experiments.checks import load_scene_runtime
from fabricctl.experiments.dynamic import moving_problem
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import resolve_split
from fabricctl.fabric.integrators import StepTooSmall

ROOT = Path(__file__).resolve().parents[1]


def _ticks(rt, behaviour, problem, periods: int) -> tuple[float, int]:
    """Seconds per control period of observe + reference, and the re-plans."""
    ctl = rt.controller(behaviour, problem)
    world = rt.world_motion(problem, ctl.goal.position)
    q0 = np.array(problem.start, dtype=float)
    h, n_sub = rt.settings.dt, max(1, round(rt.settings.dt / rt.sim.model.opt.timestep))
    if world is not None:
        world.observe(ctl, 0.0)
    ref = ctl.reference(q0)
    t0 = time.perf_counter()
    for k in range(periods):
        times = k * h + np.arange(n_sub) / n_sub * h
        if world is not None:
            world.observe(ctl, times[0])
        ref.at(times)
    return (time.perf_counter() - t0) / periods, ref.replans


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problems", type=int, default=5)
    ap.add_argument("--periods", type=int, default=150)
    args = ap.parse_args()
    scene = ROOT / "scenes/franka_cubbies.yaml"
    cfg, src, base = load_scene_runtime(scene)
    behaviour = load_behavior(scene.parent / cfg.behavior).config
    rows = []
    for sp in resolve_split(cfg, "dynamic", list(base.cubbies), src, str(scene)):
        problem = base.cubby_problem(sp.start_cubby, sp.goal_cubby)
        rt, moved, info = moving_problem(base, problem, sp.start_cubby, sp.dynamic)
        if "kind" not in info:
            continue
        still = SceneRuntime.build(
            rt.config.model_copy(update={"obstacles": [o.model_copy(update={"motion": None})
                                                       for o in rt.config.obstacles]}),
            rt.base_dir, rt.system.robot)  # fmt: skip
        moved = moved.model_copy(update={"goal_changes": []})
        ctl = rt.controller(behaviour, moved)
        q0, qd = np.array(moved.start), np.zeros(7)
        c = np.array(rt.obstacles[0].center)
        ctl.accel(q0, qd)
        reps = 200
        t0 = time.perf_counter()
        for _ in range(reps):
            ctl.accel(q0, qd)
        static_accel = (time.perf_counter() - t0) / reps
        t0 = time.perf_counter()
        for k in range(reps):
            ctl.set_obstacle_pose(0, c + 1e-4 * k, velocity=[0.3, 0.0, 0.0])
            ctl.accel(q0, qd)
        moving_accel = (time.perf_counter() - t0) / reps
        try:
            tick_moving, replans = _ticks(rt, behaviour, moved, args.periods)
            tick_still, _ = _ticks(still, behaviour, moved, args.periods)
        except StepTooSmall:  # a collision the fabric does not evade within the periods: not a tick's cost
            continue
        rows.append((static_accel, moving_accel, tick_still, tick_moving, replans))
        if len(rows) == args.problems:
            break
    med = np.median(np.array(rows), axis=0)
    print(json.dumps({
        "problems": len(rows), "periods": args.periods,
        "accel_static_us": round(1e6 * med[0], 1), "set_pose_and_accel_us": round(1e6 * med[1], 1),
        "period_static_obstacle_ms": round(1e3 * med[2], 3), "period_moving_obstacle_ms": round(1e3 * med[3], 3),
        "replans_per_period": round(float(med[4]) / args.periods, 3),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
