"""Point kinematics of robot frames with Pinocchio.

For a frame ``f`` with world position ``p(q)`` the task map supplies

    x = p(q),    J = ∂p/∂q  (3 × nq),    J̇q̇ = d/dt (J(q) q̇) at q̈ = 0.

``J̇q̇`` is the classical (not spatial) linear acceleration of the frame origin under ``q̈ = 0``,
expressed in the world axes: ``ẍ = J q̈ + J̇q̇``.
"""

from __future__ import annotations

import difflib

import numpy as np
import pinocchio as pin

__all__ = ["Kinematics", "UnknownFrameError"]


class UnknownFrameError(KeyError, ValueError):
    """A frame name that the robot model does not have.

    It is both a ``KeyError`` (for look-ups) and a ``ValueError`` (for configuration checks).
    """

    def __init__(self, name: str, known: list[str], context: str = "") -> None:
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
        where = f" in {context}" if context else ""
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        message = f"unknown frame {name!r}{where}{hint} Known frames: {', '.join(known)}"
        super().__init__(message)
        self.name = name
        self.message = message

    def __str__(self) -> str:
        return self.message


class Kinematics:
    """Forward kinematics of one robot model; owns a ``pin.Data``.

    Call :meth:`update` once per state, then query any number of frames with :meth:`point`.
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()
        self._ids: dict[str, int] = {}
        for i, frame in enumerate(model.frames):
            self._ids.setdefault(frame.name, i)
        self._names = list(self._ids)

    @property
    def frame_names(self) -> list[str]:
        """Names of all frames of the model, in model order."""
        return list(self._names)

    def frame_id(self, name: str) -> int:
        """Index of frame ``name``; raises :class:`UnknownFrameError` (a ``KeyError``) if unknown."""
        try:
            return self._ids[name]
        except KeyError:
            raise UnknownFrameError(name, self._names) from None

    def update(self, q: np.ndarray, qd: np.ndarray) -> None:
        """One Pinocchio pass at ``(q, q̇, q̈ = 0)``: joint placements, velocities, accelerations
        (so that classical accelerations equal ``J̇q̇``), joint Jacobians and frame placements."""
        model, data = self.model, self.data
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)

    def _fid(self, frame: str | int) -> int:
        return frame if isinstance(frame, int) else self.frame_id(frame)

    def point(self, frame: str | int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position ``p`` (3,), Jacobian ``J`` (3, nq) and curvature term ``J̇q̇`` (3,) of a frame origin,
        all in world coordinates, at the state of the last :meth:`update`."""
        fid = self._fid(frame)
        model, data = self.model, self.data
        p = data.oMf[fid].translation.copy()
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
        Jdqd = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear.copy()
        return p, J, Jdqd

    def position(self, frame: str | int) -> np.ndarray:
        """World position (3,) of a frame origin at the last :meth:`update`."""
        return self.data.oMf[self._fid(frame)].translation.copy()

    def placement(self, frame: str | int) -> pin.SE3:
        """World placement (rotation and translation) of a frame at the last :meth:`update`."""
        return pin.SE3(self.data.oMf[self._fid(frame)])
