"""Fig. 3 of the paper: a planar arm drawn along its trajectory, one panel per problem and behaviour.

Each panel shows the arm at ``poses`` instants evenly spaced along its joint-space path, its link segments
computed by Pinocchio from the joint trajectory MuJoCo recorded (``trajectory["q"]``), with alpha from light
(start) to dark (end); the tool-frame path; the problem's circular obstacles; and the target as a green star.
Rows are problems, columns behaviours (in the order of ``runs``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from fabricctl.sim.runner import RunResult  # noqa: E402

ARM_COLOR = "tab:blue"


def arm_points(robot: Any, q: np.ndarray) -> np.ndarray:
    """World positions (rows) of the chain: every joint origin in model order, then the tool frame ``tcp``.

    For a serial arm consecutive rows are the link segments.
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    pin.updateFramePlacements(model, data)
    joints = [data.oMi[j].translation.copy() for j in range(1, model.njoints)]
    return np.array([*joints, data.oMf[robot.frame_id("tcp")].translation.copy()])


def pose_indices(q: np.ndarray, poses: int) -> np.ndarray:
    """``poses`` sample indices evenly spaced along the joint-space path ``q`` (rows), first and last included,
    so that the drawn poses spread over the motion rather than over the time spent at rest."""
    n = len(q)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    if n < 2 or s[-1] <= 0.0:
        return np.unique(np.linspace(0, n - 1, max(2, poses)).round().astype(int))
    return np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], max(2, poses))).clip(0, n - 1))


def draw_arm(
    ax,
    robot: Any,
    result: RunResult,
    circles: Sequence[tuple[np.ndarray, float]],
    target: np.ndarray,
    *,
    poses: int = 12,
    alpha_range: tuple[float, float] = (0.12, 1.0),
) -> None:
    """One panel: the arm at ``poses`` instants (light to dark), the tool path, obstacles and the target."""
    q = result.trajectory["q"]
    idx = pose_indices(q, poses)
    alphas = np.linspace(*alpha_range, len(idx))
    for c, r in circles:
        ax.add_patch(plt.Circle(np.asarray(c)[:2], r, color="0.55", alpha=0.7, zorder=1))
    tool = result.trajectory.get("point")
    if tool is not None:
        ax.plot(tool[:, 0], tool[:, 1], "-", color="0.3", lw=0.7, alpha=0.8, zorder=2)
    for k, a in zip(idx, alphas, strict=True):
        p = arm_points(robot, q[k])
        ax.plot(p[:, 0], p[:, 1], "-", color=ARM_COLOR, lw=2.2, alpha=float(a), solid_capstyle="round", zorder=3)
        ax.plot(p[:-1, 0], p[:-1, 1], "o", color=ARM_COLOR, ms=3.5, alpha=float(a), zorder=4)
    base = arm_points(robot, q[0])[0]
    ax.plot(base[0], base[1], "s", color="k", ms=6, zorder=5)
    ax.plot(target[0], target[1], "*", color="green", ms=16, mec="darkgreen", zorder=6)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.3, alpha=0.5)


def _bounds(robot: Any, results: Sequence[RunResult], circles, target: np.ndarray, poses: int) -> np.ndarray:
    """``[[x_min, y_min], [x_max, y_max]]`` of everything a row of panels draws."""
    pts = [np.asarray(target, dtype=float)[None, :2]]
    for r in results:
        q = r.trajectory["q"]
        pts += [arm_points(robot, q[k])[:, :2] for k in pose_indices(q, poses)]
        if "point" in r.trajectory:
            pts.append(r.trajectory["point"][:, :2])
    for c, rad in circles:
        c = np.asarray(c, dtype=float)[:2]
        pts.append(np.array([c - rad, c + rad]))
    allp = np.concatenate(pts)
    return np.array([allp.min(axis=0), allp.max(axis=0)])


def arm_figure(runs: Mapping[str, list[RunResult]], runtime: Any, out_path: Path, *, poses: int = 12) -> Path:
    """Fig. 3: one column per behaviour in ``runs`` (name → results, one per problem), one row per problem.

    ``runtime`` is the :class:`~fabricctl.experiments.scene_runtime.SceneRuntime` the runs came from (its
    robot, obstacles and problems). Problems are matched to results by id; the panels of a row share limits.
    """
    robot = runtime.system.robot
    names = list(runs)
    ids: list[str] = []
    for results in runs.values():
        ids += [r.id for r in results if r.id not in ids]
    problems = {p.id: p for p in runtime.config.problems}
    rows, cols = len(ids), len(names)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    for i, pid in enumerate(ids):
        p = problems[pid]
        circles = runtime.problem_circles(p)
        target = np.asarray(p.position(), dtype=float)
        row = {name: next((r for r in runs[name] if r.id == pid), None) for name in names}
        lo, hi = _bounds(robot, [r for r in row.values() if r is not None], circles, target, poses)
        centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 0.1
        for j, name in enumerate(names):
            ax, r = axes[i, j], row[name]
            if r is None:
                ax.axis("off")
                continue
            draw_arm(ax, robot, r, circles, target, poses=poses)
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
            verdict = f"reached, error {r.final_error * 1000:.1f} mm" if r.success else r.reason
            ax.set_title(f"{name} · {pid}\n{verdict}", fontsize=9, color="black" if r.success else "darkred")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
    fig.tight_layout()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path
