"""Benchmarks of the Franka cubby fabric (issue 8) and of the generic fabric in arbitrary worlds (issue 22).

    python benchmarks/bench_fabric.py [--json] [--quick] [--reps N] [--only eval|generic|updates]

- ``eval_us``: one policy evaluation (state in, joint acceleration out) by the flat evaluation plan, for
  layer 1, layers 1–2 and layers 1–3 of ``behaviors/franka/cubbies.yaml``; ``eval_us_reference`` the same by
  the transform tree, and ``ratio`` reference / plan (medians). States are every state the integrator asked
  for along a simulated run of ``front_top_left->right_low`` (all layers), evaluated round-robin, one timed
  call each; median and p90 over all calls.
- ``jit_first_call_s``: the first evaluation of the three plans in a fresh process, with numba's kernel cache
  (``cached``, as in CI and sweep workers after the first run) and with an empty one (``cold``, compiling).
- ``breakdown_us``: median time of each part of the plan (kinematics pass, each block, law) for layers 1–3.
- ``problem_s``: wall time of one full simulated problem ``front_top_left->right_low`` (plan, MuJoCo).
- ``sweep_validation_wall_s``: wall time of ``fabricctl sweep … --split validation`` (90 problems) with 1 and 2
  worker processes, with the per-problem cost and the speed-up; ``--quick`` skips the sweeps.
- ``worker_peak_rss_mb``: peak resident memory (``getrusage``) of a worker process that builds the scene and
  runs one problem.
- ``generic_eval_us``: one evaluation of ``behaviors/franka/generic.yaml`` with a pose goal of ``panda_hand``
  (plan, and the tree for the ratio): ``boxes8`` the MotionBenchMaker ``cubby_neutral_start`` problem of
  ``../shared/data/robometrics/mb_train.yaml`` (8 boxes, imported with ``fabricctl import robometrics``; the
  demo set's first problem where that file is missing), ``boxes20_cylinders20`` the same robot and goal among 20
  boxes and 20 cylinders drawn 0.45–1 m from the base (seeded); states: every state the integrator asked for
  along the simulated run of the 8-box problem.
- ``update_us``: ``Fabric.set_goal`` and ``Fabric.set_obstacle_pose`` on the generic fabric among 20 + 20.

The machine is shared: every number is a median over many repetitions; the load average is reported.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes/franka_cubbies.yaml"
BEHAVIOR = ROOT / "behaviors/franka/cubbies.yaml"
PAIR = ("front_top_left", "right_low")
LAYERS = {"layer1": [1], "layers12": [1, 2], "layers123": [1, 2, 3]}


CULL_AB = False  # --box-cull


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _runtime():
    from fabricctl.config.load import load_scene
    from fabricctl.experiments.scene_runtime import SceneRuntime

    cfg, _ = load_scene(SCENE)
    return SceneRuntime.build(cfg, SCENE.parent)


def _fabric(rt, layers, problem):
    from fabricctl.compile import compile_fabric
    from fabricctl.config.load import load_behavior

    b = load_behavior(BEHAVIOR, layers=layers).config
    return compile_fabric(
        b,
        rt.system,
        np.array(problem.target, dtype=float),
        [],
        None,
        rt.boxes,
        list(rt.cubbies.values()),
        rt.cubbies[problem.goal_cubby],
        fast=True,
    )


def _states(rt, problem) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every (q, q̇) the integrator evaluates along the simulated run with all layers."""
    from fabricctl.sim.runner import run

    f = _fabric(rt, [1, 2, 3], problem)
    seen: list[tuple[np.ndarray, np.ndarray]] = []

    def rec(q, qd):
        seen.append((np.array(q, dtype=float), np.array(qd, dtype=float)))
        return f.accel(q, qd)

    run(problem.id, rec, rt.sim, np.array(problem.start), np.array(problem.target), rt.settings)
    return seen


def _time_calls(fn, states, reps: int) -> np.ndarray:
    """``reps`` timed calls ``fn(q, q̇)``, cycling through ``states`` (after a warm-up), in µs."""
    n = len(states)
    for i in range(min(200, reps)):
        fn(*states[i % n])
    out = np.empty(reps)
    clock = time.perf_counter_ns
    for i in range(reps):
        q, qd = states[i % n]
        t0 = clock()
        fn(q, qd)
        out[i] = clock() - t0
    return out / 1e3


def _stats(us: np.ndarray) -> dict:
    return {"median": round(float(np.median(us)), 2), "p90": round(float(np.percentile(us, 90)), 2), "n": len(us)}


def _breakdown(f, states, reps: int) -> dict:
    """Median µs of each part of the plan, at the same states."""
    plan = f.plan
    M, W = plan._M, plan._f
    parts: dict[str, list[float]] = {}

    def timed(name, fn, *args):
        t0 = time.perf_counter_ns()
        fn(*args)
        parts.setdefault(name, []).append((time.perf_counter_ns() - t0) / 1e3)

    n = len(states)
    for i in range(reps):
        q, qd = states[i % n]
        for b in plan._batches:
            timed(f"kinematics ({len(b.ids)} frames)", b.update, q, qd)
        for j, blk in enumerate(plan._blocks):
            name = type(blk).__name__.strip("_")
            if hasattr(blk, "base") and getattr(blk.base, "batch", None) is not None:
                name += " (tool point)"
            elif name == "PointBlock":
                name += " (root: postures)"
            timed(f"{j}:{name}", blk, q, qd, M, W)
        timed("total accel (incl. law)", plan.accel, q, qd)
    return {k: round(float(np.median(v)), 2) for k, v in parts.items()}


def _cull_ab(f, states, reps: int) -> dict | None:
    """The plan's evaluation with the box broad phase off and on (``_BoxBlock.set_cull``), interleaved in rounds
    of 1,000 calls at the same states (so a busy machine's drift falls on both), in µs; ``block_*`` the frame
    batches' update and the box blocks alone; ``None`` without boxes."""
    from fabricctl.fabric.plan import _BoxBlock

    blocks = [b for b in f.plan._blocks if isinstance(b, _BoxBlock)]
    if not blocks or not all(b.cull for b in blocks):
        return None
    plan = f.plan
    M, W = np.zeros_like(plan._M), np.zeros_like(plan._f)

    def boxes(q, qd):  # the frame batches (the same on both sides) and the box blocks
        for b in plan._batches:
            b.update(q, qd)
        for b in blocks:
            b(q, qd, M, W)

    runs: dict[str, list[np.ndarray]] = {"off": [], "on": [], "block_off": [], "block_on": []}
    for i in range(max(1, reps // 1000)):
        for key in ("off", "on") if i % 2 == 0 else ("on", "off"):
            for b in blocks:
                b.set_cull(key == "on")
            at = states[(i * 1000) % len(states) :]
            runs[key].append(_time_calls(f.accel, at, 1000))
            runs[f"block_{key}"].append(_time_calls(boxes, at, 1000))
    for b in blocks:
        b.set_cull(True)
    out = {k: _stats(np.concatenate(v)) for k, v in runs.items()}
    out["speedup"] = round(out["off"]["median"] / out["on"]["median"], 2)
    out["block_speedup"] = round(out["block_off"]["median"] / out["block_on"]["median"], 2)
    return out


def _first_call_s(cache_dir: str | None) -> float:
    """Seconds of the first evaluation of every plan (layers 1, 1–2, 1–3) in a fresh process: loading the
    kernels from numba's cache, or with ``cache_dir`` an empty cache, compiling them (``Plan.compile_s``)."""
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); import bench_fabric as b; rt = b._runtime(); "
        "p = rt.cubby_problem(*b.PAIR); print(sum(b._fabric(rt, l, p).plan.compile_s for l in b.LAYERS.values()))"
    )
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return round(float(proc.stdout.strip().splitlines()[-1]), 3)


def bench_eval(reps: int, first_call: bool = True) -> dict:
    rt = _runtime()
    problem = rt.cubby_problem(*PAIR)
    states = _states(rt, problem)
    _log(f"{len(states)} states from the simulated run {problem.id}")
    out: dict = {"eval_us": {}, "eval_us_reference": {}, "ratio": {}, "states": len(states)}
    if first_call:
        out["jit_first_call_s"] = {"cached": _first_call_s(None), "cold": _first_call_s(tempfile.mkdtemp())}
        _log(f"first plan evaluation (numba kernels): {out['jit_first_call_s']}")
    for key, layers in LAYERS.items():
        f = _fabric(rt, layers, problem)
        plan = _time_calls(f.accel, states, reps)
        ref = _time_calls(f.reference_accel, states, max(200, reps // 10))
        out["eval_us"][key] = _stats(plan)
        out["eval_us_reference"][key] = _stats(ref)
        out["ratio"][key] = round(float(np.median(ref) / np.median(plan)), 1)
        _log(f"{key}: plan {out['eval_us'][key]}  tree {out['eval_us_reference'][key]}  ×{out['ratio'][key]}")
        if key == "layers123":
            out["breakdown_us"] = _breakdown(f, states, max(500, reps // 4))
            if CULL_AB:
                out["box_cull_us"] = {"cubby": _cull_ab(f, states, reps)}
                _log(f"box broad phase off/on, cubby: {out['box_cull_us']['cubby']}")
    return out


def bench_problem() -> float:
    from fabricctl.config.load import load_behavior

    rt = _runtime()
    problem = rt.cubby_problem(*PAIR)
    b = load_behavior(BEHAVIOR).config
    rt.run_problem(b, problem)  # warm-up (IK starts are cached, imports done)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        r = rt.run_problem(b, problem)
        times.append(time.perf_counter() - t0)
    _log(
        f"problem {problem.id}: {r.reason} in {r.duration_s:.2f} s simulated; wall {min(times):.2f}–{max(times):.2f} s"
    )
    return float(np.median(times))


def _worker_rss(conn) -> None:  # runs in a child process
    from fabricctl.config.load import load_behavior

    rt = _runtime()
    b = load_behavior(BEHAVIOR).config
    rt.run_problem(b, rt.cubby_problem(*PAIR))
    conn.send(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)  # KiB on Linux
    conn.close()


def bench_worker_rss() -> float:
    ctx = mp.get_context("spawn")
    a, b = ctx.Pipe()
    p = ctx.Process(target=_worker_rss, args=(b,))
    p.start()
    rss = a.recv()
    p.join()
    return round(float(rss), 1)


def bench_sweep(workers: int, split: str = "validation") -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "fabricctl", "sweep", str(SCENE), "--split", split]
        cmd += ["--workers", str(workers), "--out", out, "--overwrite", "--json"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=False)
        wall = time.perf_counter() - t0
        n = 0
        try:
            doc = json.loads(proc.stdout)
            n = int(doc.get("n", doc.get("problems", 0)) or 0)
        except (json.JSONDecodeError, AttributeError, TypeError, ValueError):
            pass
        if n == 0:
            n = sum(1 for _ in open(Path(out) / "results.jsonl")) if (Path(out) / "results.jsonl").exists() else 0
        if proc.returncode not in (0, 1):
            raise RuntimeError(f"sweep failed ({proc.returncode}): {proc.stderr[-2000:]}")
    _log(f"sweep {split} with {workers} worker(s): {n} problems in {wall:.1f} s")
    return round(wall, 2), n


MB_TRAIN = ROOT.parent / "shared/data/robometrics/mb_train.yaml"
DEMO = ROOT / "tests/data/robometrics/demo_set.yaml"
GENERIC = ROOT / "behaviors/franka/generic.yaml"


def _generic_scene(out: Path) -> Path:
    """The 8-box robometrics problem as a scene (``fabricctl import robometrics``)."""
    src, name = (MB_TRAIN, "cubby_neutral_start") if MB_TRAIN.exists() else (DEMO, None)
    if name is None:
        import yaml

        name = next(iter(yaml.safe_load(DEMO.read_text())))
    scene = out / "generic.yaml"
    cmd = [sys.executable, "-m", "fabricctl", "import", "robometrics", str(src), "--set", name, "--limit", "1"]
    subprocess.run([*cmd, "--out", str(scene)], capture_output=True, text=True, cwd=ROOT, check=True)
    return scene


def _random_world(boxes: int, cylinders: int, seed: int = 0):
    from fabricctl.geometry import Box, Solid

    rng = np.random.default_rng(seed)

    def centre():
        d = rng.normal(size=3)
        d[2] = abs(d[2])
        return d / np.linalg.norm(d) * rng.uniform(0.45, 1.0) + np.array([0.0, 0.0, 0.3])

    def quat():
        q = rng.normal(size=4)
        return tuple(float(v) for v in q / np.linalg.norm(q))

    bs = [Box(centre(), rng.uniform(0.05, 0.3, 3), name=f"b{i}", quat=quat()) for i in range(boxes)]
    cs = [Solid("cylinder", centre(), quat(), rng.uniform(0.02, 0.08), rng.uniform(0.1, 0.5)) for _ in range(cylinders)]
    return bs, cs


def bench_generic(reps: int) -> dict:
    """Evaluation of the generic pose fabric among 8 boxes and among 20 boxes + 20 cylinders."""
    from fabricctl.compile import compile_fabric
    from fabricctl.config.load import load_behavior, load_scene
    from fabricctl.experiments.scene_runtime import SceneRuntime
    from fabricctl.geometry import quat_matrix

    with tempfile.TemporaryDirectory() as tmp:
        scene = _generic_scene(Path(tmp))
        cfg, _ = load_scene(scene)
        rt = SceneRuntime.build(cfg, scene.parent)
    problem = rt.problems()[0]
    behavior = load_behavior(GENERIC).config
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    compile_problem = rt.compile

    def recording(b, p, fast=True):
        f = compile_problem(b, p, fast=fast)
        accel = f.accel

        def rec(q, qd):
            seen.append((np.array(q, dtype=float), np.array(qd, dtype=float)))
            return accel(q, qd)

        f.accel = rec
        return f

    rt.compile = recording
    result = rt.run_problem(behavior, problem)
    rt.compile = compile_problem
    _log(f"generic {problem.id}: {result.reason}, {len(seen)} states")
    pose = problem.target
    boxes, cylinders = _random_world(20, 20)
    fabrics = {
        "boxes8": rt.compile(behavior, problem),
        "boxes20_cylinders20": compile_fabric(
            behavior, rt.system, np.array(pose.position), [], None, boxes, [], None, fast=True, solids=cylinders,
            goal_frame=pose.frame, goal_rotation=quat_matrix(pose.orientation),
        ),
    }
    out: dict = {"generic_eval_us": {}, "generic_eval_us_reference": {}, "generic_ratio": {}}
    out["generic_states"] = len(seen)
    for key, f in fabrics.items():
        plan = _time_calls(f.accel, seen, reps)
        ref = _time_calls(f.reference_accel, seen, max(100, reps // 50))
        out["generic_eval_us"][key] = _stats(plan)
        out["generic_eval_us_reference"][key] = _stats(ref)
        out["generic_ratio"][key] = round(float(np.median(ref) / np.median(plan)), 1)
        _log(f"generic {key}: plan {out['generic_eval_us'][key]}  tree {out['generic_eval_us_reference'][key]}")
        if CULL_AB:
            out.setdefault("generic_box_cull_us", {})[key] = _cull_ab(f, seen, reps)
            _log(f"box broad phase off/on, {key}: {out['generic_box_cull_us'][key]}")
    f = fabrics["boxes20_cylinders20"]
    if hasattr(f, "set_obstacle_pose"):
        out["update_us"] = _bench_updates(f, np.array(pose.position), quat_matrix(pose.orientation), reps // 10)
        _log(f"updates: {out['update_us']}")
    return out


def _bench_updates(f, goal: np.ndarray, R: np.ndarray, reps: int) -> dict:
    """Median µs of ``set_goal`` (a goal 1 cm away and back) and ``set_obstacle_pose`` (a box, a cylinder)."""
    clock = time.perf_counter_ns
    shift = np.array([0.01, 0.0, 0.0])
    box, cylinder = f.obstacle_pose(0)[0], f.obstacle_pose(20)[0]  # the 20 boxes come first
    cases = {
        "set_goal": lambda i: f.set_goal(goal + (i % 2) * shift, R),
        "set_obstacle_pose_box": lambda i: f.set_obstacle_pose(0, box + (i % 2) * shift),
        "set_obstacle_pose_cylinder": lambda i: f.set_obstacle_pose(20, cylinder + (i % 2) * shift),
    }
    out = {}
    for name, fn in cases.items():
        us = np.empty(max(reps, 100))
        for i in range(us.shape[0]):
            t0 = clock()
            fn(i)
            us[i] = (clock() - t0) / 1e3
        out[name] = _stats(us)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--quick", action="store_true", help="skip the sweeps")
    ap.add_argument("--reps", type=int, default=20000, help="timed plan evaluations per layer set")
    ap.add_argument("--only", choices=["eval", "generic"], help="only the cubby evaluations, or only the generic ones")
    ap.add_argument("--box-cull", action="store_true", help="also time each fabric with the box broad phase off and on")
    args = ap.parse_args()
    global CULL_AB
    CULL_AB = args.box_cull
    doc: dict = {"machine": {"cpus": os.cpu_count(), "loadavg_start": list(os.getloadavg())}}
    if args.only is not None:
        doc.update(bench_eval(args.reps, first_call=False) if args.only == "eval" else bench_generic(args.reps))
        doc["machine"]["loadavg_end"] = list(os.getloadavg())
        print(json.dumps(doc) if args.json else "\n".join(f"{k}: {v}" for k, v in doc.items()))
        return
    doc.update(bench_eval(args.reps))
    doc.update(bench_generic(args.reps))
    doc["problem_s"] = round(bench_problem(), 3)
    doc["worker_peak_rss_mb"] = bench_worker_rss()
    if not args.quick:
        walls, per = {}, {}
        for w in (1, 2):
            wall, n = bench_sweep(w)
            walls[str(w)] = wall
            per[str(w)] = round(wall / max(n, 1), 3)
        doc["sweep_validation_wall_s"] = walls
        doc["sweep_validation_s_per_problem"] = per
        doc["sweep_speedup_2_workers"] = round(walls["1"] / walls["2"], 2)
        train_wall, n_train = bench_sweep(1, "train")
        doc["sweep_train_wall_s"] = {"1": train_wall, "problems": n_train}
    doc["machine"]["loadavg_end"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(doc))
    else:
        for k, v in doc.items():
            print(f"{k}: {v}")


if __name__ == "__main__":
    main()
