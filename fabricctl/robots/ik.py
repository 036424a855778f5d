"""Inverse kinematics for a frame position and approach axis (damped least squares on Pinocchio)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def solve_ik(
    robot,
    frame: str,
    target: np.ndarray,
    approach: np.ndarray | None,
    seed: np.ndarray,
    *,
    iters: int = 300,
    damping: float = 1e-3,
    axis_weight: float = 0.3,
    margin: float = 0.05,
    rotation: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Minimise ``‖p(q) − p*‖² + w²‖a(q) − a*‖²`` (``a`` the frame's z axis) within the joint limits shrunk by
    ``margin``; with a goal ``rotation`` ``R*`` (world axes of the frame, as columns) the axis term is replaced by
    ``w²‖log(R(q) R*ᵀ)‖²`` (the whole orientation). Returns ``q`` and the final position error."""
    model = robot.model
    data = model.createData()
    fid = robot.frame_id(frame)
    lo, hi = robot.lower + margin, robot.upper - margin
    q = np.clip(np.array(seed, dtype=float), lo, hi)
    err = np.inf
    for _ in range(iters):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        M = data.oMf[fid]
        J6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        e = M.translation - target
        rows, res = [J6[:3]], [e]
        if rotation is not None:
            rows.append(axis_weight * J6[3:])
            res.append(axis_weight * pin.log3(M.rotation @ np.asarray(rotation).T))
        elif approach is not None:
            a = M.rotation[:, 2]
            rows.append(-axis_weight * pin.skew(a) @ J6[3:])
            res.append(axis_weight * (a - approach))
        J, r = np.vstack(rows), np.concatenate(res)
        err = float(np.linalg.norm(e))
        if err < 1e-5 and np.linalg.norm(r) < 1e-4:
            break
        dq = -J.T @ np.linalg.solve(J @ J.T + damping * np.eye(J.shape[0]), r)
        q = np.clip(q + dq, lo, hi)
    return q, err
