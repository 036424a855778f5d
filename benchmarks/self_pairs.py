"""Choose a robot's ``self_collision_pairs``: collision spheres on links that can touch, as MoveIt's SRDF setup
assistant chooses its collision pairs.

1. Adjacency from the URDF: a sphere belongs to the moving body of its parent frame's joint in the reduced model
   (locked joints welded: on the Panda link7, link8, the hand and both fingers are one body). Pairs on the same
   body or on a parent/child pair of bodies are excluded.
2. ``--samples`` configurations uniform within the joint limits (``--seed``): a pair whose surface distance
   ``‖p_a − p_b‖ − r_a − r_b`` is below ``--margin`` in more than ``--default-share`` of them is excluded (the
   spheres overlap in the usual postures: MoveIt's "Default"/"Often" classes; the barrier would fight the arm's
   normal motion), so is a pair whose median distance is below ``--near`` (usually near: its barrier would act in
   the typical posture; on the Panda ``link5_a/link7_a``, a function of joint 6 alone, 0.3–4.4 cm over the whole
   range of joint 6, which the joint limits' barrier keeps from its limit), and so is a pair that never comes
   within ``--near`` (MoveIt's "Never": no barrier needed).

    python benchmarks/self_pairs.py behaviors/robots/panda.yaml                 # the table and the YAML block
    python benchmarks/self_pairs.py behaviors/robots/panda.yaml --samples 100000 --seed 0

Prints per candidate pair its share within the margin and its smallest distance, then the chosen list as YAML.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fabricctl.robots.description import load_robot  # noqa: E402


def bodies(robot) -> dict[str, int]:
    """Sphere name -> the joint that moves it (its body) in the reduced model."""
    m = robot.model
    return {c.name: int(m.frames[m.getFrameId(c.name)].parentJoint) for c in robot.collision_points}


def candidates(robot) -> list[tuple[str, str]]:
    """Pairs of spheres on different, non-adjacent bodies (in the robot file's order)."""
    body = bodies(robot)
    parents = robot.model.parents
    names = [c.name for c in robot.collision_points]
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            ja, jb = body[a], body[b]
            if ja == jb or parents[ja] == jb or parents[jb] == ja:
                continue
            out.append((a, b))
    return out


def distances(robot, pairs: list[tuple[str, str]], samples: int, seed: int) -> np.ndarray:
    """``(samples, P)`` surface distances of ``pairs`` at configurations uniform within the joint limits."""
    m = robot.model
    data = m.createData()
    rng = np.random.default_rng(seed)
    Q = rng.uniform(robot.lower, robot.upper, size=(samples, m.nq))
    radius = {c.name: c.radius for c in robot.collision_points}
    ia = [m.getFrameId(a) for a, _ in pairs]
    ib = [m.getFrameId(b) for _, b in pairs]
    off = np.array([radius[a] + radius[b] for a, b in pairs])
    out = np.empty((samples, len(pairs)))
    for s, q in enumerate(Q):
        pin.framesForwardKinematics(m, data, q)
        pa = np.array([data.oMf[i].translation for i in ia])
        pb = np.array([data.oMf[i].translation for i in ib])
        out[s] = np.linalg.norm(pa - pb, axis=1) - off
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robot", help="robot file (YAML)")
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--margin", type=float, default=0.015, help="the self_collision term's margin (m)")
    ap.add_argument("--default-share", type=float, default=0.2, help="exclude pairs within the margin more often")
    ap.add_argument("--near", type=float, default=0.05, help="exclude pairs never closer than this (m)")
    args = ap.parse_args(argv)
    robot = load_robot(args.robot)
    body = bodies(robot)
    pairs = candidates(robot)
    y = distances(robot, pairs, args.samples, args.seed)
    share = (y < args.margin).mean(axis=0)
    low = y.min(axis=0)
    median = np.median(y, axis=0)
    chosen = []
    print(f"{'pair':<28} bodies  within-margin  min-dist  median  verdict", file=sys.stderr)
    for (a, b), s, lo, md in zip(pairs, share, low, median, strict=True):
        if s > args.default_share:
            verdict = "excluded: often within the margin"
        elif md < args.near:
            verdict = "excluded: usually near"
        elif lo >= args.near:
            verdict = "excluded: never near"
        else:
            verdict = "kept"
            chosen.append((a, b))
        row = f"{a + '/' + b:<28} {body[a]}-{body[b]}     {s:8.4f}     {lo:7.3f}  {md:6.3f}  {verdict}"
        print(row, file=sys.stderr)
    print(f"{len(pairs)} non-adjacent candidates, {len(chosen)} kept", file=sys.stderr)
    cmd = " ".join(["python", "benchmarks/self_pairs.py", *(argv if argv is not None else sys.argv[1:])])
    print(f"# {len(chosen)} pairs by `{cmd}` ({args.samples} samples, seed {args.seed}, margin {args.margin} m,")
    print(f"# excluded: adjacent bodies, within the margin in > {args.default_share:.0%}, median distance below")
    print(f"# {args.near} m, never within {args.near} m)")
    print("self_collision_pairs:")
    for a, b in chosen:
        print(f"  - [{a}, {b}]")


if __name__ == "__main__":
    main()
