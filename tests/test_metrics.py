"""The arc-length integral of path consistency on synthetic paths (Sec. IX-C)."""

from __future__ import annotations

import numpy as np
import pytest

from fabricctl.experiments.metrics import arc_length, arc_length_integral, consistency_table, distance_to_polyline


def curve(t: np.ndarray) -> np.ndarray:
    """A smooth 7-D configuration-space path."""
    return np.stack([np.sin(t + k) * (1 + 0.1 * k) for k in range(7)], axis=1)


def test_identical_paths_give_zero():
    P = curve(np.linspace(0, 2, 3000))
    assert arc_length_integral(P, P) == pytest.approx(0.0, abs=1e-9)


def test_a_path_offset_by_d_gives_d():
    s = np.linspace(0, 1, 2000)
    P = np.stack([s, np.zeros_like(s), np.zeros_like(s)], axis=1)
    for d in (0.01, 0.05, 0.3):
        Q = P + np.array([0.0, d, 0.0])
        assert arc_length_integral(P, Q) == pytest.approx(d, rel=1e-9)


def test_integral_is_independent_of_time_sampling():
    """Same geometric paths, sampled with different time laws and rates, give the same L."""
    u = np.linspace(0, 2, 4001)
    P_fast = curve(u)
    P_slow = curve(2 * np.linspace(0, 1, 9001) ** 2)  # uneven speed, more samples
    Q = curve(np.linspace(0, 2, 2500)) + 0.02 * np.sin(3 * curve(np.linspace(0, 2, 2500)))
    a, b = arc_length_integral(P_fast, Q), arc_length_integral(P_slow, Q)
    assert a > 0.005
    assert a == pytest.approx(b, rel=2e-3)
    # standing still (repeated samples at rest) adds nothing
    P_rest = np.concatenate([P_fast[:1].repeat(500, axis=0), P_fast, P_fast[-1:].repeat(800, axis=0)])
    assert arc_length_integral(P_rest, Q) == pytest.approx(a, rel=2e-3)


def test_distance_to_polyline_is_exact_on_segments_and_vertices():
    poly = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = np.array([[0.5, 0.2], [2.0, 0.5], [1.5, 1.5], [-1.0, 0.0]])
    np.testing.assert_allclose(distance_to_polyline(pts, poly), [0.2, 1.0, np.sqrt(0.5), 1.0])
    assert arc_length(poly) == pytest.approx(2.0)


def test_table_has_zero_diagonal_and_symmetrises():
    paths = [curve(np.linspace(0, 2, 1500)) + c for c in (0.0, 0.01, 0.03)]
    T = consistency_table(paths)
    assert np.allclose(np.diag(T), 0.0)
    assert T[0, 2] > T[0, 1] > 0
    S = consistency_table(paths, symmetric=True)
    np.testing.assert_allclose(S, S.T)
