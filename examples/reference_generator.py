"""The controller on its own, as a 7-DoF reference generator (no MuJoCo): from rest at the Panda's ready pose, a
position/velocity/acceleration reference every control period, on the clock that keeps the Panda's rated limits.

    python examples/reference_generator.py                  # 3 s at 1 kHz
    python examples/reference_generator.py --seconds 0.05   # a short horizon (CI)

Send ``q_r`` (and ``q̇_r``) to a position- or velocity-commanded robot each tick; ``σ < 1`` is the clock slowing
the fabric's path down to keep the rated speeds and accelerations.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import fabricctl

ROOT = Path(__file__).resolve().parents[1]
START = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def main(seconds: float, period: float = 0.001) -> dict:
    ctl = fabricctl.Controller.from_files(ROOT / "behaviors/franka/generic.yaml", ROOT / "behaviors/robots/panda.yaml",
                                          goal=[0.5, 0.2, 0.4])  # fmt: skip
    stream = ctl.stream(START, period=period)
    rated = ctl.robot.rated
    peak_speed, slowest = 0.0, 1.0
    wall = time.perf_counter()
    for _ in range(round(seconds / period)):
        q_r, qd_r, qdd_r = stream.step()
        peak_speed = max(peak_speed, float(np.max(np.abs(qd_r) / rated.velocity)))
        slowest = min(slowest, float(stream.sigma[0]))
    kin = ctl.robot.kinematics()
    kin.update(q_r, np.zeros_like(q_r))
    result = {"seconds": round(stream.t, 6), "wall_s": round(time.perf_counter() - wall, 3),
              "tcp_error_m": round(float(np.linalg.norm(kin.position("tcp") - ctl.goal.position)), 4),
              "peak_speed_share": round(peak_speed, 3), "slowest_clock": round(slowest, 3)}  # fmt: skip
    print(result)
    return result


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="reference duration (s)")
    main(ap.parse_args().seconds)
