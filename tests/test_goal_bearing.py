"""The ``goal_bearing`` term (layer 1): its target is the goal's bearing in the base joint's frame under any base
pose, kept inside the joint's limits; its geometry is HD2 with an HD0 metric and does no work in the energized
fabric; and it turns the stall class of issue 21 — a left↔right crossing from a moved base that leaned over the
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
from fabricctl.experiments.sweep import SweepJob, Worker
from fabricctl.fabric.execution import EnergizedGeometry
from fabricctl.fabric.tree import TransformTree
from fabricctl.robots.description import load_robot
from fabricctl.terms import REGISTRY

ROOT = Path(__file__).resolve().parents[1]
BASE = (0.12, -0.05, 0.4)


def _placed(goal, params=None, base=BASE):
    robot = load_robot(ROOT / "behaviors/robots/panda.yaml", base_pose=base)
    tree = TransformTree(robot.nq)
    system = RobotSystem(robot)
    tree.prepare = system.prepare
    ctx = CompileContext(tree, system, np.array(goal, dtype=float), [])
    kind = REGISTRY["goal_bearing"]()
    placements = kind.place(kind.Params.model_validate(params or {}), ctx, "bearing", "1", "geometry", "geometric")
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


def test_geometry_is_hd2_metric_hd0_and_does_no_work():
    robot, tree, (placement,) = _placed([0.1, 0.5, 0.6])
    rng = np.random.default_rng(0)
    law = EnergizedGeometry()
    for _ in range(10):
        q = rng.uniform(robot.lower, robot.upper)
        qd = rng.normal(size=robot.nq)
        tree.forward(q, qd)
        node = tree.node(placement.space)
        a = placement.term.evaluate(node.x, node.xd).geometry
        b = placement.term.evaluate(node.x, 2.5 * node.xd).geometry
        np.testing.assert_allclose(b.M, a.M, rtol=1e-12)
        np.testing.assert_allclose(b.f, 2.5**2 * a.f, rtol=1e-9, atol=1e-12)
        assert np.any(a.f != 0.0)
        # energized: the term bends the path without changing the energy ½ λ ẋ² (zero power)
        ch = tree.evaluate(q, qd)
        qdd = law.accel(ch, qd, 1.0)
        assert qd @ ch.energy.M @ qdd + qd @ ch.energy.f == pytest.approx(0.0, abs=1e-9 * (1 + np.abs(qdd).max()))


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
