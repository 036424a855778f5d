"""A plain MuJoCo loop at 1 kHz driving the Panda with a fabricctl controller; the goal switches mid-run.

    python examples/mujoco_loop.py                 # 4 s: reach goal A, switch to goal B at 2 s
    python examples/mujoco_loop.py --seconds 0.05  # a short horizon (CI)

Every millisecond the controller gets MuJoCo's measured ``(q, q̇)`` and returns the fabric's acceleration; the
torque is computed torque, ``τ = M(q) q̈ + c(q, q̇)``, written with ``mujoco`` calls. The model (the Panda from its
URDF and one box) is built with fabricctl's MuJoCo helpers; the loop is not fabricctl's runner.

The goal switch is ``Controller.set_goal``: the goal is a runtime input of the compiled fabric (no recompile, less
than one evaluation's cost), so the loop keeps its 1 kHz tick through the switch.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

import fabricctl
from fabricctl.sim.robot_model import add_robot
from fabricctl.sim.scene_model import add_obstacles, new_spec

ROOT = Path(__file__).resolve().parents[1]
START = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
GOAL_A, GOAL_B = np.array([0.5, 0.25, 0.45]), np.array([0.45, -0.3, 0.35])
TABLE = {"type": "box", "name": "table", "center": [0.55, 0.0, 0.05], "size": [0.5, 0.9, 0.04]}


def main(seconds: float) -> dict:
    ctl = fabricctl.Controller.from_files(ROOT / "behaviors/franka/generic.yaml", ROOT / "behaviors/robots/panda.yaml",
                                          goal=GOAL_A, obstacles=[TABLE])  # fmt: skip
    spec = new_spec(0.001, gravity=True)
    add_robot(spec, ctl.robot)
    add_obstacles(spec, ctl.world)
    model = spec.compile()
    data = mujoco.MjData(model)
    tcp = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tcp")
    n = ctl.nq
    data.qpos[:n] = START
    mujoco.mj_forward(model, data)
    Ma = np.zeros(model.nv)
    steps, switch = round(seconds / model.opt.timestep), round(0.5 * seconds / model.opt.timestep)
    wall = time.perf_counter()
    ctl.begin(data.qpos[:n])
    for k in range(steps):
        if k == switch:
            ctl.set_goal(GOAL_B)
            ctl.begin(data.qpos[:n])
        mujoco.mj_step1(model, data)  # positions, velocities, M and c(q, q̇) of the measured state
        qdd = ctl.accel(data.qpos[:n], data.qvel[:n])
        mujoco.mj_mulM(model, data, Ma, qdd)
        data.ctrl[:n] = Ma[:n] + data.qfrc_bias[:n]
        mujoco.mj_step2(model, data)
    goal = GOAL_B if steps > switch else GOAL_A
    error = float(np.linalg.norm(data.site_xpos[tcp] - goal))
    result = {"seconds": seconds, "steps": steps, "wall_s": round(time.perf_counter() - wall, 3),
              "tcp_error_m": round(error, 4), "contacts": int(data.ncon)}  # fmt: skip
    print(result)
    return result


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated time (the goal switches half-way)")
    main(ap.parse_args().seconds)
