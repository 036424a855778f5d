"""The planner-guided way-point layer (issue 24): RRT-Connect paths, the path attractor, and the layer on a Panda."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabricctl.planner import RRTConnect, plan_path
from fabricctl.terms.planned_path import PathCarrot

ROOT = Path(__file__).resolve().parents[1]


def _wall_with_a_gap(q: np.ndarray) -> float:
    """Distance of a point in the plane to a wall ``|x| ≤ 0.1`` with a gap ``0.65 < y < 0.95`` (two boxes;
    negative inside one)."""
    out = np.inf
    for lo, hi in (((-0.1, -2.0), (0.1, 0.65)), ((-0.1, 0.95), (0.1, 2.0))):
        c, h = (np.add(lo, hi)) / 2, (np.subtract(hi, lo)) / 2
        d = np.abs(q - c) - h
        out = min(out, float(np.linalg.norm(np.maximum(d, 0.0)) + min(d.max(), 0.0)))
    return out


def test_rrt_connect_finds_a_valid_dense_path_through_a_gap_reproducibly():
    lower, upper = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    start, goal = np.array([-0.6, -0.5]), np.array([0.6, -0.5])
    planner = RRTConnect(lambda q: _wall_with_a_gap(q) >= 0.0, lower, upper, step=0.02, seed=3)
    path = planner.solve(start, goal)
    assert path is not None
    np.testing.assert_array_equal(path[0], start)
    np.testing.assert_array_equal(path[-1], goal)
    assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) <= 0.02 + 1e-12)
    assert all(_wall_with_a_gap(q) >= 0.0 for q in path)
    assert np.any(path[:, 1] > 0.65)  # through the gap: the straight line is blocked
    again = RRTConnect(lambda q: _wall_with_a_gap(q) >= 0.0, lower, upper, step=0.02, seed=3).solve(start, goal)
    np.testing.assert_array_equal(path, again)


def test_no_path_through_a_closed_wall_within_the_node_budget():
    closed = lambda q: abs(q[0]) > 0.1  # noqa: E731
    planner = RRTConnect(closed, np.array([-1.0, -1.0]), np.array([1.0, 1.0]), max_nodes=300)
    assert planner.solve(np.array([-0.5, 0.0]), np.array([0.5, 0.0])) is None


def test_plan_path_takes_the_nearest_clear_goal_and_leaves_a_start_as_clear_as_it_is():
    clearance = lambda q: _wall_with_a_gap(q)  # noqa: E731
    start = np.array([-0.12, -0.5])  # 2 cm from the wall: less than the 5 cm asked for
    goals = [np.array([0.9, 0.9]), np.array([0.5, -0.5]), np.array([0.11, -0.5])]  # the last is too close
    plan = plan_path(clearance, start, goals, np.array([-1.0, -1.0]), np.array([1.0, 1.0]), 0.05)
    assert plan.path is not None and plan.note == ""
    np.testing.assert_array_equal(plan.goal, goals[1])
    assert all(clearance(q) >= 0.02 - 1e-12 for q in plan.path)  # the start's clearance, no less
    assert plan_path(clearance, start, [], np.array([-1.0, -1.0]), np.array([1.0, 1.0]), 0.05).path is None


def test_the_path_attractor_pulls_ahead_along_the_path_and_fades_at_its_end():
    carrot = PathCarrot(2, lookahead=0.2, release=0.1)
    q = np.array([0.3, 0.1])
    assert carrot.carrot(q) == (pytest.approx(q), 0.0)  # no path: x = 0
    x, J, _ = carrot(q, np.zeros(2))
    assert np.all(x == 0) and np.all(J == 0)
    from fabricctl.planner import Plan

    path = np.column_stack([np.linspace(0.0, 1.0, 101), np.zeros(101)])
    carrot.follow(Plan(path, path[-1], 0.0, 0))
    c, w = carrot.carrot(np.array([0.3, 0.05]))
    np.testing.assert_allclose(c, [0.5, 0.0], atol=1e-12)  # 0.2 past the nearest path point (0.3, 0)
    assert w == 1.0
    c, w = carrot.carrot(np.array([0.95, 0.0]))
    np.testing.assert_allclose(c, [1.0, 0.0])  # the end, no further
    assert w == pytest.approx(0.25, rel=2e-3)  # (0.05/0.1)²: fading over the last 0.1 (the soft nearest segment
    # averages the neighbours' projections, one-sided at the path's end: 1 mm of progress)


def test_the_path_attractor_moves_continuously_with_the_configuration():
    """The carrot follows the point of the path polyline nearest ``q`` (projected on its segments), not the nearest
    vertex or the nearest segment, so ``c(q)`` is Lipschitz in ``q`` along a sweep across a coarse path (the nearest
    vertex jumped a whole segment, 0.25 rad, and the nearest segment 0.02 rad on the inside of a bend, between
    neighbouring configurations 10⁻⁴ rad apart: steps in the force)."""
    from fabricctl.planner import Plan

    path = np.array([[0.0, 0.0], [0.25, 0.0], [0.5, 0.1], [0.75, 0.1], [1.0, 0.3]])
    carrot = PathCarrot(2, lookahead=0.2, release=0.3)
    carrot.follow(Plan(path, path[-1], 0.0, 0))
    qs = np.column_stack([np.linspace(-0.1, 1.1, 12001), np.full(12001, 0.05)])
    cs, ws = zip(*(carrot.carrot(q) for q in qs), strict=True)
    step = np.linalg.norm(np.diff(np.array(cs), axis=0), axis=1)
    assert step.max() < 2e-3, step.max()  # Δq = 10⁻⁴ rad: a slope below 20
    assert np.abs(np.diff(ws)).max() < 2e-3
    f = (0.125 + 0.2 - 0.25) / np.hypot(0.25, 0.1)  # (0.125, 0.02) projects to s = 0.125; 0.2 on: segment 2
    np.testing.assert_allclose(carrot.carrot(np.array([0.125, 0.02]))[0], [0.25 + f * 0.25, f * 0.1], atol=1e-12)


def test_the_planner_layer_plans_a_valid_path_at_the_start_of_a_reference_and_follows_it():
    """A Panda behind a box: the layer plans when the reference starts, every path point keeps the clearance the
    plan asks for, and the reference starts along the path (the path attractor pulls towards its carrot)."""
    import fabricctl

    box = {"type": "box", "center": [0.45, 0.0, 0.45], "size": [0.1, 0.6, 0.3]}
    ctl = fabricctl.Controller.from_files(ROOT / "behaviors" / "franka" / "generic_planned.yaml",
                                          ROOT / "behaviors" / "robots" / "panda.yaml", goal=[0.6, 0.0, 0.3],
                                          obstacles=[box])  # fmt: skip
    carrot = next(n.map for n in ctl.fabric.tree.nodes() if isinstance(n.map, PathCarrot))
    assert carrot.result is None  # compiling plans nothing
    q0 = np.array(ctl.robot.description.default_configuration)
    ref = ctl.reference(q0)
    plan = carrot.result
    assert plan is not None and plan.path is not None, plan
    np.testing.assert_array_equal(plan.path[0], q0)
    term = ctl.fabric.tree.node("path/path").terms[0]
    q = ref.at(np.array([0.5]))[0][0]  # (the jerk-limited clock ramps up from σ_min at the start)
    d = np.linalg.norm(plan.path - q, axis=1)
    assert d.min() < 0.05 and int(np.argmin(d)) > 0  # on the path and moved along it
    assert term.role == "forcing"
