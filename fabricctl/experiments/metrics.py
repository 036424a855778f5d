"""Path metrics: arc length and the arc-length integral of path consistency (paper Sec. IX-C, Table I).

``L(P, Q) = (Σ ‖q̇_t‖Δt)⁻¹ Σ c(q_t, Q) ‖q̇_t‖Δt`` with ``c`` the distance of ``q_t`` to the polyline ``Q``.
Since ``‖q̇_t‖Δt`` is the arc-length element, ``L`` is the mean of ``c`` over ``P`` by arc length; it is computed
by resampling ``P`` at equal arc-length steps (which makes it independent of the time sampling) and measuring
exact point-to-segment distances to ``Q``.
"""

from __future__ import annotations

import numpy as np


def arc_length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def resample(path: np.ndarray, n: int) -> np.ndarray:
    """``n`` points at equal arc-length spacing along the polyline ``path`` (rows are points)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        return np.repeat(path[:1], n, axis=0)
    keep = np.concatenate([[True], seg > 0])
    s, pts = s[keep], path[keep]
    u = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(u, s, pts[:, k]) for k in range(path.shape[1])], axis=1)


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Exact distance of each point to the polyline (segments between consecutive rows)."""
    a, b = polyline[:-1], polyline[1:]
    if len(a) == 0:
        return np.linalg.norm(points - polyline[0], axis=1)
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    out = np.empty(len(points))
    for i in range(0, len(points), chunk):
        p = points[i : i + chunk, None, :]
        t = np.clip(np.einsum("nmk,mk->nm", p - a, ab) / ab2, 0.0, 1.0)
        d = p - (a + t[..., None] * ab)
        out[i : i + chunk] = np.sqrt(np.min(np.einsum("nmk,nmk->nm", d, d), axis=1))
    return out


def arc_length_integral(P: np.ndarray, Q: np.ndarray, samples: int = 2000) -> float:
    """``L(P, Q)``: mean distance of path ``P`` to path ``Q`` per unit arc length of ``P``."""
    if arc_length(P) <= 0.0:
        return float(distance_to_polyline(P[:1], Q)[0])
    return float(np.mean(distance_to_polyline(resample(P, samples), resample(Q, samples))))


def consistency_table(paths: list[np.ndarray], symmetric: bool = False) -> np.ndarray:
    """``T[i, j] = L(P_i, P_j)``; with ``symmetric`` the mean ``½(L(P_i, P_j) + L(P_j, P_i))``."""
    n = len(paths)
    T = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j:
                T[i, j] = arc_length_integral(paths[i], paths[j])
    return 0.5 * (T + T.T) if symmetric else T


def mean_table(paths: dict[str, list[np.ndarray]], symmetric: bool = False) -> tuple[np.ndarray, dict[str, list]]:
    """Mean over problems of their ``consistency_table`` (one list of paths, one per speed, per problem), and
    each problem's table."""
    per = {pid: consistency_table(ps, symmetric) for pid, ps in paths.items()}
    return np.mean(list(per.values()), axis=0), {pid: t.tolist() for pid, t in per.items()}
