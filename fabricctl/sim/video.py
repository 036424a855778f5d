"""Offscreen MP4 of a recorded run (MuJoCo renderer; headless with ``MUJOCO_GL=egl``).

MuJoCo picks its GL backend when it is first imported: this module chooses EGL (unless ``MUJOCO_GL`` is set), so
import it before anything imports ``mujoco`` (the CLI does for ``run --video``) or set ``MUJOCO_GL`` yourself.

Drawn for the video only (the simulated model is not changed): a checkered floor, a brighter headlight, the
target as a green sphere, the tool's path so far, and an overlay with the time and the tool speed. The camera
looks at the middle of the tool's path from behind and above the robot, far enough to hold the whole path.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering unless the user chose a backend; before mujoco

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

FONT = ImageFont.load_default(size=18)


def _add_geom(scene: mujoco.MjvScene, kind: int, size, pos, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], kind, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel(), np.asarray(rgba, np.float32))
    scene.ngeom += 1


def _camera(points: np.ndarray) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    lo, hi = points.min(axis=0), points.max(axis=0)
    cam.lookat[:] = 0.5 * (lo + hi)
    cam.distance = max(2.0, 2.4 * float(np.linalg.norm(hi - lo)))
    cam.azimuth, cam.elevation = 15.0, -40.0  # from behind the robot base (−x), looking along +x and down
    return cam


def render_video(model: mujoco.MjModel, trajectory: dict[str, np.ndarray], target: np.ndarray, out: Path, *,
                 fps: int = 30, width: int = 800, height: int = 600) -> Path:
    """Replay ``trajectory`` (MuJoCo states ``t``, ``q`` and the tool point ``point``; in a moving world the
    obstacles' ``mocap`` positions and the ``goal`` at each state) into ``out``."""
    import imageio.v2 as imageio

    model = copy.copy(model)  # visual settings only
    model.vis.headlight.ambient[:] = 0.45
    model.vis.headlight.diffuse[:] = 0.65
    model.vis.map.znear = 0.01
    model.vis.global_.offwidth, model.vis.global_.offheight = width, height
    t, q = trajectory["t"], trajectory["q"]
    tool = np.zeros((len(t), 3))
    tool[:, : trajectory["point"].shape[1]] = trajectory["point"]
    goal = np.zeros(3)
    goal[: len(target)] = target
    speed = np.linalg.norm(np.gradient(tool, t, axis=0), axis=1)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    cam = _camera(np.vstack([tool, goal]))
    floor_z = -0.001
    out.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(out, fps=fps, codec="libx264", macro_block_size=8) as writer:
        for k in np.minimum(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)), len(t) - 1):
            data.qpos[: q.shape[1]] = q[k]
            if "mocap" in trajectory:  # the moving obstacles where they were, the goal where it was
                data.mocap_pos[:] = trajectory["mocap"][k]
                goal[: len(target)] = trajectory["goal"][k]
            mujoco.mj_kinematics(model, data)
            renderer.update_scene(data, cam)
            scene = renderer.scene
            for i in range(-8, 8):  # an 8 m checkered floor of 0.5 m tiles
                for j in range(-8, 8):
                    shade = 0.82 if (i + j) % 2 else 0.7
                    _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, [0.25, 0.25, 0.001],
                              [0.5 * i + 0.25, 0.5 * j + 0.25, floor_z], [shade, shade, shade + 0.03, 1.0])
            _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.02, 0, 0], goal, [0.1, 0.8, 0.2, 0.8])
            for p in tool[: k + 1 : 40]:  # the path so far, every 40 ms
                _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.005, 0, 0], p, [0.9, 0.4, 0.1, 0.9])
            frame = Image.fromarray(renderer.render())
            draw = ImageDraw.Draw(frame)
            gap = np.linalg.norm(tool[k] - goal)
            text = f"t = {t[k]:5.2f} s   tool speed {speed[k]:4.2f} m/s   distance to target {gap:.3f} m"
            draw.rectangle([0, 0, width, 32], fill=(0, 0, 0))
            draw.text((10, 6), text, fill=(255, 255, 255), font=FONT)
            writer.append_data(np.asarray(frame))
    renderer.close()
    return out
