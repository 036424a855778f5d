"""The robustness family (`robust`): shelves of other layouts and with posts, every pair, and starts drawn across
the barriers' margins — checked as drawn (the clearance reached, the real geometry clear, the joint gap)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fabricctl.config.load import load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.sweep import SweepJob, Worker

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "franka_cubbies.yaml"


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
    for world, w in worlds.items():  # `pairs: all`: every ordered pair of the variant's cubbies, once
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
