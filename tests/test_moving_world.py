"""Moving obstacles: a barrier on ``y = d(φ(q), t)`` sees ``ẏ = J q̇ + ∂d/∂t`` and ``ÿ = J q̈ + (curvature of the
relative motion)``; the plan equals the tree; in the obstacle's frame the barriers are the static ones (so what the
fabric guarantees for a static world — energy conservation of the energized geometry, the barrier's approach-speed
decay — holds relative to a constant-velocity obstacle); the reference re-plans on a changed world within one
control period and a static world is not re-planned (bit-unchanged)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import yaml
from test_plan import READY, ROOT, _states, compare, fabric_for, generic_fabric, runtime

from fabricctl.config.load import load_behavior
from fabricctl.config.scene import MotionConfig, ProblemConfig, SceneConfig
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.geometry import Box, Solid
from fabricctl.maps.basic import SphereDistance
from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.shapes import SpheresToShapes
from fabricctl.sim.motion import Track
from fabricctl.sim.reference import Integration


@pytest.fixture(scope="module")
def franka():
    return runtime("franka_cubbies.yaml")


def _world():
    box = Box(np.array([0.45, 0.1, 0.45]), np.array([0.1, 0.2, 0.08]), name="b", quat=(0.9, 0.1, 0.3, 0.2))
    sphere = Solid("sphere", np.array([0.3, -0.35, 0.6]), radius=0.06)
    cyl = Solid("cylinder", np.array([0.5, -0.1, 0.3]), (0.8, 0.6, 0.0, 0.0), radius=0.05, length=0.3)
    return [box], [sphere, cyl]


def _maps(rt, boxes, solids):
    robot = rt.system.robot
    kin = robot.kinematics()
    names = [p.name for p in robot.collision_points]
    radii = np.array([p.radius for p in robot.collision_points])
    b = SpheresToBoxes(kin, names, radii, np.array([x.center for x in boxes]), np.array([x.rotation() for x in boxes]),
                       np.array([0.5 * x.size for x in boxes]), 0.02)  # fmt: skip
    return kin, [(b, b.place_box(0), boxes[0].rotation())] + [
        (s, lambda c, R, v, a, i=i, s=s: s.set_pose(i, c, R, v, a), x.rotation())
        for s in [SpheresToShapes(kin, names, radii, solids, 0.02)] for i, x in enumerate(solids)
    ]  # fmt: skip


@pytest.mark.parametrize("which", [0, 1, 2], ids=["box", "sphere", "cylinder"])
def test_rate_and_curvature_of_a_moving_obstacle_by_finite_differences(franka, which):
    """Along ``q(t) = q₀ + q̇ t + ½ q̈ t²`` with the obstacle at ``c(t) = c₀ + v t + ½ a t²``, the map's
    ``ẏ = J q̇ + ∂y/∂t`` and ``ÿ = J q̈ + J̇q̇(relative)`` equal central differences of ``y(t)``; ``J q̇`` alone (the
    static map's ẏ) does not."""
    boxes, solids = _world()
    kin, maps = _maps(franka, boxes, solids)
    m, place, R = maps[which]
    c0 = (boxes + solids)[which].center
    v, a = np.array([0.2, -0.4, 0.3]), np.array([0.5, 0.2, -0.7])
    rng = np.random.default_rng(7)
    q0, qd, qdd = READY + rng.normal(scale=0.2, size=7), rng.normal(size=7), rng.normal(size=7)

    def y_at(t):
        place(c0 + v * t + 0.5 * a * t * t, R, v + a * t, a)
        q, dq = q0 + qd * t + 0.5 * qdd * t * t, qd + qdd * t
        kin.update(q, dq)
        return m(q, dq)

    h = 1e-5
    y0, J, drift = y_at(0.0)
    rate = m.time_rate()
    yp, ym = y_at(h)[0], y_at(-h)[0]
    near = y0 < 0.3  # pairs far apart: the closest feature may switch within ±h on a face's edge
    fd_rate = (yp - ym) / (2 * h)
    assert np.abs(fd_rate - (J @ qd + rate))[near].max() < 1e-5
    assert np.abs(fd_rate - J @ qd)[near].max() > 1e-2  # the relative speed matters: ∂d/∂t is not small
    fd_acc = (yp - 2 * y0 + ym) / (h * h)
    assert np.abs(fd_acc - (J @ qdd + drift))[near].max() < 5e-3 * (1 + np.abs(fd_acc[near]).max())


def _moving_fabric(rt, v, declared=False):
    """The generic fabric on ``_world()``'s obstacles, each moving at ``v (i + 1)``; with ``declared`` they are
    declared moving (``motion:``: the bounded barrier of ``terms/moving_barrier.py``)."""
    boxes, solids = _world()
    if declared:
        boxes = [dataclasses.replace(b, moving=True) for b in boxes]
        solids = [dataclasses.replace(o, moving=True) for o in solids]
    f = generic_fabric(rt, boxes, solids)
    for i, o in enumerate(boxes + solids):
        f.set_obstacle_pose(i, o.center, None, v * (i + 1), 0.3 * v)
    return f


def test_plan_equals_tree_with_moving_obstacles(franka):
    f = _moving_fabric(franka, np.array([0.3, -0.2, 0.1]))
    for q, qd in _states(f, np.random.default_rng(2), READY, 4):
        a, b = f.accel(q, qd), f.reference_accel(q, qd)
        assert np.allclose(a, b, rtol=1e-7, atol=1e-7 * (1 + np.abs(b).max()))


def test_barriers_in_the_obstacles_frame_are_the_static_ones():
    """A particle among circles moving at ``v``: at ``(x, ẋ)`` each circle's barrier (its space's state and its
    terms' geometry, energy and forcing pulled back to the root) equals the static world's at ``(x, ẋ − v)`` — the
    state seen from the obstacle. So whatever the fabric guarantees for a static world (the energized geometry's
    energy conservation, the barrier's approach-speed decay) holds relative to a constant-velocity obstacle. With
    ``ẏ = J q̇`` alone (no ``∂d/∂t``) it does not."""
    rt = runtime("particles.yaml")
    b = load_behavior(ROOT / "behaviors/particles/geometric_gated_vd2.yaml").config
    problem = rt.problems()[0]
    moving, static = fabric_for(rt, b, problem), fabric_for(rt, b, problem)
    v = np.array([0.7, -0.4])
    for i, (c, _) in enumerate(rt.circles):
        moving.set_obstacle_pose(i, c, None, v)
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(20):
        x, xd = rng.uniform(-3.5, 3.5, 2), rng.normal(scale=2.0, size=2)
        if not all(np.linalg.norm(x - c) > 1.05 * r for c, r in rt.circles):
            continue
        moving.tree.forward(x, xd)
        static.tree.forward(x, xd - v)
        for node in moving.tree.nodes():
            if not isinstance(node.map, SphereDistance):
                continue
            ref = static.tree.node(node.name)
            assert np.allclose(node.xd, ref.xd, atol=1e-12) and np.allclose(node.Jdyd, ref.Jdyd, atol=1e-12)
            a = moving.tree._collect(node).pull(node.J, node.Jdyd).filled(2)
            e = static.tree._collect(ref).pull(ref.J, ref.Jdyd).filled(2)
            for sa, se in zip(a._parts(), e._parts(), strict=True):
                assert np.allclose(sa.dense(), se.dense(), rtol=1e-10, atol=1e-12)
                assert np.allclose(sa.f, se.f, rtol=1e-10, atol=1e-12)
            checked += 1
    assert checked >= 10


def _stream(rt, moving):
    """The reference on ``_world()`` with its box declared moving (the bounded barrier: a box compiled static and
    then given a velocity asks unbounded accelerations of an arm at rest, README § Reactive worlds), moved from the
    fifth control period on if ``moving``."""
    boxes, solids = _world()
    boxes = [dataclasses.replace(b, moving=True) for b in boxes]
    f = generic_fabric(rt, boxes, solids)
    integration = Integration(dt=0.01, rated=rt.system.robot.rated)
    ref = integration.start(f.accel, READY, world=f)
    out = []
    for k in range(12):
        if moving and k >= 5:
            f.set_obstacle_pose(0, boxes[0].center + np.array([0.0, 0.0, 0.001]) * (k - 4), None, [0.0, 0.0, 0.1])
        out.append(ref.at(np.array([0.01 * k + 0.005 * j for j in range(2)])))
    return ref, out


def test_reference_replans_within_one_control_period_and_never_in_a_static_world(franka):
    static, a = _stream(franka, False)
    moved, b = _stream(franka, True)
    assert static.replans == 0
    # planned on the predicted motion: re-planned when the box starts to move, then only where the observation
    # leaves the prediction (the clock drifting from the rate the prediction assumed), not at each of the 7 updates
    assert 1 <= moved.replans < 7
    for k in range(5):  # before the change: the same bits
        assert all(np.array_equal(x, y) for x, y in zip(a[k], b[k], strict=True))
    # the reference departs from the static one at the latest one period after the first change (k = 5)
    assert not np.array_equal(a[6][0], b[6][0])


def test_tracks_constant_velocity_waypoints_and_circle():
    """Each motion's ``(c, ċ, c̈)``: ``ċ`` the derivative of ``c`` (central differences), the waypoints reached at
    their times, the circle at its radius and speed; at rest before the delay."""
    c0 = np.array([0.5, 0.0, 0.4])
    motions = [
        MotionConfig(delay=0.2, velocity=[0.1, -0.2, 0.3]),
        MotionConfig(waypoints=[[0.5, 0.6, 0.1, 0.4], [1.5, 0.6, 0.1, 0.8]]),
        MotionConfig(delay=0.1, circle={"around": [0.3, 0.0, 0.0], "axis": [0.0, 1.0, 1.0], "speed": 0.25}),
    ]
    for m in motions:
        track, h = Track(c0, m), 1e-6
        if m.delay > 0.05:
            assert np.array_equal(track.at(0.05)[0], c0) and not track.at(0.05)[1].any()
        for t in (0.33, 0.71, 1.2):
            c, v, a = track.at(t)
            assert np.allclose((track.at(t + h)[0] - track.at(t - h)[0]) / (2 * h), v, atol=1e-6)
            assert np.allclose((track.at(t + h)[1] - track.at(t - h)[1]) / (2 * h), a, atol=1e-4)
    wp = Track(c0, motions[1])
    assert np.allclose(wp.at(0.5)[0], [0.6, 0.1, 0.4]) and np.allclose(wp.at(9.0)[0], [0.6, 0.1, 0.8])
    circle = Track(c0, motions[2])
    n = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    radius = lambda c: np.linalg.norm((c - [0.3, 0, 0]) - ((c - [0.3, 0, 0]) @ n) * n)  # noqa: E731
    for t in (0.4, 2.0, 7.0):
        c, v, _ = circle.at(t)
        assert np.isclose(radius(c), radius(c0)) and np.isclose(np.linalg.norm(v), 0.25)


def test_mujoco_moves_the_obstacle_where_its_motion_says(tmp_path):
    """A particle scene with a moving circle and a moving goal: the run records the mocap body on its track at
    every step, and MuJoCo's geom sits there (contacts and clearance judged where it really is)."""
    text = (ROOT / "scenes/particles.yaml").read_text().replace("../behaviors", str(ROOT / "behaviors"))
    cfg = SceneConfig.model_validate(yaml.safe_load(text))
    moving = cfg.obstacles[0].model_copy(update={"motion": MotionConfig(delay=0.05, velocity=[0.4, -0.3])})
    problem = ProblemConfig.model_validate(
        {**cfg.problems[0].model_dump(), "goal_changes": [{"at": 0.1, "position": [0.0, 2.5], "over": 0.1}]}
    )
    cfg = cfg.model_copy(update={"obstacles": [moving, *cfg.obstacles[1:]], "problems": [problem], "duration": 0.3})
    rt = SceneRuntime.build(cfg, ROOT / "scenes")
    result = rt.run_problem(load_behavior(ROOT / "scenes" / cfg.behavior).config, rt.problems()[0])
    traj, track = result.trajectory, Track(np.array(moving.center), moving.motion)
    expected = np.array([track.at(t)[0] for t in traj["t"]])
    assert np.allclose(traj["mocap"][:, 0, :2], expected)
    assert np.allclose(traj["goal"][-1], [0.0, 2.5]) and not np.allclose(traj["goal"][0], [0.0, 2.5])
    geom = rt.obstacle_geoms[0][0]
    gid = mujoco.mj_name2id(rt.sim.model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    assert np.allclose(rt.sim.data.geom_xpos[gid][:2], expected[-1])
    assert result.replans >= 1


def _moving_block(f):
    from fabricctl.fabric.plan import _MovingShapeBlock

    kinds = {type(blk).__name__ for blk in f.plan._blocks}
    assert not kinds & {"_Fallback", "_BaseTerms"}, kinds
    (blk,) = [b for b in f.plan._blocks if isinstance(b, _MovingShapeBlock)]
    assert blk.map.prim and blk.map.other  # both paths: primitives in the kernel, the box through coal
    return blk


def test_moving_barrier_plan_equals_tree(franka):
    """The moving-obstacle barrier on the flat plan (``plan._MovingShapeBlock``): its four channels and ``q̈`` equal
    the tree's to ``test_plan.TOL`` at states where it acts (geometry, forcing and energy forces non-zero, the
    obstacles' ``∂d/∂t`` and curvature share in them), also after the obstacles' velocities and accelerations
    change (runtime inputs read at every evaluation, no recompilation)."""
    f = _moving_fabric(franka, np.array([0.3, -0.2, 0.1]), declared=True)
    assert f.tree.has_space("walls/moving") and not f.tree.has_space("walls/shapes")
    _moving_block(f)
    node = f.tree.node("walls/moving")
    rng = np.random.default_rng(3)
    acting = 0
    for step, (q, qd) in enumerate(_states(f, rng, READY, 8)):
        if step == 4:  # new motions, in place
            for i, o in enumerate([*_world()[0], *_world()[1]]):
                f.set_obstacle_pose(i, o.center + 0.01 * i, None, rng.normal(scale=0.4, size=3),
                                    rng.normal(scale=0.5, size=3))  # fmt: skip
        compare(f, q, qd)
        f.tree.forward(q, qd)
        ch = f.tree._collect(node).pull(node.J, node.Jdyd)
        acting += bool(min(np.abs(ch.geometry.f).max(), np.abs(ch.forcing.f).max()) > 1e-3
                       and np.abs(node.map.time_rate()).max() > 1e-2)  # fmt: skip
    assert acting >= 3


@pytest.mark.parametrize("cull", [True, False], ids=["broad_phase", "all_pairs"])
def test_moving_barrier_plan_needs_the_time_rate(franka, cull, monkeypatch):
    """The plan-equals-tree check sees the moving obstacle's motion: the same plan with the obstacles' velocities
    and accelerations hidden from its block (the tree still reads them) differs from the tree."""
    f = _moving_fabric(franka, np.array([0.3, -0.2, 0.1]), declared=True)
    blk = _moving_block(f)
    blk.set_cull(cull)
    m = blk.map
    real = m.coal_pairs

    def still(P, V, C, shapes, active=None, rest=False):
        saved = m.velocities.copy(), m.accelerations.copy()
        m.velocities[:], m.accelerations[:] = 0.0, 0.0
        try:
            return real(P, V, C, shapes, active, rest)
        finally:
            m.velocities[:], m.accelerations[:] = saved

    failed = 0
    for q, qd in _states(f, np.random.default_rng(3), READY, 4):
        compare(f, q, qd)
        pv, pa = m.prim_velocities.copy(), m.prim_accelerations.copy()
        blk.kernel = (*blk.kernel[:5], np.zeros_like(pv), np.zeros_like(pa), *blk.kernel[7:])
        monkeypatch.setattr(m, "coal_pairs", still)
        try:
            compare(f, q, qd)
        except AssertionError:
            failed += 1
        monkeypatch.undo()
        blk.set_cull(cull)
    assert failed >= 2


def test_moving_broad_phase_changes_nothing(franka):
    """Skipping the pairs that recede from a moving shape's bounding ball both relative to it and by the sphere's
    own motion (``ẏ ≥ 0``, ``ṙ ≥ 0``: the moving barrier exactly zero) leaves every channel bit for bit as
    evaluating all pairs, primitives in the kernel and coal shapes before coal; it does skip pairs, and a ball too
    small to hold the primitives (``ρ = 0``) changes the result."""
    f = _moving_fabric(franka, np.array([0.3, -0.2, 0.1]), declared=True)
    blk = _moving_block(f)
    m = blk.map
    assert blk.cull
    seen, real = [], m.coal_pairs

    def spy(P, V, C, shapes, active=None, rest=False):
        seen.append(0 if active is None else int((~active).sum()) + len(m.other) - len(shapes))
        return real(P, V, C, shapes, active, rest)

    m.coal_pairs = spy
    rho = m.rho.copy()
    certified = broken = 0
    for q, qd in _states(f, np.random.default_rng(6), READY, 8):
        culled = f.plan.channels(q, qd)
        b = blk.batch
        P, V = b.P[blk.rows], b.V[blk.rows]
        D = P[None] - m.prim_centers[:, None]
        W = V[None] - m.prim_velocities[:, None]
        rec = np.einsum("ski,ski->sk", D, W) >= rho[:, None] * np.sqrt((W * W).sum(axis=2))
        own = np.einsum("ski,ki->sk", D, V) >= rho[:, None] * np.sqrt((V * V).sum(axis=1))[None]
        certified += int((rec & own).sum())
        blk.set_cull(False)
        full = f.plan.channels(q, qd)
        blk.set_cull(True)
        for a, e in zip(culled._parts(), full._parts(), strict=True):
            assert np.array_equal(a.dense(), e.dense()) and np.array_equal(a.f, e.f)
        m.rho[:] = 0.0  # a ball that does not hold its shape: its certificate is wrong
        bad = f.plan.channels(q, qd)
        m.rho[:] = rho
        broken += not all(np.array_equal(a.f, e.f) for a, e in zip(bad._parts(), full._parts(), strict=True))
    assert certified > 0 and broken > 0 and sum(seen) > 0


def test_moving_barrier_energizes_only_the_robots_share(franka):
    """With the obstacles moving, the moving barrier's geometry and energy channels are HD2 in ``q̇`` (zero at
    ``q̇ = 0``, ``λ²`` times at ``λ q̇`` where no gate flips), so the execution law's energization coefficients stay
    bounded as the arm comes to rest; the obstacle's approach is in the forcing channel (non-zero on a resting arm
    it approaches), bounded by ``c ṙ² + β_max |ẏ|``; geometry plus forcing is the relative barrier's demand."""
    f = _moving_fabric(franka, np.array([0.3, -0.2, 0.1]), declared=True)
    node = f.tree.node("walls/moving")
    (term,) = node.terms
    pushed = 0
    for q, qd in _states(f, np.random.default_rng(4), READY, 6):
        f.tree.forward(q, np.zeros(7))
        rest = term.evaluate(node.x, node.xd)
        pulled = rest.pull(node.J, node.Jdyd)
        assert np.abs(pulled.geometry.f).max() < 1e-9 and np.abs(pulled.energy.f).max() < 1e-9
        pushed += bool(np.abs(pulled.forcing.f).max() > 1e-6)
        gates = []
        for lam in (1.0, 2.0):
            f.tree.forward(q, lam * qd)
            gates.append(node.xd < 0.0)
        if not np.array_equal(*gates):
            continue
        f.tree.forward(q, qd)
        one = term.evaluate(node.x, node.xd).pull(node.J, node.Jdyd)
        x, xd, r = node.x, node.xd, node.xd - node.map.time_rate()
        s = xd < 0.0
        f.tree.forward(q, 2.0 * qd)
        two = term.evaluate(node.x, node.xd).pull(node.J, node.Jdyd)
        for a, b in ((one.geometry, two.geometry), (one.energy, two.energy)):
            assert np.allclose(4.0 * a.f, b.f, rtol=1e-6, atol=1e-9)
        # the leaf demand: geometry + forcing = −(ṙ² ψ₁' + β ẏ) where approaching, bounded by c ṙ² + β_max |ẏ|
        _, dpsi = term.potential.elementwise(x)
        demand = np.where(s, -(r * r * dpsi) - term.gain(x) * xd, 0.0)
        c = -term.potential.elementwise(np.array([term.potential.y0]))[1][0]
        assert np.all(np.abs(demand) <= c * r * r + term.damping * np.abs(xd) + 1e-12)
    assert pushed >= 1


def dynamic_record(pid: str) -> dict:
    """The sweep's record of problem ``pid`` of the cubby scene's ``dynamic`` family (run by the sweep's worker)."""
    from fabricctl.experiments.splits import resolve_split
    from fabricctl.experiments.sweep import SweepJob, Worker

    rt = runtime("franka_cubbies.yaml")
    (problem,) = [p for p in resolve_split(rt.config, "dynamic", list(rt.cubbies)) if p.id == pid]
    behavior = load_behavior(ROOT / "scenes" / rt.config.behavior).config
    return Worker(SweepJob(rt.config, str(ROOT / "scenes"), behavior)).run(problem)


def test_a_dynamic_problem_that_ended_stiff_ends_as_a_contact():
    """``v000:front_top_left->front_bottom_middle`` of the ``dynamic`` family (not evadable: a sphere aimed at the
    arm at 0.43 m/s) ended ``stiff at t=0.050s`` with the relative barrier energized; with the moving barrier
    (``terms/moving_barrier.py``) the fabric stays finite and MuJoCo judges the contact."""
    rec = dynamic_record("v000:front_top_left->front_bottom_middle")
    assert rec["evadable"] is False
    assert rec["reason"].startswith("contact mover/"), rec["reason"]
