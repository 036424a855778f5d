"""Goal and obstacles as runtime inputs of a compiled fabric (``Fabric.set_goal``, ``Fabric.set_obstacle_pose``):
after an update the plan's and the tree's channels and accelerations equal, bit for bit, those of a fabric
compiled with that goal or world, and no kernel is compiled again."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_plan import GOAL_QUAT, READY, _shelf, _states, generic_fabric, generic_world, runtime

from fabricctl.compile import compile_fabric
from fabricctl.config.load import load_behavior
from fabricctl.fabric import kernels
from fabricctl.geometry import quat_matrix

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def franka():
    return runtime("franka_cubbies.yaml")


def same(a, b, states) -> None:
    """Plan and tree of ``a`` equal those of ``b`` bit for bit at ``states``."""
    for q, qd in states:
        for x, y in zip(a.plan.channels(q, qd)._parts(), b.plan.channels(q, qd)._parts(), strict=True):
            assert np.array_equal(x.dense(), y.dense()) and np.array_equal(x.f, y.f)
        assert np.array_equal(a.accel(q, qd), b.accel(q, qd))
        assert a.goal_distance() == b.goal_distance()
        assert np.array_equal(a.reference_accel(q, qd), b.reference_accel(q, qd))
        assert a.goal_distance() == b.goal_distance()


def _signatures() -> int:
    blocks = (kernels.iso_block, kernels.box_block, kernels.limit_block, kernels.prim_block)
    return sum(len(k.signatures) for k in blocks)


@pytest.fixture(scope="module")
def world():
    rng = np.random.default_rng(3)
    boxes, solids = generic_world(rng, 6, 6)
    return boxes, [*solids, _shelf([0.5, 0.0, 0.25])]


def test_set_goal_equals_compiling_with_that_goal(franka, world):
    boxes, solids = world
    f = generic_fabric(franka, boxes, solids)
    goal, quat = np.array([0.45, -0.2, 0.6]), (0.5, 0.5, 0.5, 0.5)
    g = generic_fabric(franka, boxes, solids, goal, quat)
    states = _states(g, np.random.default_rng(1), READY, 6)
    assert not np.array_equal(f.accel(*states[0]), g.accel(*states[0]))
    before = _signatures()
    f.set_goal(goal, quat_matrix(quat))
    same(f, g, states)
    assert _signatures() == before  # no new numba compilation
    f.set_goal(goal)  # the rotation is kept
    same(f, g, states)


def test_set_goal_on_the_cubby_fabric(franka):
    """Postures weighted by the goal's region and the cubby attraction follow the goal (its cubby stays)."""
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    problem = franka.cubby_problem("front_top_left", "right_low")
    cubby = franka.cubbies[problem.goal_cubby]
    target = np.array(problem.target, dtype=float)

    def build(goal):
        return compile_fabric(b, franka.system, goal, [], None, franka.boxes, list(franka.cubbies.values()), cubby,
                              fast=True)

    moved = target + np.array([0.0, 0.03, -0.02])
    f, g = build(target), build(moved)
    rng = np.random.default_rng(2)
    states = [(np.array(problem.start) + rng.normal(scale=0.05, size=7), rng.normal(size=7)) for _ in range(5)]
    assert not np.array_equal(f.accel(*states[0]), g.accel(*states[0]))
    f.set_goal(moved)
    same(f, g, states)


def _cubby_fabric(franka, goal=None):
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    problem = franka.cubby_problem("front_top_left", "right_low")
    target = np.array(problem.target, dtype=float) if goal is None else goal
    return compile_fabric(b, franka.system, target, [], None, franka.boxes, list(franka.cubbies.values()),
                          franka.cubbies[problem.goal_cubby], fast=True)  # fmt: skip


def kernel_arrays(plan) -> list[np.ndarray]:
    """Every parameter array the plan's blocks hand their kernels, in block order, and the goal space's origin."""
    out = []
    for blk in plan._blocks:
        out += [a for a in (blk.kernel if isinstance(blk.kernel, tuple) else ()) if isinstance(a, np.ndarray)]
        out += [v for k, v in vars(blk).items() if isinstance(v, np.ndarray) and not k.startswith("_")]
    return [*out, *([] if plan._goal[1] is None else [plan._goal[1]])]


@pytest.mark.parametrize("behavior", ["cubbies", "generic pose"])
def test_a_goal_update_rewrites_every_goal_parameter_of_the_plan(franka, world, behavior):
    """``Plan.refresh_goal`` rewrites only the rows of the maps and terms the goal writers declare
    (``Inputs.on_goal``): after ``set_goal`` every array the kernels read equals, bit for bit, the one a compile with
    that goal builds, so a goal-dependent parameter left undeclared or not re-read fails here even where no sampled
    state would show it. The two behaviours hold every term type with a goal writer (attraction, the region-weighted
    postures, the cubby attraction, the goal bearing; the orientation attraction and the approach of a pose goal)."""
    start, moved, quat = np.array([0.5, 0.25, 0.45]), np.array([0.42, -0.18, 0.55]), (0.5, 0.5, 0.5, 0.5)
    if behavior == "cubbies":
        start = np.array(franka.cubby_problem("front_top_left", "right_low").target, dtype=float)
        moved = start + np.array([0.0, 0.03, -0.02])

        def build(goal, rotation=None):
            return _cubby_fabric(franka, goal)
    else:
        boxes, solids = world

        def build(goal, rotation=GOAL_QUAT):
            return generic_fabric(franka, boxes, solids, goal, rotation)

    f = build(start)
    for goal, rotation in ((moved, quat), (start, GOAL_QUAT)):  # away and back: every declared row is rewritten
        fresh = build(goal, rotation)
        a, b = kernel_arrays(f.plan), kernel_arrays(fresh.plan)
        assert len(a) == len(b) and not all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
        f.set_goal(goal, None if behavior == "cubbies" else quat_matrix(rotation))
        for k, (x, y) in enumerate(zip(kernel_arrays(f.plan), b, strict=True)):
            assert np.array_equal(x, y), f"kernel array {k} is stale after set_goal"


def test_the_plan_refuses_a_goal_change_it_would_not_reread(franka):
    """A map or term declared goal-dependent that the plan bakes into a kernel's arrays without re-reading it at a
    goal update (here a sphere–box barrier's term) makes the tree evaluate the fabric instead (``NotPlannable``)."""
    from fabricctl.fabric.plan import NotPlannable, build_plan

    f = _cubby_fabric(franka)
    boxes = next(c for c in f.tree.root.children if type(c.map).plan_role == "boxes")
    build_plan(f.tree, f.law, f.goal_space, f.inputs.goal_changes)
    with pytest.raises(NotPlannable, match="would not re-read"):
        build_plan(f.tree, f.law, f.goal_space, [*f.inputs.goal_changes, boxes.terms[0]])


@pytest.mark.parametrize("which", ["box", "sphere", "cylinder", "capsule", "mesh"])
def test_set_obstacle_pose_equals_compiling_that_world(franka, world, which):
    boxes, solids = world
    index = {"box": 2, "sphere": len(boxes), "cylinder": len(boxes) + 1, "capsule": len(boxes) + 2,
             "mesh": len(boxes) + len(solids) - 1}[which]  # fmt: skip
    assert which == "box" or solids[index - len(boxes)].kind == which
    shift, quat = np.array([0.05, -0.04, 0.03]), (0.9238795, 0.0, 0.3826834, 0.0)
    moved_boxes, moved_solids = list(boxes), list(solids)
    if which == "box":
        moved_boxes[2] = replace(boxes[2], center=boxes[2].center + shift, quat=quat)
        obstacle = moved_boxes[2]
    else:
        i = index - len(boxes)
        moved_solids[i] = replace(solids[i], center=solids[i].center + shift, quat=quat)
        obstacle = moved_solids[i]
    f = generic_fabric(franka, boxes, solids)
    g = generic_fabric(franka, moved_boxes, moved_solids)
    states = _states(g, np.random.default_rng(4), READY, 6)
    assert not all(np.array_equal(f.accel(q, qd), g.accel(q, qd)) for q, qd in states)
    before = _signatures()
    f.set_obstacle_pose(index, obstacle.center, obstacle.rotation())
    same(f, g, states)
    assert _signatures() == before
    c, R = f.obstacle_pose(index)
    assert np.array_equal(c, obstacle.center) and np.array_equal(R, obstacle.rotation())


def test_bad_updates_are_clear_errors(franka, world):
    boxes, solids = world
    f = generic_fabric(franka, boxes, solids)
    with pytest.raises(ValueError, match="3 finite values"):
        f.set_goal([0.1, 0.2])
    with pytest.raises(ValueError, match="finite"):
        f.set_goal([0.1, np.nan, 0.2])
    with pytest.raises(ValueError, match="orthonormal"):
        f.set_goal([0.1, 0.2, 0.3], np.ones((3, 3)))
    with pytest.raises(IndexError, match="out of range"):
        f.set_obstacle_pose(len(boxes) + len(solids), [0.0, 0.0, 0.0])
    b = load_behavior(ROOT / "behaviors/franka/generic.yaml").config
    position_only = compile_fabric(b, franka.system, np.array([0.5, 0.0, 0.5]), [], None, boxes, [], None, fast=True)
    with pytest.raises(ValueError, match="position goal"):
        position_only.set_goal([0.5, 0.0, 0.5], np.eye(3))


def test_set_obstacle_pose_moves_a_circle():
    """A particle fabric's circle (indices after the boxes and solids) moved at runtime equals the fabric
    compiled with it there (the scene has one circle, index 0)."""
    from test_plan import fabric_for

    rt = runtime("particles.yaml")
    b = load_behavior(ROOT / "behaviors/particles/geometric_gated_vd2.yaml").config
    problem = rt.problems()[0]
    moved = list(rt.circles)
    moved[0] = (moved[0][0] + np.array([0.3, -0.2]), moved[0][1])
    f = fabric_for(rt, b, problem)
    rt.circles, circles = moved, rt.circles
    try:
        g = fabric_for(rt, b, problem)
    finally:
        rt.circles = circles
    states = [(np.array([2.5, -1.0 + 0.3 * i]), np.array([-1.0, 0.2 * i])) for i in range(4)]
    assert not all(np.array_equal(f.accel(q, qd), g.accel(q, qd)) for q, qd in states)
    f.set_obstacle_pose(0, moved[0][0])
    same(f, g, states)
