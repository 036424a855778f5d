"""``cubby_attraction`` with ``behind = b``: the wrist point ``p_f − b R_f e_z`` attracted to ``x* + b n``. Its
target is met exactly when the tool is at the cubby's target pointing into it (so the objective's minimum stays a
minimum of the term), a roll about the tool axis leaves it unchanged, a tilt moves it by ``2b sin(θ/2)``; and it
turns the stall class of issue 21 — the tool entering a cubby 30–45° off its axis, the wrist caught on the
opening 2–3 cm short of the target — into a success (``behaviors/franka/cubbies_axis.yaml``; not in the default
cubby behaviour, README § Where the method departs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.sweep import SweepJob, Worker
from fabricctl.robots.ik import solve_ik

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes/franka_cubbies.yaml"


@pytest.fixture(scope="module")
def placed():
    cfg, _ = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    behavior = load_behavior(ROOT / "behaviors/franka/cubbies_axis.yaml").config
    problem = rt.cubby_problem("front_top_left", "front_bottom_right")
    fabric = rt.compile(behavior, problem, fast=False)
    (node,) = [n for n in fabric.tree.nodes() if n.name.endswith("/target_axis") and n.terms]
    return rt, fabric, node, rt.cubbies["front_bottom_right"]


def _pointing_in(rt, cubby):
    """IK: the tool at the cubby's target along ``−n``."""
    x, y, yaw = rt.system.robot.base_pose
    bearing = np.arctan2(cubby.target[1] - y, cubby.target[0] - x) - yaw
    seed = np.array([bearing, 0.3, 0.0, -2.0, 0.0, 2.3, 0.78])
    q, err = solve_ik(rt.system.robot, "tcp", cubby.target, -cubby.normal, seed, margin=0.15)
    assert err < 1e-4
    return q


def _axis_point(rt, fabric, node, q):
    fabric.tree.forward(q, np.zeros_like(q))
    kin = rt.system.robot.kinematics()
    kin.update(q, np.zeros_like(q))
    return node.x.copy(), kin.placement("tcp")


def test_met_exactly_when_the_tool_points_into_the_cubby(placed):
    rt, fabric, node, cubby = placed
    q = _pointing_in(rt, cubby)
    x, tcp = _axis_point(rt, fabric, node, q)
    behind = float(node.parent.map.offset[2])
    assert behind == pytest.approx(-0.15)
    direct = tcp.translation + behind * tcp.rotation[:, 2] - (cubby.target - behind * cubby.normal)
    np.testing.assert_allclose(x, direct, atol=1e-12)  # the tree's map equals the direct computation
    assert np.linalg.norm(tcp.rotation[:, 2] + cubby.normal) < 1e-3
    assert np.linalg.norm(x) < 2e-3


def test_a_roll_leaves_it_and_a_tilt_moves_it_by_the_chord(placed):
    rt, fabric, node, cubby = placed
    q = _pointing_in(rt, cubby)
    x0, tcp0 = _axis_point(rt, fabric, node, q)
    rolled = q.copy()
    rolled[6] += 0.7  # joint 7 turns the hand about the tool axis
    x1, tcp1 = _axis_point(rt, fabric, node, rolled)
    np.testing.assert_allclose(x1, x0, atol=1e-9)
    tilted = q.copy()
    tilted[5] += 0.3  # joint 6: the tool axis tilts by 0.3 rad about a line through the wrist
    x2, tcp2 = _axis_point(rt, fabric, node, tilted)
    angle = np.arccos(np.clip(tcp2.rotation[:, 2] @ tcp0.rotation[:, 2], -1.0, 1.0))
    assert angle == pytest.approx(0.3, abs=1e-6)
    # both the tcp and the wrist point move; the wrist point relative to the tcp moves by the chord 2b sin(θ/2)
    rel = (x2 - x0) - (tcp2.translation - tcp0.translation)
    assert np.linalg.norm(rel) == pytest.approx(2 * 0.15 * np.sin(0.15), rel=1e-6)


def test_turns_a_tool_caught_on_the_opening_into_a_success():
    """Robust family v000 (base 14 cm forward, turned −27°): from ``front_top_left`` into ``front_bottom_right``.
    With the term the tool turns onto the axis and is at rest at the target within 9 s. (Without it, before the
    cubby behaviour's C¹ switches and gates of issue 26, the tool entered 44° off the cubby's axis and links 6/7
    stopped on the opening's edges 2.7 cm short; with the C¹ switches the plain behaviour reaches it too.)"""
    cfg, _ = load_scene(SCENE)
    cubbies = list(SceneRuntime.build(cfg, SCENE.parent).cubbies)
    pid = "v000:front_top_left->front_bottom_right@dx=0.1442,dy=-0.023,dth=-0.4651"
    (sp,) = [p for p in resolve_split(cfg, "robust", cubbies) if p.id == pid]
    outcome = {}
    for name, file in (("with", "cubbies_axis.yaml"),):
        behavior = load_behavior(ROOT / "behaviors/franka" / file).config
        short = cfg.model_copy(update={"duration": 9.0})
        record = Worker(SweepJob(short, str(SCENE.parent), behavior)).run(sp)
        outcome[name] = (record["success"], record["reason"])
    assert outcome["with"] == (True, "reached")


def test_the_plan_equals_the_tree(placed):
    """The wrist point runs on the compiled plan (no tree fall-back) and its q̈ equals the tree's."""
    rt, _, _, cubby = placed
    behavior = load_behavior(ROOT / "behaviors/franka/cubbies_axis.yaml").config
    fabric = rt.compile(behavior, rt.cubby_problem("front_top_left", cubby.name), fast=True)
    assert not {type(b).__name__ for b in fabric.plan._blocks} & {"_Fallback", "_BaseTerms"}
    rng = np.random.default_rng(3)
    q0 = _pointing_in(rt, cubby)
    for scale in (0.02, 0.1, 0.3):  # in the cubby's column, at its edge, outside
        q, qd = q0 + rng.normal(scale=scale, size=7), rng.normal(size=7)
        a, b = fabric.accel(q, qd), fabric.reference_accel(q, qd)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * (1 + np.abs(b).max()))
