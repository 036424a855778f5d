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

    def batch(self, frames: list[str | int], arrays: bool = False) -> FrameBatch:
        """A :class:`FrameBatch` of ``frames`` with its own ``pin.Data`` (one pass per step for all of them);
        ``arrays`` forces stacked ``(K, …)`` arrays even for a few frames."""
        return FrameBatch(self.model, [self._fid(f) for f in frames], arrays)


def _strided_translations(data: pin.Data, nframes: int) -> np.ndarray | None:
    """A zero-copy ``(nframes, 3)`` view of every ``data.oMf[i].translation``, if the SE3 vector is laid out
    with a constant stride (checked); ``None`` otherwise."""
    if nframes < 2:
        return None
    t0 = data.oMf[0].translation
    a0 = t0.__array_interface__["data"][0]
    stride = data.oMf[1].translation.__array_interface__["data"][0] - a0
    if stride <= 0 or t0.strides != (8,):
        return None
    for i in range(nframes):
        if data.oMf[i].translation.__array_interface__["data"][0] != a0 + i * stride:
            return None
    return np.lib.stride_tricks.as_strided(t0, shape=(nframes, 3), strides=(stride, 8), writeable=False)


class FrameBatch:
    """Position ``P`` (K, 3), velocity ``V`` (K, 3), linear Jacobian ``J`` (K, 3, nv) and curvature term
    ``C = J̇q̇`` (K, 3) of K frame origins from one Pinocchio pass (world axes, as :meth:`Kinematics.point`).

    With the world joint Jacobians ``[J_v; J_ω]`` (``data.J``, spatial velocity at the world origin) and their
    time derivatives (``data.dJ``), a point ``p`` fixed to a body with supporting joints ``S`` has
    ``J_p = (J_v + J_ω × p)|_S`` (columnwise ``a × p``) and
    ``J̇_p q̇ = (J̇_v + J̇_ω × p)|_S q̇ + ω × ṗ`` with ``ω = J_ω|_S q̇``, ``ṗ = J_p q̇``.
    """

    SMALL = 3
    """Up to this many frames, Pinocchio's own frame Jacobians (``J`` and ``J̇`` in local-world-aligned axes,
    ``J̇q̇`` the classical acceleration) are cheaper than the array formulation."""

    def __init__(self, model: pin.Model, frame_ids: list[int], arrays: bool = False) -> None:
        self.model = model
        self.data = model.createData()
        self.ids = np.array(frame_ids, dtype=int)
        nv = model.nv
        K = len(frame_ids)
        mask = np.zeros((K, 1, nv))
        for k, fid in enumerate(frame_ids):
            j = model.frames[fid].parentJoint
            for s in model.supports[j]:
                if s > 0:
                    jm = model.joints[s]
                    mask[k, 0, jm.idx_v : jm.idx_v + jm.nv] = 1.0
        self._mask2 = np.concatenate([mask, mask], axis=2)  # (K, 1, 2nv)
        self._maskw = mask[:, 0, :]  # (K, nv)
        # a × p = E(p) a with E(p) = [[0, p2, -p1], [-p2, 0, p0], [p1, -p0, 0]], linear in p: vec(E(p)) = p @ _LIFT
        self._mask = np.ascontiguousarray(self._mask2)
        self._K = K
        self._zero = np.zeros(nv)
        pin.computeJointJacobiansTimeVariation(model, self.data, pin.neutral(model), self._zero)
        pin.updateFramePlacements(model, self.data)
        self._T = _strided_translations(self.data, model.nframes)
        self._Jview = self.data.J
        self._dJview = self.data.dJ
        self._JwT = self._Jview[3:].T
        self.P = self.V = self.J = self.C = None
        self._small = K <= self.SMALL and not arrays
        self._fids = [int(i) for i in frame_ids]
        self._tviews = [self.data.oMf[i].translation for i in self._fids]

    def update(self, q: np.ndarray, qd: np.ndarray) -> None:
        model, data = self.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        if self._small:
            Js, Cs, Vs = [], [], []
            for fid in self._fids:
                pin.updateFramePlacement(model, data, fid)
                J = pin.getFrameJacobian(model, data, fid, _LWA)[:3]
                Js.append(J)
                Vs.append(J @ qd)
                Cs.append(pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)[:3] @ qd)
            self.P, self.V, self.J, self.C = self._tviews, Vs, Js, Cs
            return
        pin.updateFramePlacements(model, data)
        if self._T is not None:
            P = self._T[self.ids]
        else:
            P = np.array([data.oMf[int(i)].translation for i in self.ids])
        K, nv = self._K, model.nv
        JJ = np.concatenate((self._Jview, self._dJview), axis=1)  # (6, 2nv): [J | J̇]
        E = (P @ _LIFT).reshape(3 * K, 3)
        # (K, 3, 2nv): [J_p | J̇_v + J̇_ω × p], masked to the supporting joints
        A = ((E @ JJ[3:]).reshape(K, 3, 2 * nv) + JJ[:3]) * self._mask
        JV = (A.reshape(6 * K, nv) @ qd).reshape(K, 3, 2)  # ṗ and the J̇ part of J̇q̇
        V = JV[:, :, 0]
        w = (self._maskw * qd) @ self._JwT  # (K, 3) angular velocities
        C = JV[:, :, 1] + (w[:, :, None] * V[:, None, :]).reshape(K, 9) @ _EPS
        self.P, self.V, self.J, self.C = P, V, A[:, :, :nv], C


# vec(E(p)) = p @ _LIFT (row-major 3 × 3), so that E(p) a = a × p
_LIFT = np.zeros((3, 9))
_PERM = ((0, 1, 2, 1.0), (0, 2, 1, -1.0), (1, 0, 2, -1.0), (1, 2, 0, 1.0), (2, 0, 1, 1.0), (2, 1, 0, -1.0))
for _i, _j, _k, _s in _PERM:
    _LIFT[_k, 3 * _i + _j] = _s
# (w ⊗ v) @ _EPS = w × v
_EPS = np.zeros((9, 3))
for _i, _j, _k, _s in _PERM:  # ε_ijk
    _EPS[3 * _i + _j, _k] = _s

_LWA = pin.LOCAL_WORLD_ALIGNED
