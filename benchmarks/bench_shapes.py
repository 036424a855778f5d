"""Benchmarks of the collision term on obstacles of other shapes (issue 14).

    python benchmarks/bench_shapes.py [--json] [--reps N]

The Panda's 19 collision spheres against three worlds, each with ``behaviors/franka/generic.yaml`` (a position
target, so no orientation term): ``boxes20`` (20 rotated boxes), ``cylinders20`` (20 tilted cylinders) and
``mesh5k`` (one non-convex torus mesh of 5,000 triangles, coal's BVH; ``mesh5k_convex`` the same file as its
convex hull). Per world:

- ``collision_us``: median µs of the collision block of the plan (distances, normals, curvature terms and the
  pull-back of every sphere–obstacle pair): the numba sphere-box kernel for boxes, the compiled exact
  distances for cylinders, coal for meshes (behind the broad phase);
- ``accel_us``: median µs of one whole policy evaluation ``Fabric.accel(q, q̇)``;
- ``per_pair_us``: ``collision_us`` per sphere–obstacle pair.

``boxes20_coal`` times the same 20 boxes through coal (what the fast path saves). States: random
configurations within the joint limits with random velocities, one timed call each, round-robin.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BEHAVIOR = ROOT / "behaviors/franka/generic.yaml"


def torus(path: Path, n: int = 50, R: float = 0.25, r: float = 0.05) -> int:
    """An OBJ torus of ``2 n²`` triangles in the x–y plane; returns the triangle count."""
    u, v = np.meshgrid(np.arange(n) * 2 * np.pi / n, np.arange(n) * 2 * np.pi / n, indexing="ij")
    V = np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], -1).reshape(-1, 3)
    idx = lambda i, j: (i % n) * n + (j % n)  # noqa: E731
    F = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            F += [(a, b, c), (a, c, d)]
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in V] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    path.write_text("\n".join(lines) + "\n")
    return len(F)


def worlds(tmp: Path) -> dict[str, list[dict]]:
    rng = np.random.default_rng(0)

    def place():
        a = rng.uniform(0, 2 * np.pi)
        return [float(0.7 * np.cos(a)), float(0.7 * np.sin(a)), float(rng.uniform(0.1, 1.0))]

    def rpy():
        return [float(x) for x in rng.uniform(-0.5, 0.5, 3)]

    boxes = [{"type": "box", "center": place(), "size": [0.1, 0.2, 0.05], "rpy": rpy()} for _ in range(20)]
    cylinders = [
        {"type": "cylinder", "center": place(), "radius": 0.03, "height": 0.3, "rpy": rpy()} for _ in range(20)
    ]
    ntri = torus(tmp / "torus.obj")
    assert ntri == 5000
    mesh = {"type": "mesh", "file": "torus.obj", "center": [0.45, 0.0, 0.6], "rpy": [1.2, 0.0, 0.0]}
    return {
        "boxes20": boxes,
        "cylinders20": cylinders,
        "mesh5k": [mesh],
        "mesh5k_convex": [{**mesh, "convex": True}],
    }


def runtime(tmp: Path, obstacles: list[dict]):
    from fabricctl.config.scene import SceneConfig
    from fabricctl.experiments.scene_runtime import SceneRuntime

    cfg = SceneConfig.model_validate(
        {
            "name": "bench",
            "system": {"type": "robot", "robot": str(ROOT / "behaviors/robots/panda.yaml")},
            "obstacles": obstacles,
            "duration": 1.0,
            "problems": [{"id": "p", "start": [0, -0.785, 0, -2.356, 0, 1.571, 0.785], "target": [0.4, 0.2, 0.5]}],
        }
    )
    return SceneRuntime.build(cfg, tmp)


def median_us(fn, states, reps: int) -> float:
    times = []
    for i in range(reps):
        q, qd = states[i % len(states)]
        t0 = time.perf_counter()
        fn(q, qd)
        times.append(time.perf_counter() - t0)
    return round(float(np.median(times)) * 1e6, 2)


def bench(reps: int) -> dict:
    from fabricctl.config.load import load_behavior
    from fabricctl.fabric.plan import _bank, _BoxBlock, _ShapeBlock
    from fabricctl.maps.shapes import SpheresToShapes

    behavior = load_behavior(BEHAVIOR).config
    out: dict = {"machine": {"cpus": os.cpu_count(), "loadavg_start": list(os.getloadavg())}, "worlds": {}}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for name, obstacles in worlds(tmp).items():
            rt = runtime(tmp, obstacles)
            fabric = rt.compile(behavior, rt.problems()[0])
            plan = fabric.plan
            robot = rt.system.robot
            rng = np.random.default_rng(1)
            states = [
                (robot.lower + rng.uniform(0.1, 0.9, 7) * (robot.upper - robot.lower), rng.normal(size=7))
                for _ in range(64)
            ]
            (block,) = [b for b in plan._blocks if isinstance(b, _BoxBlock | _ShapeBlock)]
            M, f = np.zeros((5, 7, 7)), np.zeros((4, 7))

            def collision(q, qd, block=block, plan=plan, M=M, f=f):
                for b in plan._batches:
                    b.update(q, qd)
                block(q, qd, M, f)

            pairs = len(robot.collision_points) * len(obstacles)
            kinematics = median_us(lambda q, qd, plan=plan: [b.update(q, qd) for b in plan._batches], states, reps)
            row = {
                "pairs": pairs,
                "collision_us": round(median_us(collision, states, reps) - kinematics, 2),
                "accel_us": median_us(plan.accel, states, reps),
            }
            row["per_pair_us"] = round(row["collision_us"] / pairs, 3)
            out["worlds"][name] = row
            print(f"{name}: {row}", file=sys.stderr, flush=True)
            if name == "boxes20":
                coal_map = SpheresToShapes(
                    rt.system.kinematics,
                    [p.name for p in robot.collision_points],
                    np.array([p.radius for p in robot.collision_points]),
                    rt.boxes,
                    0.015,
                )
                terms = fabric.tree.node("walls/distances").terms
                coal_block = _ShapeBlock(coal_map, block.batch, block.kernel[0], terms, _bank(terms))

                def coal_collision(q, qd, block=coal_block, plan=plan, M=M, f=f):
                    for b in plan._batches:
                        b.update(q, qd)
                    block(q, qd, M, f)

                row = {"pairs": pairs, "collision_us": round(median_us(coal_collision, states, reps) - kinematics, 2)}
                row["per_pair_us"] = round(row["collision_us"] / pairs, 3)
                out["worlds"]["boxes20_coal"] = row
                print(f"boxes20_coal: {row}", file=sys.stderr, flush=True)
    out["machine"]["loadavg_end"] = list(os.getloadavg())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="one JSON document on stdout")
    ap.add_argument("--reps", type=int, default=2000, help="timed calls per world")
    args = ap.parse_args()
    result = bench(args.reps)
    if args.json:
        print(json.dumps(result))
    else:
        for name, row in result["worlds"].items():
            print(f"{name:15s} " + "  ".join(f"{k} {v}" for k, v in row.items()))


if __name__ == "__main__":
    main()
