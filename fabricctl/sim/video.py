"""Offscreen MP4 of a recorded run (MuJoCo renderer; headless with ``MUJOCO_GL=egl``)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np


def render_video(model: mujoco.MjModel, t: np.ndarray, q: np.ndarray, out: Path, *, fps: int = 30,
                 width: int = 640, height: int = 480) -> Path:
    """Replay the joint trajectory ``q(t)`` (MuJoCo states) at ``fps`` frames per second into ``out``."""
    import imageio.v2 as imageio

    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    cam.distance *= 0.8
    cam.elevation, cam.azimuth = -30.0, -35.0  # from behind the robot, looking into the shelves
    out.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(out, fps=fps, codec="libx264", macro_block_size=8) as writer:
        for k in np.searchsorted(t, np.arange(t[0], t[-1], 1.0 / fps)):
            data.qpos[: q.shape[1]] = q[min(k, len(q) - 1)]
            mujoco.mj_kinematics(model, data)
            renderer.update_scene(data, cam)
            writer.append_data(renderer.render())
    renderer.close()
    return out
