"""The ``goal_bearing`` term (layer 1): its target is the goal's bearing in the base joint's frame under any base
pose, kept inside the joint's limits; its dead-band potential is flat within its width and pulls the base joint
alone beyond it; and it turns the stall class of issue 21 — a left↔right crossing from a moved base that leaned over the
robot's own head into joint 2's and joint 6's limits — into a success (``set_goal`` is covered with every term
by ``tests/test_inputs.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabricctl.compile import CompileContext, RobotSystem
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.start_check import _is_barrier
from fabricctl.experiments.sweep import SweepJob, Worker
from fabricctl.fabric.tree import TransformTree
from fabricctl.robots.description import load_robot
from fabricctl.terms import REGISTRY
from fabricctl.terms.shapes import Deadband

ROOT = Path(__file__).resolve().parents[1]
BASE = (0.12, -0.05, 0.4)


def _placed(goal, params=None, base=BASE):
    robot = load_robot(ROOT / "behaviors/robots/panda.yaml", base_pose=base)
    tree = TransformTree(robot.nq)
    system = RobotSystem(robot)
    tree.prepare = system.prepare
    ctx = CompileContext(tree, system, np.array(goal, dtype=float), [])
    kind = REGISTRY["goal_bearing"]()
    placements = kind.place(kind.Params.model_validate(params or {}), ctx, "bearing", "1", "forcing", "geometric")
    for p in placements:
        tree.add_term(p.space, p.term)
    return robot, tree, placements


@pytest.mark.parametrize("angle", [-2.0, -0.7, 0.0, 1.1, 2.4])
def test_target_is_the_goal_bearing_in_the_base_frame(angle):
    x, y, yaw = BASE
    goal = [x + 0.5 * np.cos(yaw + angle), y + 0.5 * np.sin(yaw + angle), 0.6]
    robot, tree, (placement,) = _placed(goal)
    target = tree.node(placement.space).map.limit
    lo, hi = robot.lower[0] + 0.2, robot.upper[0] - 0.2
    assert target == pytest.approx(np.clip(angle, lo, hi), abs=1e-9)


@pytest.mark.parametrize("angle", [3.0, -3.0])
def test_a_goal_behind_the_robot_is_kept_inside_the_limits(angle):
    x, y, yaw = BASE
    robot, tree, (placement,) = _placed([x + 0.5 * np.cos(yaw + angle), y + 0.5 * np.sin(yaw + angle), 0.5])
    limit = robot.upper[0] - 0.2 if angle > 0 else robot.lower[0] + 0.2
    assert tree.node(placement.space).map.limit == pytest.approx(limit)


def test_deadband_is_flat_within_its_width_and_pulls_with_k_beyond():
    shape = Deadband(10.0, 10.0, 1.0)
    x = np.linspace(-3.0, 3.0, 601)
    f, df = shape.elementwise(x)
    h = 1e-6
    fd = (shape.elementwise(x + h)[0] - shape.elementwise(x - h)[0]) / (2 * h)
    np.testing.assert_allclose(df, fd, rtol=1e-6, atol=1e-6)  # the slope is the derivative of the value
    np.testing.assert_allclose(df, -df[::-1], atol=1e-12)  # odd: a pull toward the band from either side
    inside = np.abs(x) < 1.0
    assert np.all(np.abs(df[inside]) <= 10.0 * np.exp(-10.0 * (1.0 - np.abs(x[inside]))) + 1e-12)
    assert np.all(np.abs(df[np.abs(x) > 1.5]) > 9.9) and np.all(df[x > 0] >= 0)


def test_forcing_pulls_only_the_base_joint_toward_the_band():
    """The root forcing is ``M ψ'(q_1 − θ*) e_1`` (``M = 2λ``, the Finsler energy ``λ ẋ²``): the base joint alone,
    toward the bearing beyond the band, nothing within it."""
    robot, tree, (placement,) = _placed([0.1, 0.5, 0.6])
    target = tree.node(placement.space).map.limit
    for offset, pulled in ((2.5, True), (-1.8, True), (0.3, False)):
        q = np.array(robot.default_configuration)
        q[0] = target + offset
        f = tree.evaluate(q, np.zeros(robot.nq)).forcing.f
        expected = 2.0 * 1.0 * Deadband(10.0, 10.0, 1.0).elementwise(np.array([offset]))[1][0]
        assert f[0] == pytest.approx(expected, rel=1e-12) and np.all(f[1:] == 0.0)
        assert (abs(f[0]) > 19.0) if pulled else (abs(f[0]) < 0.02)
    assert not _is_barrier(placement.term)  # a start far from the bearing is not reported as inside a margin


def test_a_point_system_is_a_clear_error():
    from fabricctl.compile import PointSystem

    ctx = CompileContext(TransformTree(2), PointSystem(2), np.array([1.0, 0.0]), [])
    kind = REGISTRY["goal_bearing"]()
    with pytest.raises(ValueError, match="needs a robot system"):
        kind.place(kind.Params(), ctx, "bearing", "1", "forcing", "geometric")


def test_turns_a_crossing_that_stalled_over_the_robots_head():
    """Robust family v001 (base moved 12 cm forward): from inside ``right_high`` to ``left_high``, the side cubbies
    just behind the shoulder. Without the term the straight pull carries the tool over the robot's head, where
    joints 2 and 6 reach their limits and it stalls 0.3 m short; with it the base joint turns toward the goal."""
    scene = ROOT / "scenes/franka_cubbies.yaml"
    cfg, _ = load_scene(scene)
    cubbies = list(SceneRuntime.build(cfg, scene.parent).cubbies)
    pid = "v001:right_high->left_high@dx=0.1215,dy=-0.0206,dth=-0.0535"
    (sp,) = [p for p in resolve_split(cfg, "robust", cubbies) if p.id == pid]
    outcome = {}
    for name, sets in (("with", []), ("without", ["disable=[bearing]"])):
        behavior = load_behavior(ROOT / "behaviors/franka/cubbies.yaml", sets).config
        short = cfg.model_copy(update={"duration": 7.0})  # with: at rest at 5.2 s; without: stalled from 3 s on
        record = Worker(SweepJob(short, str(scene.parent), behavior)).run(sp)
        outcome[name] = (record["success"], record["reason"])
    assert outcome["without"][0] is False and "stalled" in outcome["without"][1]
    assert outcome["with"] == (True, "reached")
