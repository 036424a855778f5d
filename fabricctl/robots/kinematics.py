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

__all__ = ["FrameBatch", "Kinematics", "UnknownFrameError"]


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

    def batch(self, frames: list[str | int], offsets: np.ndarray | None = None) -> FrameBatch:
        """A :class:`FrameBatch` of the points ``o_k`` (``offsets`` (K, 3), frame coordinates; the frame origins
        if omitted) fixed in ``frames``, with its own ``pin.Data`` (one pass per step for all of them)."""
        return FrameBatch(self.model, [self._fid(f) for f in frames], offsets)


def _strided_placements(data: pin.Data, nframes: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Zero-copy views ``(nframes, 3)`` of every ``data.oMf[i].translation`` and ``(nframes, 3, 3)`` of every
    ``data.oMf[i].rotation``, if the SE3 vector is laid out with a constant stride (checked); ``None`` otherwise."""
    if nframes < 2:
        return None
    t0, r0 = data.oMf[0].translation, data.oMf[0].rotation
    a0 = t0.__array_interface__["data"][0]
    b0 = r0.__array_interface__["data"][0]
    stride = data.oMf[1].translation.__array_interface__["data"][0] - a0
    if stride <= 0 or t0.strides != (8,) or len(r0.strides) != 2:
        return None
    for i in range(nframes):
        if data.oMf[i].translation.__array_interface__["data"][0] != a0 + i * stride:
            return None
        if data.oMf[i].rotation.__array_interface__["data"][0] != b0 + i * stride:
            return None
    T = np.lib.stride_tricks.as_strided(t0, shape=(nframes, 3), strides=(stride, 8), writeable=False)
    R = np.lib.stride_tricks.as_strided(r0, shape=(nframes, 3, 3), strides=(stride, *r0.strides), writeable=False)
    return T, R


class FrameBatch:
    """Position ``P`` (K, 3), velocity ``V`` (K, 3), linear Jacobian ``J`` (K, 3, nv) and curvature term
    ``C = J̇q̇`` (K, 3) of K points ``p = t_f + R_f o`` fixed in robot frames (the frame origins for ``o = 0``)
    from one Pinocchio pass (world axes, as :meth:`Kinematics.point`).

    With the world joint Jacobians ``[J_v; J_ω]`` (``data.J``, spatial velocity at the world origin) and their
    time derivatives (``data.dJ``), a point ``p`` fixed to a body with supporting joints ``S`` has
    ``J_p = (J_v + J_ω × p)|_S`` (columnwise ``a × p``) and
    ``J̇_p q̇ = (J̇_v + J̇_ω × p)|_S q̇ + ω × ṗ`` with ``ω = J_ω|_S q̇``, ``ṗ = J_p q̇``: one compiled kernel
    (:func:`fabricctl.fabric.kernels.frame_points`) after Pinocchio's pass. ``P, V, J, C`` are arrays owned by
    the batch and overwritten by each :meth:`update`.
    """

    def __init__(self, model: pin.Model, frame_ids: list[int], offsets: np.ndarray | None = None) -> None:
        self.model = model
        self.data = model.createData()
        self.ids = np.array(frame_ids, dtype=np.int64)
        nv = model.nv
        K = len(frame_ids)
        mask = np.zeros((K, nv))
        for k, fid in enumerate(frame_ids):
            j = model.frames[fid].parentJoint
            for s in model.supports[j]:
                if s > 0:
                    jm = model.joints[s]
                    mask[k, jm.idx_v : jm.idx_v + jm.nv] = 1.0
        self._mask = mask
        self._K = K
        self._zero = np.zeros(nv)
        pin.computeJointJacobiansTimeVariation(model, self.data, pin.neutral(model), self._zero)
        pin.updateFramePlacements(model, self.data)
        self.offsets = np.zeros((K, 3)) if offsets is None else np.array(offsets, dtype=float).reshape(K, 3)
        self._has_offsets = bool(np.any(self.offsets))
        views = _strided_placements(self.data, model.nframes)
        self._T, self._R = (None, None) if views is None else views
        self._Jview = self.data.J
        self._dJview = self.data.dJ
        self._fids = [int(i) for i in frame_ids]
        self.P = np.zeros((K, 3))
        self.V = np.zeros((K, 3))
        self.J = np.zeros((K, 3, nv))
        self.C = np.zeros((K, 3))
        self._rows = np.arange(K, dtype=np.int64)
        self._Pw = np.zeros((K, 3))  # placements gathered here where the SE3 vector is not strided
        self._Rw = np.zeros((K, 3, 3))
        from fabricctl.fabric.kernels import frame_points  # numba: loaded when a batch is made, not on import

        self._frame_points = frame_points

    def update(self, q: np.ndarray, qd: np.ndarray) -> None:
        model, data = self.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        if self._T is not None:
            T, R, ids = self._T, self._R, self.ids
        else:
            for k, fid in enumerate(self._fids):
                self._Pw[k] = data.oMf[fid].translation
                self._Rw[k] = data.oMf[fid].rotation
            T, R, ids = self._Pw, self._Rw, self._rows
        self._frame_points(
            T, R, self.offsets, self._has_offsets, ids, self._Jview, self._dJview, self._mask, qd,
            self.P, self.V, self.J, self.C,
        )
