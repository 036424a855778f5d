"""The minimum clearance of a run, exact on every MuJoCo step at the cost of a few distance queries.

The clearance of a state is ``c = min_{a,b} δ_ab``, ``δ_ab`` MuJoCo's ``mj_geomDistance`` (signed, exact for
primitives, GJK on convex hulls for meshes) between a system geom ``a`` and a scene geom ``b`` of the run's world,
over the pairs MuJoCo collides (``a`` not welded to the world; ``contype``/``conaffinity`` as MuJoCo's filter); the
run's minimum is ``m_T = min(D, minₜ cₜ)``, ``D`` the scene's ``success.clearance_range``. Robot self-pairs count
through MuJoCo's contacts only (``Simulation.clearance_now``).

Every pair keeps a lower bound ``L_ab ≤ δ_ab``: its exact distance when last computed, lowered at every step by how
far the geom ``a`` can have moved, ``‖Δx‖ + ‖R' − R‖₂ r_a = ‖Δx‖ + √(3 − tr(R'ᵀR)) r_a`` (``x``, ``R`` the geom's
frame, ``r_a`` its bounding radius), and by as much again for a scene geom that moves (a mocap body: a moving
obstacle). A pair is computed again only when ``L_ab`` falls below
the minimum so far ``m``: a state closer than ``m`` has its closest pair computed, so the minimum is exact (by
induction over the steps), while pairs that are far, or still, cost nothing.

MuJoCo's collision pipeline with ``gap`` (inactive contacts) is not used for this: its box–box collider misses pairs
2–3 cm apart, and its box–box and box–mesh distances are off by up to 1.9 mm within 2 cm and 2.4 cm within 10 cm
(MuJoCo 4.1, 1,061 states of cubby runs); it remains the judge of contacts.
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np


@numba.njit(cache=True)
def _advance(xpos, xmat, own, radius, prev_pos, prev_mat, lower, bound, out):  # pragma: no cover - numba
    """Lower ``lower[i, j]`` by geom ``own[i]``'s largest displacement since the last call; write the flat indices
    of the pairs with ``lower < bound`` into ``out`` and return how many."""
    n = 0
    cols = lower.shape[1]
    for i in range(own.shape[0]):
        g = own[i]
        dx = 0.0
        tr = 0.0
        for k in range(3):
            e = xpos[g, k] - prev_pos[i, k]
            dx += e * e
            prev_pos[i, k] = xpos[g, k]
        for k in range(9):
            tr += xmat[g, k] * prev_mat[i, k]
            prev_mat[i, k] = xmat[g, k]
        move = np.sqrt(dx) + np.sqrt(max(0.0, 3.0 - tr)) * radius[i]
        for j in range(cols):
            lower[i, j] -= move
            if lower[i, j] < bound:
                out[n] = i * cols + j
                n += 1
    return n


class ClearanceMonitor:
    """Tracks ``m``, the minimum clearance so far, between a system's geoms and the scene geoms of one run."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scene_geoms: list[int], clearance_range: float):
        self.model, self.data, self.range = model, data, clearance_range
        scene = set(scene_geoms)
        self.scene_all = np.array(sorted(scene), dtype=np.int64)
        own = [g for g in range(model.ngeom) if g not in scene and model.body_weldid[model.geom_bodyid[g]] != 0]
        self.own = np.array([g for g in own if self._pairs(np.array([g]), self.scene_all).any()], dtype=np.int64)
        self.radius = model.geom_rbound[self.own].copy()
        self._prev_pos = np.zeros((len(self.own), 3))
        self._prev_mat = np.zeros((len(self.own), 9))
        self._out = np.zeros(len(self.own) * max(1, len(scene)), dtype=np.int64)
        self.start()

    def start(self) -> None:
        """A new run in the current world (the scene geoms that collide): every pair is computed at the first
        :meth:`update`."""
        pairs = self._pairs(self.own, self.scene_all)
        self.scene = self.scene_all[pairs.any(axis=0)]
        self._own_ids, self._scene_ids = self.own.tolist(), self.scene.tolist()
        self.lower = np.where(pairs[:, pairs.any(axis=0)], -np.inf, np.inf)  # +inf: a pair MuJoCo never collides
        self.minimum = self.range
        mocap = self.model.body_mocapid[self.model.geom_bodyid[self.scene]] >= 0
        self._moving = np.flatnonzero(mocap)  # columns of the scene geoms that move
        self._moving_pose = None

    def _pairs(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``[i, j]``: geoms ``a[i]`` and ``b[j]`` collide, ``(contype_a & conaffinity_b) | (contype_b &
        conaffinity_a) ≠ 0`` (MuJoCo's bitmask filter, with the run's conaffinities)."""
        ct, ca = self.model.geom_contype, self.model.geom_conaffinity
        return ((ct[a][:, None] & ca[b][None, :]) | (ct[b][None, :] & ca[a][:, None])) != 0

    def update(self) -> float:
        """The clearance of the current state (``mj_kinematics`` done) if it is below the minimum so far, else
        that minimum; lowers the minimum."""
        d = self.data
        if self._moving.size:
            self._lower_moving()
        n = _advance(d.geom_xpos, d.geom_xmat, self.own, self.radius, self._prev_pos, self._prev_mat, self.lower,
                     self.minimum, self._out)
        if n:
            best, cols, lower, distance = self.range, self.lower.shape[1], self.lower, mujoco.mj_geomDistance
            own, scene = self._own_ids, self._scene_ids
            for k in self._out[:n].tolist():
                i, j = divmod(k, cols)
                dist = distance(self.model, d, own[i], scene[j], self.range, None)
                lower[i, j] = dist
                best = min(best, dist)
            self.minimum = min(self.minimum, best)
        return self.minimum

    def _lower_moving(self) -> None:
        """Lower the pairs of the moving scene geoms by their own displacement since the last update."""
        g = self.scene[self._moving]
        pos, mat = self.data.geom_xpos[g].copy(), self.data.geom_xmat[g].copy()
        if self._moving_pose is not None:
            p0, m0 = self._moving_pose
            tr = np.einsum("gk,gk->g", mat, m0)
            move = np.linalg.norm(pos - p0, axis=1) + np.sqrt(np.maximum(0.0, 3.0 - tr)) * self.model.geom_rbound[g]
            self.lower[:, self._moving] -= move[None, :]
        self._moving_pose = (pos, mat)
