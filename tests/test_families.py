"""The robustness family (`robust`): shelves of other layouts and with posts, every pair, and starts drawn across
the barriers' margins — checked as drawn (the clearance reached, the real geometry clear, the joint gap)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from fabricctl.config.load import load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.sweep import SweepJob, Worker

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "franka_cubbies.yaml"
ROOT_BEHAVIOR = SCENE.parents[1] / "behaviors" / "franka" / "cubbies.yaml"


@pytest.fixture(scope="module")
def scene():
    cfg, src = load_scene(SCENE)
    rt = SceneRuntime.build(cfg, SCENE.parent)
    return cfg, src, rt


def test_robust_family_draws_layouts_posts_and_every_pair(scene):
    cfg, src, rt = scene
    problems = resolve_split(cfg, "robust", list(rt.cubbies), src)
    assert len(problems) >= 1500
    worlds = {p.world: json.loads(p.world) for p in problems}
    layouts = {(w["sets"][0]["rows"], w["sets"][0]["cols"]) for w in worlds.values()}
    assert layouts == {(2, 3), (3, 3), (2, 4)}
    assert {w["sets"][0]["posts"] for w in worlds.values()} == {True, False}
    for world in worlds:  # `pairs: all`: every ordered pair of the variant's cubbies, once
        ids = [p for p in problems if p.world == world]
        cubbies = {p.start_cubby for p in ids}
        assert len(ids) == len(cubbies) * (len(cubbies) - 1) == len({(p.start_cubby, p.goal_cubby) for p in ids})
    drawn = np.array([p.start[0] for p in problems])
    lo, hi = cfg.splits["robust"].family.start_band
    assert lo <= drawn.min() < drawn.max() <= hi
    joints = [p for p in problems if p.start[1] >= 0]
    assert 0.2 < len(joints) / len(problems) < 0.4  # joint_probability 0.3
    sample = resolve_split(cfg, "robust_sample", list(rt.cubbies), src)
    assert {p.world for p in sample} <= set(worlds)  # the sample's shelves are the family's first ones


def test_posts_are_walls_of_the_set(scene):
    cfg, _, _ = scene
    from fabricctl.maps.cubbies import CubbySet

    sc = cfg.cubbies.sets[0]
    args = (sc.name, 3, 3, np.array(sc.opening), sc.yaw, ("top", "middle", "bottom"), 0.26, 0.02, 0.1)
    plain, posts = CubbySet(*args).walls(), CubbySet(*args, posts=True).walls()
    extra = [b for b in posts if b.name.startswith(f"{sc.name}_post")]
    assert len(posts) == len(plain) + 2 and len(extra) == 2
    for b in extra:  # floor to the set's top
        assert b.center[2] - b.size[2] / 2 == pytest.approx(0.0)
        assert b.center[2] + b.size[2] / 2 == pytest.approx(sc.opening[2] + 1.5 * 0.26 + 0.02)


@pytest.mark.parametrize("index", [0, 3, 5])
def test_banded_start_reaches_the_drawn_clearance_with_the_real_geometry_clear(scene, index):
    cfg, src, rt = scene
    problems = [p for p in resolve_split(cfg, "robust", list(rt.cubbies), src) if p.id.startswith("v001:")]
    sp = problems[index * 7]
    worker = Worker(SweepJob(cfg, str(SCENE.parent), None))
    wrt = worker.runtime(sp.base_offset, sp.world)
    problem = worker.problem(wrt, sp)
    q = np.array(problem.start)
    assert not np.array_equal(q, wrt.start_configuration(sp.start_cubby))
    clearance, joint, gap, _ = sp.start
    if not math.isnan(clearance):
        assert wrt._clearance_map()(q) == pytest.approx(clearance, abs=1e-6)
    if joint >= 0:
        j, lo, hi = int(joint), wrt.system.robot.lower, wrt.system.robot.upper
        assert min(q[j] - lo[j], hi[j] - q[j]) == pytest.approx(gap, abs=1e-12)
    wrt.sim.reset(q)
    assert wrt.sim.contact_now() is None


def test_banded_start_is_the_same_for_the_same_draw(scene):
    _, _, rt = scene
    q0 = rt.start_configuration("front_top_left")
    a = rt.banded_start(q0, 0.004, 6, 0.01, 7)
    b = rt.banded_start(q0, 0.004, 6, 0.01, 7)
    c = rt.banded_start(q0, 0.004, 6, 0.01, 8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert rt._clearance_map()(a) == pytest.approx(0.004, abs=1e-6)


# --------------------------------------------------------------------------------------- escaping a tight start
def _tight_problem(scene, pid="v000:left_high->front_top_inner_left"):
    cfg, src, rt = scene
    sp = next(p for p in resolve_split(cfg, "robust", list(rt.cubbies), src) if p.id.startswith(pid + "@"))
    worker = Worker(SweepJob(cfg, str(SCENE.parent), None))
    wrt = worker.runtime(sp.base_offset, sp.world)
    return wrt, worker.problem(wrt, sp)


def _walls(fabric):
    node = next(n for n in fabric.tree.nodes() if n.name.endswith("/distances"))
    return node


def test_escape_is_zero_outside_the_margin_and_pushes_out_inside(scene):
    from fabricctl.config.load import load_behavior

    rt, problem = _tight_problem(scene)
    with_escape = load_behavior(ROOT_BEHAVIOR).config
    without = load_behavior(ROOT_BEHAVIOR, ["overrides.walls.escape_k=0"]).config
    fa, fb = rt.compile(with_escape, problem), rt.compile(without, problem)
    q = np.array(problem.start)
    qd = np.zeros_like(q)
    node = _walls(fb)
    fb.tree.forward(q, qd)
    inside = np.flatnonzero(node.x < 0.0)
    assert inside.size  # the family's start overlaps the margin
    a_tree, a_plan = fa.reference_accel(q, qd), fa.accel(q, qd)
    np.testing.assert_allclose(a_plan, a_tree, rtol=1e-9, atol=1e-9)  # the compiled escape is the tree's
    # at rest (J̇q̇ = 0) the escape potential ψ = Σ ½k y_i² over the coordinates inside falls: d²ψ/dt² = Σ k y_i ÿ_i
    # < 0, and the deepest coordinate moves out far faster than without the escape
    y = node.x[inside]
    ydd, ydd_without = node.J[inside] @ a_tree, node.J[inside] @ fb.accel(q, qd)
    assert y @ ydd < 0.0 and y @ ydd < y @ ydd_without, (y, ydd, ydd_without)
    deepest = int(np.argmin(y))
    assert ydd[deepest] > 10.0 * abs(ydd_without[deepest])
    # a start with every sphere outside the margin: the escape adds exact zeros
    q_free = rt.start_configuration(problem.goal_cubby)
    fb.tree.forward(q_free, qd)
    assert node.x.min() > 0.0
    for v in (qd, np.full_like(qd, 0.3)):
        assert np.array_equal(fa.accel(q_free, v), fb.accel(q_free, v))


def test_a_start_overlapping_the_margin_leaves_it_without_contact(scene):
    """The robust family's early-contact class: the hand starts with a sphere 1.8 cm inside the 1.5 cm margin;
    without the escape its real geometry turns into the shelf at t = 0.07 s."""
    from fabricctl.config.load import load_behavior

    rt, problem = _tight_problem(scene)
    result = rt.run_problem(load_behavior(ROOT_BEHAVIOR).config, problem)
    assert result.success, result.reason
    failed = rt.run_problem(load_behavior(ROOT_BEHAVIOR, ["overrides.walls.escape_k=0"]).config, problem)
    assert failed.reason.startswith("contact"), failed.reason


def test_joint_escape_moves_a_start_at_its_limit_back_inside(scene):
    """Public benchmark starts sit on a joint limit (MotionBenchMaker table-under-pick: joint 2 at 1.7628); the
    gated limit barrier does not push back at rest, so the other forces crept the joint over its limit by 1e-7 rad.
    With the escape the joint accelerates away from the limit; without it, towards it."""
    from fabricctl.config.load import load_behavior

    _, _, rt = scene
    problem = rt.cubby_problem("front_top_left", "right_low")
    q = np.array(problem.start)
    lower, upper = rt.system.robot.lower, rt.system.robot.upper
    q[1] = lower[1]  # on the limit: 20 mrad inside the margin; the other forces push it further
    qd = np.zeros_like(q)
    fa = rt.compile(load_behavior(ROOT_BEHAVIOR).config, problem)
    fb = rt.compile(load_behavior(ROOT_BEHAVIOR, ["overrides.joint_limits.escape_k=0"]).config, problem)
    a = fa.accel(q, qd)
    np.testing.assert_allclose(a, fa.reference_accel(q, qd), rtol=1e-9, atol=1e-9)
    assert a[1] > 10.0 and fb.accel(q, qd)[1] < -10.0  # away from the limit with the escape, into it without
    q_free = np.array(problem.start)  # every joint outside its margin: the escape adds exact zeros
    assert np.all(q_free > lower + 0.02) and np.all(q_free < upper - 0.02)
    assert np.array_equal(fa.accel(q_free, np.full_like(q, 0.2)), fb.accel(q_free, np.full_like(q, 0.2)))


def _sweep(tmp_path, split: str, workers: int) -> dict:
    """``fabricctl sweep SCENE --split SPLIT`` in a fresh process (as a user runs it); its ``results.json``."""
    import subprocess
    import sys

    out = tmp_path / split
    proc = subprocess.run(
        [sys.executable, "-m", "fabricctl", "sweep", str(SCENE), "--split", split, "--workers", str(workers),
         "--out", str(out)],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads((out / "results.json").read_text())


def test_robust_sample_sweeps_without_divergence_or_rated_limit_failure(tmp_path):
    """The CI sample of the robustness family through `fabricctl sweep` (the full family: benchmarks/reproduce.py)."""
    from fabricctl.experiments.sweep import NUMERICAL

    doc = _sweep(tmp_path, "robust_sample", workers=2)
    assert doc["n"] == 8 and doc["divergences"] == 0, doc["failures"]
    assert not set(doc["failures"]) & set(NUMERICAL)
    rated = re.compile(r"joint \d+ speed|reference acceleration|torque .* clipped|joint limit crossed")
    assert not [p["reason"] for p in doc["problems"] if rated.search(p["reason"])]
    assert sum(p["success"] for p in doc["problems"]) >= 6, [p["reason"] for p in doc["problems"]]


def test_a_layout_out_of_range_is_a_located_error(tmp_path):
    from fabricctl.config.errors import ConfigError

    text = SCENE.read_text().replace("layouts: [[2, 3], [3, 3], [2, 4]]", "layouts: [[2, 3], [5, 3], [2, 4]]", 1)
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"scene.yaml:\d+:\d+: splits.robust.family.layouts\[1\]\[0\]: 5 is out"):
        load_scene(path)


def test_dynamic_sample_states_evadable_and_succeeds_where_it_is(tmp_path):
    """The CI sample of the reactive-world family through `fabricctl sweep`: every problem states whether an evasion
    exists, the summary reports the two groups, and those with one succeed (the full family: README § Reactive
    worlds)."""
    doc = _sweep(tmp_path, "dynamic_sample", workers=1)
    assert doc["n"] == 6 and all(isinstance(p["evadable"], bool) for p in doc["problems"])
    groups = doc["dynamic"]
    assert groups["evadable"]["n"] + groups["others"]["n"] == 6 and groups["evadable"]["n"] >= 1
    assert groups["evadable"]["success_rate"] == 1.0, [p["reason"] for p in doc["problems"] if p["evadable"]]
    assert any(p["replans"] for p in doc["problems"] if "kind" in p["dynamic"])  # the world moved, the plan followed
