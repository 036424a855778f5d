"""Self-collision avoidance: the robot file's pairs, the pair-distance map, the ``self_collision`` term and its
block of the flat plan.

- the Panda's ``self_collision_pairs`` pair spheres of different, non-adjacent bodies (hand, fingers and link7 one
  body) and cover the self-contacts the sweeps met (finger/hand vs link1–2, link5 vs link2);
- ``J`` and ``J̇q̇`` of ``SpherePairs`` equal central differences;
- the term's geometry is HD2, its metric HD0;
- the plan (``pair_block``) equals the tree on states where pairs are close and closing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from fabricctl.compile import compile_fabric
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric.plan import _PairBlock as PairBlock
from fabricctl.maps.sphere_pairs import SpherePairs
from fabricctl.robots.description import RobotFile, load_robot
from tests.helpers import check_map
from tests.test_plan import compare

ROOT = Path(__file__).resolve().parents[1]
PANDA = ROOT / "behaviors/robots/panda.yaml"


@pytest.fixture(scope="module")
def robot():
    return load_robot(PANDA)


@pytest.fixture(scope="module")
def runtime():
    cfg, _ = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    return SceneRuntime.build(cfg, ROOT / "scenes")


def _pairs_map(robot, margin=0.015):
    radii = {c.name: c.radius for c in robot.collision_points}
    return SpherePairs.of(robot.kinematics(), radii, robot.description.self_collision_pairs, margin)


def _near_states(robot, n, seed, y_max=0.03):
    """Configurations within the joint limits where some pair is within ``y_max`` of its margin (but outside)."""
    m = _pairs_map(robot)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = rng.uniform(robot.lower, robot.upper)
        m.kinematics.update(q, np.zeros(robot.nq))
        y = m(q, np.zeros(robot.nq))[0]
        if 0.0 < y.min() < y_max:
            out.append(q)
    return out


def test_pairs_are_on_non_adjacent_bodies_and_cover_the_observed_contacts(robot):
    model = robot.model
    body = {c.name: model.frames[model.getFrameId(c.name)].parentJoint for c in robot.collision_points}
    link = {c.name: c.parent for c in robot.collision_points}
    pairs = robot.description.self_collision_pairs
    assert len(pairs) >= 20
    for a, b in pairs:
        ja, jb = body[a], body[b]
        assert ja != jb, (a, b)
        assert model.parents[ja] != jb and model.parents[jb] != ja, f"{a}/{b}: adjacent links"
    # link7, the hand and the fingers are one body (the fingers are locked): never paired with each other
    wrist = {"panda_link7", "panda_hand", "panda_leftfinger", "panda_rightfinger"}
    assert not [(a, b) for a, b in pairs if link[a] in wrist and link[b] in wrist]
    seen = {frozenset((link[a], link[b])) for a, b in pairs}
    for a, b in [
        ("panda_leftfinger", "panda_link1"),  # issue 21: low-to-low crossing
        ("panda_hand", "panda_link1"),  # stress v090
        ("panda_hand", "panda_link2"),  # stress v090
        ("panda_link2", "panda_link5"),  # stress v041, v052, v057; validation with layers 1-2
        ("panda_link7", "panda_link1"),
        ("panda_hand", "panda_link0"),  # robust v012 (the base had no spheres)
        ("panda_rightfinger", "panda_link0"),  # robust v001, v012
    ]:
        assert frozenset((a, b)) in seen, (a, b)


def test_every_mujoco_self_contact_has_a_pair_within_the_margin(robot, runtime):
    """At configurations drawn uniformly within the joint limits, every self-contact MuJoCo finds between two
    bodies (the meshes the judge uses) has a listed sphere pair of those bodies within the term's 1.5 cm margin
    (+ 5 mm): the barrier sees every self-contact the judge can report, the fixed base's too."""
    import mujoco

    model = runtime.sim.model
    runtime.sim.enable_obstacles([])
    link = {c.name: c.parent for c in robot.collision_points}
    wrist = {"panda_link7", "panda_link8", "panda_hand", "panda_leftfinger", "panda_rightfinger"}
    body = lambda name: "wrist" if name in wrist else name  # noqa: E731  (one body: the fingers are locked)
    pairs = robot.description.self_collision_pairs
    pair_bodies = [frozenset((body(link[a]), body(link[b]))) for a, b in pairs]
    m = _pairs_map(robot, margin=0.0)
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(1500):
        q = rng.uniform(robot.lower, robot.upper)
        runtime.sim.reset(q)
        mujoco.mj_forward(model, runtime.sim.data)
        d = runtime.sim.data
        names = lambda c: (model.body(model.geom_bodyid[g]).name for g in (c.geom1, c.geom2))  # noqa: E731
        touching = {frozenset(body(n) for n in names(c)) for c in d.contact[: d.ncon]}
        if not touching:
            continue
        m.kinematics.update(q, np.zeros(robot.nq))
        y = m(q, np.zeros(robot.nq))[0]
        for bodies in touching:
            seen += 1
            near = [y[k] for k, pb in enumerate(pair_bodies) if pb == bodies]
            assert near and min(near) < 0.02, f"self-contact {sorted(bodies)} at q={q.round(3).tolist()}: no pair near"
    assert seen > 100


def test_robot_file_rejects_bad_pairs():
    data = {
        "name": "r",
        "urdf": "x.urdf",
        "tcp": {"parent": "l"},
        "default_configuration": [0.0],
        "collision_points": [{"name": "a", "parent": "l", "radius": 0.1}, {"name": "b", "parent": "l", "radius": 0.1}],
    }
    RobotFile.model_validate({**data, "self_collision_pairs": [["a", "b"]]})
    for bad, msg in (([["a", "c"]], "unknown"), ([["a", "a"]], "itself"), ([["a", "b"], ["b", "a"]], "duplicate")):
        with pytest.raises(ValidationError, match=msg):
            RobotFile.model_validate({**data, "self_collision_pairs": bad})


def test_pair_map_jacobian_and_curvature_match_finite_differences(robot):
    m = _pairs_map(robot)

    class Prepared:
        dim = m.dim

        def __call__(self, q, qd):
            m.kinematics.update(q, qd)
            return m(q, qd)

    rng = np.random.default_rng(1)
    for q in _near_states(robot, 4, seed=2):
        check_map(Prepared(), q, rng.normal(size=robot.nq), tol_j=1e-6, tol_c=1e-5)


def test_pair_map_distance_is_the_sphere_surface_distance(robot):
    m = _pairs_map(robot, margin=0.0)
    q = np.array(robot.default_configuration)
    m.kinematics.update(q, np.zeros(7))
    y = m(q, np.zeros(7))[0]
    r = {c.name: c.radius for c in robot.collision_points}
    for k, (a, b) in enumerate(robot.description.self_collision_pairs):
        d = np.linalg.norm(m.kinematics.position(a) - m.kinematics.position(b)) - r[a] - r[b]
        assert y[k] == pytest.approx(d, abs=1e-12)


def _fabric(runtime, layers=None):
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml", layers=layers).config
    p = runtime.cubby_problem("left_low", "right_low")
    return compile_fabric(
        b,
        runtime.system,
        np.array(p.target),
        [],
        None,
        runtime.boxes,
        list(runtime.cubbies.values()),
        runtime.cubbies["right_low"],
        fast=True,
    )


def test_self_collision_term_is_hd2_with_an_hd0_metric(runtime, robot):
    f = _fabric(runtime)
    node = f.tree.node("self/pairs")
    (term,) = node.terms
    rng = np.random.default_rng(4)
    for q in _near_states(robot, 5, seed=5):
        qd = rng.normal(size=7)
        f.tree.forward(q, qd)
        x, xd = node.x.copy(), node.xd.copy()
        a = term.evaluate(x, xd)
        assert np.any(a.geometry.f != 0)
        for lam in (0.3, 2.0, 7.5):  # at λq̇: the smooth gate's speeds (the map's) scale with it
            f.tree.forward(q, lam * qd)
            np.testing.assert_allclose(node.xd, lam * xd, rtol=1e-12)
            b = term.evaluate(x, node.xd)
            np.testing.assert_allclose(b.geometry.M, a.geometry.M, rtol=1e-12, atol=0)
            np.testing.assert_allclose(b.geometry.f, lam**2 * a.geometry.f, rtol=1e-9, atol=0)


def test_plan_runs_the_pair_kernel_and_equals_the_tree_near_self_contact(runtime, robot):
    f = _fabric(runtime)
    blocks = [blk for blk in f.plan._blocks if isinstance(blk, PairBlock)]
    assert len(blocks) == 1 and blocks[0].kernel is not None
    rng = np.random.default_rng(6)
    walls = f.tree.node("walls/distances")
    pairs = f.tree.node("self/pairs")
    checked = 0
    for q in _near_states(robot, 60, seed=7):
        f.tree.forward(q, np.zeros(7))
        if walls.x.min() <= 0.0:
            continue  # the fabric's domain (test_plan.py): inside a wall M is singular to 1e16
        i = int(np.argmin(pairs.x))
        J = f.tree.node("self/pairs").map(q, np.zeros(7))[1][i]
        qd = rng.normal(size=7)
        qd += -(J @ qd) / (J @ J) * J - 0.5 * J / np.linalg.norm(J)  # the closest pair closing: its barrier is on
        compare(f, q, qd)
        checked += 1
        if checked == 8:
            break
    assert checked >= 4


STRESS_SELF_CONTACTS = [  # `sweep --split stress` at be2c270 (benchmarks/results.json): contact self ... (5 of 500)
    "v041:front_bottom_left->front_bottom_right@dx=0.1312,dy=-0.0172,dth=0.0632",  # link2/link5
    # v090:front_bottom_left->right_low (link1/hand) left out: since the C¹ switches and gates (issue 26) the
    # behaviour without its self term reaches it
    "v090:front_bottom_right->left_low@dx=0.1262,dy=0.0606,dth=0.297",  # link2/hand
]


@pytest.mark.parametrize("self_term", [True, False], ids=["with", "without"])
def test_stress_self_contacts_are_avoided(self_term):
    """The stress family's self-contacts: the cubby behaviour without its self term reproduces each one
    (`contact self …`, as before the term existed; without layer 2's bearing pull too, which came later and turns
    v090's crossing another way) and with it each problem succeeds."""
    from fabricctl.experiments.splits import resolve_split
    from fabricctl.experiments.sweep import SweepJob, Worker

    cfg, _ = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    problems = {p.id: p for p in resolve_split(cfg, "stress")}
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml").config
    if not self_term:
        b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml", ["disable=[self, bearing]"]).config
    worker = Worker(SweepJob(cfg, str(ROOT / "scenes"), b))
    for pid in STRESS_SELF_CONTACTS:
        rec = worker.run(problems[pid])
        if self_term:
            assert rec["success"], (pid, rec["reason"])
        else:
            assert rec["reason"].startswith("contact self"), (pid, rec["reason"])


def test_params_are_validated():
    from fabricctl.terms import REGISTRY

    P = REGISTRY["self_collision"].Params
    assert P().margin == 0.015 and P().metric_gate and P().policy_gate
    for bad in ({"k_b": 0.0}, {"alpha_b": -1.0}, {"margin": -0.01}, {"y0": 0.0}, {"power": 30}, {"pairs": []}):
        with pytest.raises(ValidationError):
            P(**bad)
