"""A reactive world in your own loop: a sphere crosses the Panda's way while the controller streams its reference.

    python examples/moving_obstacle.py                  # 3 s at 1 kHz
    python examples/moving_obstacle.py --seconds 0.05   # a short horizon (CI)

Every control period the loop tells the controller where the obstacle is and how fast it moves
(``set_obstacle_pose(..., velocity=...)``, what a tracker would measure); the barriers see the relative approach
speed and the reference re-plans its look-ahead when the world leaves what it predicted. The sphere is declared
moving (``motion:``), so it gets the bounded barrier of ``terms/moving_barrier.py``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import fabricctl

ROOT = Path(__file__).resolve().parents[1]
START = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
SPHERE0, VELOCITY = np.array([0.62, 0.6, 0.45]), np.array([0.0, -0.3, 0.0])  # crosses past the goal


def main(seconds: float, period: float = 0.001) -> dict:
    ctl = fabricctl.Controller.from_files(
        ROOT / "behaviors/franka/generic.yaml", ROOT / "behaviors/robots/panda.yaml", goal=[0.5, -0.2, 0.45],
        obstacles=[{"type": "sphere", "center": SPHERE0.tolist(), "radius": 0.06,
                    "motion": {"velocity": VELOCITY.tolist()}}],  # declared moving: the bounded barrier
    )  # fmt: skip
    stream = ctl.stream(START, period=period)
    kin = ctl.robot.kinematics()
    spheres = [p.name for p in ctl.robot.collision_points]
    radii = np.array([p.radius for p in ctl.robot.collision_points])
    clearance = np.inf
    wall = time.perf_counter()
    for _ in range(round(seconds / period)):
        centre = SPHERE0 + VELOCITY * stream.t  # measured at the start of the period
        ctl.set_obstacle_pose(0, centre, velocity=VELOCITY)
        q_r, qd_r, qdd_r = stream.step()
        kin.update(q_r, np.zeros_like(q_r))
        gaps = [np.linalg.norm(kin.position(s) - centre) - r - 0.06 for s, r in zip(spheres, radii, strict=True)]
        clearance = min(clearance, float(min(gaps)))
    kin.update(q_r, np.zeros_like(q_r))
    result = {"seconds": round(stream.t, 6), "wall_s": round(time.perf_counter() - wall, 3),
              "tcp_error_m": round(float(np.linalg.norm(kin.position("tcp") - ctl.goal.position)), 4),
              "min_sphere_clearance_m": round(clearance, 4)}  # fmt: skip
    print(result)
    return result


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="reference duration (s)")
    main(ap.parse_args().seconds)
