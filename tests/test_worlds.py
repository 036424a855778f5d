"""Worlds beyond the shelf (issue 14): obstacles of every shape through coal (equal to the sphere-box fast path
on boxes, to MuJoCo's ``mj_geomDistance`` for every shape, Jacobians equal to finite differences), per-problem
worlds for the fabric, MuJoCo and ``validate``, pose goals with the orientation attraction, and the robometrics
import."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from fabricctl.cli import app
from fabricctl.config.errors import ConfigError
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.checks import load_scene_runtime
from fabricctl.experiments.design_check import run_check
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.geometry import Box, Solid, rpy_quat
from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.maps.frame import FrameOffsetPoint
from fabricctl.maps.shapes import SpheresToShapes
from fabricctl.sim.scene_model import add_obstacles, new_spec
from tests.helpers import check_map

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "tests/data/robometrics/demo_set.yaml"  # with its licences (LICENSE, Licenses, README.md)
RNG = np.random.default_rng(14)
RUNNER = CliRunner()


@pytest.fixture(scope="module")
def cubbies():
    cfg, _ = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    return SceneRuntime.build(cfg, ROOT / "scenes")


class Prepared:
    """A map on the robot's kinematics, updated first (as the tree's prepare step does)."""

    def __init__(self, kin, m):
        self.kin, self.m, self.dim = kin, m, m.dim

    def __call__(self, q, qd):
        self.kin.update(q, qd)
        return self.m(q, qd)


def cube(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward triangles of the axis-aligned box ``[lo, hi]``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    V = np.array([[(hi if i & 1 else lo)[0], (hi if i & 2 else lo)[1], (hi if i & 4 else lo)[2]] for i in range(8)])
    F = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ]
    return V, np.array(F)


def write_obj(path: Path, parts: list[tuple[np.ndarray, np.ndarray]]) -> None:
    lines, base = [], 0
    for V, F in parts:
        lines += [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in V]
        lines += [f"f {a + base + 1} {b + base + 1} {c + base + 1}" for a, b, c in F]
        base += len(V)
    path.write_text("\n".join(lines) + "\n")


def shapes() -> list[Box | Solid]:
    two = [cube([-0.1, -0.1, -0.1], [0.1, 0.1, 0.1]), cube([0.2, -0.05, -0.05], [0.3, 0.05, 0.05])]
    V = np.vstack([two[0][0], two[1][0]])
    F = np.vstack([two[0][1], two[1][1] + 8])
    return [
        Box(np.array([0.55, 0.1, 0.45]), np.array([0.1, 0.3, 0.05]), name="box", quat=rpy_quat(0.4, -0.3, 0.9)),
        Solid("sphere", np.array([0.4, -0.3, 0.6]), radius=0.08, name="sphere"),
        Solid("cylinder", np.array([0.5, 0.25, 0.55]), rpy_quat(0.3, 0.2, 0.1), 0.05, 0.4, name="cylinder"),
        Solid("capsule", np.array([0.35, -0.25, 0.35]), rpy_quat(1.0, 0.2, 0.1), 0.04, 0.3, name="capsule"),
        Solid("mesh", np.array([0.3, 0.35, 0.7]), rpy_quat(0.2, 0.5, 0.0), vertices=V, faces=F, name="mesh"),
        Solid("mesh", np.array([0.6, -0.1, 0.8]), vertices=V, faces=F, convex=True, name="hull"),
    ]


def test_coal_equals_the_box_fast_path_to_1e9(cubbies):
    """On the 40 cubby walls the coal map equals the vectorised sphere-box map: distances, Jacobians and
    curvature terms (also at states where spheres overlap walls, y < 0)."""
    robot = cubbies.system.robot
    kin = robot.kinematics()
    names = [p.name for p in robot.collision_points]
    radii = np.array([p.radius for p in robot.collision_points])
    boxes = cubbies.boxes
    fast = SpheresToBoxes(
        kin,
        names,
        radii,
        np.array([b.center for b in boxes]),
        np.array([b.rotation() for b in boxes]),
        np.array([0.5 * b.size for b in boxes]),
        0.015,
    )
    slow = SpheresToShapes(kin, names, radii, boxes, 0.015)
    overlaps = 0
    for name in ("front_top_left", "left_low", "right_high", "front_bottom_middle"):
        q = cubbies.start_configuration(name) + RNG.normal(scale=0.05, size=7)
        qd = RNG.normal(size=7)
        kin.update(q, qd)
        a, b = fast(q, qd), slow(q, qd)
        overlaps += int((a[0] < 0).sum())
        for x, y in zip(a, b, strict=True):
            np.testing.assert_allclose(y, x, rtol=0, atol=1e-9)
    assert overlaps > 0  # the comparison covered spheres inside walls


def test_shape_distances_have_exact_jacobians(cubbies):
    robot = cubbies.system.robot
    kin = robot.kinematics()
    m = SpheresToShapes(
        kin,
        [p.name for p in robot.collision_points],
        np.array([p.radius for p in robot.collision_points]),
        shapes(),
        0.01,
    )
    for name in ("front_top_left", "left_high"):
        q = cubbies.start_configuration(name) + RNG.normal(scale=0.05, size=7)
        check_map(Prepared(kin, m), q, RNG.normal(size=7), tol_j=1e-5, tol_c=1e-4)


def test_fabric_distances_equal_mujoco_geom_distance():
    """Sphere to each shape: the fabric's coal distance equals MuJoCo's ``mj_geomDistance`` between the same
    shape as a scene geom and a sphere geom (within 1e-6 m), meshes as MuJoCo meshes (one per part)."""
    world = shapes()
    spec = new_spec(0.001, gravity=False)
    geoms = add_obstacles(spec, world)
    assert geoms[4] == ["mesh", "mesh/1"] and geoms[5] == ["hull"]
    body = spec.worldbody.add_body(name="probe", mocap=True)
    radius = 0.03
    body.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    probe = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "probe")

    class Fixed:
        def frame_id(self, name):
            return 0

    checked = 0
    for s, shape in enumerate(world):
        m = SpheresToShapes(Fixed(), ["p"], np.array([radius]), [shape])
        for _ in range(30):
            p = np.asarray(shape.center) + RNG.normal(size=3) * 0.2
            data.mocap_pos[0] = p
            mujoco.mj_kinematics(model, data)
            ours = float(m.pairs(p[None], np.zeros((1, 3)), np.zeros((1, 3)))[0][0, 0])
            if ours <= 1e-3:
                continue  # MuJoCo's distance is exact outside; inside it reports penetration depths
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in geoms[s]]
            theirs = min(mujoco.mj_geomDistance(model, data, probe, g, 10.0, None) for g in ids)
            assert ours == pytest.approx(theirs, abs=1e-6), shape.name
            checked += 1
    assert checked > 60


def write_world_scene(tmp_path: Path, problems: str) -> Path:
    write_obj(
        tmp_path / "shelf.obj", [cube([0.0, -0.3, 0.0], [0.3, 0.3, 0.02]), cube([0.0, -0.3, 0.3], [0.3, 0.3, 0.32])]
    )
    scene = tmp_path / "world.yaml"
    head = textwrap.dedent(f"""\
        name: world
        system: {{type: robot, robot: {ROOT / "behaviors/robots/panda.yaml"}}}
        obstacles:
          - {{type: box, name: table, center: [0.5, 0.0, 0.1], size: [0.3, 0.6, 0.04], rpy: [0.0, 0.1, 0.2]}}
          - {{type: cylinder, name: post, center: [0.45, -0.35, 0.4], radius: 0.03, height: 0.6}}
          - {{type: mesh, name: shelf, file: shelf.obj, center: [0.5, 0.2, 0.3], orientation: [1, 0, 0, 0]}}
        duration: 1.0
        integrator: {{dt: 0.005}}
        problems:
        """)
    scene.write_text(head + textwrap.indent(problems, "  "))
    return scene


PROBLEMS = textwrap.dedent("""\
    - {id: a, start: [0, -0.785, 0, -2.356, 0, 1.571, 0.785], target: [0.4, 0.0, 0.5], obstacles: [0, post]}
    - {id: b, start: [0, -0.785, 0, -2.356, 0, 1.571, 0.785], target: [0.4, 0.0, 0.5], obstacles: [shelf]}
    """)


def test_two_problems_of_one_scene_see_different_worlds(tmp_path):
    """The fabric gets only a problem's obstacles (boxes on the fast path, other shapes through coal), MuJoCo
    collides only with them, the start check names only them."""
    cfg, _, rt = load_scene_runtime(write_world_scene(tmp_path, PROBLEMS))
    behavior = load_behavior(ROOT / "behaviors/franka/generic.yaml").config
    a, b = rt.problems()
    maps = {}
    for p in (a, b):
        tree = rt.compile(behavior, p, fast=False).tree
        maps[p.id] = {n.name: n.map for n in tree.nodes() if n.name.startswith("walls/")}
    assert set(maps["a"]) == {"walls/distances", "walls/shapes"}
    assert [s.name for s in maps["a"]["walls/shapes"].shapes] == ["post"]
    assert maps["a"]["walls/distances"].centers.shape == (1, 3)
    assert set(maps["b"]) == {"walls/shapes"}
    assert [s.kind for s in maps["b"]["walls/shapes"].shapes] == ["mesh"]
    on = {}
    for p in (a, b):
        rt.sim.enable_obstacles([g for i in rt.world_indices(p) for g in rt.obstacle_geoms[i]])
        m = rt.sim.model
        on[p.id] = {
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in rt.sim.scene_geoms if m.geom_conaffinity[g]
        }
    assert on == {"a": {"table", "post"}, "b": {"shelf", "shelf/1"}}


def test_validate_reports_unknown_obstacles_of_a_problem(tmp_path):
    bad = PROBLEMS.replace("[0, post]", "[3, pots]")
    with pytest.raises(ConfigError) as err:
        load_scene_runtime(write_world_scene(tmp_path, bad))
    text = str(err.value)
    assert "world.yaml:10:98: problems[0].obstacles[0]: no obstacle 3" in text
    assert "problems[0].obstacles[1]: no obstacle named 'pots'" in text and "did you mean 'post'" in text
    result = RUNNER.invoke(app, ["validate", str(tmp_path / "world.yaml")])
    assert result.exit_code == 2 and "Traceback" not in result.output


def test_point_problems_see_their_own_circles():
    cfg, _ = load_scene(ROOT / "scenes/particles.yaml")
    cfg = cfg.model_copy(update={"obstacles": [*cfg.obstacles, cfg.obstacles[0].model_copy(update={"name": "far"})]})
    rt = SceneRuntime.build(cfg, ROOT / "scenes")
    p = rt.problems()[0]
    behavior = load_behavior(ROOT / "behaviors/particles/geometric_gated_vd2.yaml").config
    for sel, n in ((None, len(cfg.obstacles)), (["far"], 1), ([], 0)):
        tree = rt.compile(behavior, p.model_copy(update={"obstacles": sel}), fast=False).tree
        assert sum(1 for node in tree.nodes() if node.name.startswith("root/circle")) == n


def test_frame_offset_point_has_exact_jacobians(cubbies):
    kin = cubbies.system.robot.kinematics()
    m = FrameOffsetPoint(kin, "panda_hand", np.array([0.1, -0.05, 0.08]))
    for _ in range(3):
        q = cubbies.system.robot.lower + RNG.uniform(0.2, 0.8, 7) * (
            cubbies.system.robot.upper - cubbies.system.robot.lower
        )
        check_map(Prepared(kin, m), q, RNG.normal(size=7), tol_j=1e-6, tol_c=1e-5)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("rm") / "demo.yaml"
    result = RUNNER.invoke(
        app, ["import", "robometrics", str(DEMO), "--set", "bookshelf_small_panda", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    return out


def test_import_robometrics_makes_one_scene_with_per_problem_worlds(demo):
    text = demo.read_text()
    assert "MIT" in text.split("name:")[0] and "BSD-3" in text.split("name:")[0]  # the licence note
    cfg, _, rt = load_scene_runtime(demo)
    assert len(cfg.problems) == 5 and cfg.splits["bookshelf_small_panda"].problems == "all"
    assert cfg.success.tolerance == 0.01
    for p in cfg.problems:
        kinds = sorted(rt.obstacles[i].__class__.__name__ for i in rt.world_indices(p))
        assert kinds == ["Box"] * 5 + ["Solid"] * 3 and p.target.frame == "panda_hand"
    assert len({tuple(rt.world_indices(p)) for p in cfg.problems}) == 5


def test_import_robometrics_joins_sets_into_one_scene_with_a_split_per_set(tmp_path):
    """``--set a,b`` and ``--set all`` import several sets into one scene: every problem once, in file order, and
    a split per set listing exactly that set's problems; a set that is not in the file is refused by name."""
    import yaml

    (problem,) = yaml.safe_load(DEMO.read_text())["bookshelf_small_panda"][:1]
    two = tmp_path / "two.yaml"
    two.write_text(yaml.safe_dump({"a": [problem, problem], "b": [problem]}))
    for text in ("a,b", "all"):
        out = tmp_path / f"{text.replace(',', '_')}.yaml"
        result = RUNNER.invoke(app, ["import", "robometrics", str(two), "--set", text, "--out", str(out)])
        assert result.exit_code == 0, result.output
        cfg, _, _ = load_scene_runtime(out)
        assert [p.id for p in cfg.problems] == ["a_0000", "a_0001", "b_0000"]
        assert {k: v.problems for k, v in cfg.splits.items()} == {"a": ["a_0000", "a_0001"], "b": ["b_0000"]}
    strict = tmp_path / "strict.yaml"
    args = ["import", "robometrics", str(two), "--set", "b", "--orientation-tolerance", "15", "--out", str(strict)]
    assert RUNNER.invoke(app, args).exit_code == 0
    assert load_scene_runtime(strict)[0].success.orientation_tolerance_deg == 15.0  # MπNets' rule
    result = RUNNER.invoke(app, ["import", "robometrics", str(two), "--set", "a,c", "--out", str(tmp_path / "x.yaml")])
    assert result.exit_code == 2 and "no problem set 'c'" in result.output and "Traceback" not in result.output


def test_import_robometrics_reports_bad_input(tmp_path):
    result = RUNNER.invoke(
        app, ["import", "robometrics", str(DEMO), "--set", "bookshelf", "--out", str(tmp_path / "x.yaml")]
    )
    assert result.exit_code == 2 and "--set:1:1: no problem set 'bookshelf'" in result.output
    bad = tmp_path / "bad.yaml"
    bad.write_text("s:\n  - start: [0, 0, 0, 0, 0, 0, 0]\n    goal_pose: {frame: panda_hand, position_xyz: [0, 0]}\n")
    result = RUNNER.invoke(app, ["import", "robometrics", str(bad), "--set", "s", "--out", str(tmp_path / "x.yaml")])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "bad.yaml:3:" in result.output and "s[0].goal_pose" in result.output
    assert not (tmp_path / "x.yaml").exists()


def test_a_strict_rule_keeps_the_run_going_until_the_hand_is_turned_too(demo):
    """With ``orientation_tolerance_deg`` a pose goal is reached only within the angle as well: a run that is at
    rest on the position, still off in orientation, is not stopped there (it ends later, turned, or at the time
    limit with a reason that says the orientation); without it, the same run stops at that rest."""
    cfg, _, rt = load_scene_runtime(demo)
    behavior = load_behavior(ROOT / "behaviors/franka/generic.yaml").config
    loose = rt.run_problem(behavior, cfg.problems[0])
    assert loose.success and loose.orientation_error_deg > 5.0  # robometrics' rule: stops at rest, ~12° off
    rt.config = cfg.model_copy(update={"success": cfg.success.model_copy(update={"orientation_tolerance_deg": 5.0})})
    strict = rt.run_problem(behavior, cfg.problems[0])
    assert strict.duration_s > loose.duration_s + 0.1
    if strict.success:
        assert strict.orientation_error_deg <= 5.0
    else:
        assert "off its orientation" in strict.reason or strict.reason.startswith("orientation"), strict.reason


def test_generic_behaviour_passes_the_design_check(demo):
    report = run_check(ROOT / "behaviors/franka/generic.yaml", demo, samples=6, seed=0, sets=[])
    assert report.ok, report.to_dict()
    assert "orientation" in json.dumps(report.to_dict())


def test_pose_goal_reached_with_orientation_error(demo):
    cfg, _, rt = load_scene_runtime(demo)
    behavior = load_behavior(ROOT / "behaviors/franka/generic.yaml").config
    r = rt.run_problem(behavior, cfg.problems[0])
    assert r.success, r.reason
    assert r.final_error < 0.01 and r.orientation_error_deg < 20.0
    assert r.summary()["orientation_error_deg"] == pytest.approx(r.orientation_error_deg, abs=1e-3)
    # the sweep's summary counts both rules from the records: this success within each band above its error
    from fabricctl.experiments.sweep import orientation_summary

    rec = {"id": "a", **r.summary()}
    off = {**rec, "id": "b", "orientation_error_deg": 20.0}  # a success 20° off: in robometrics' rule, not MπNets'
    failed = {**rec, "id": "c", "success": False}
    o = orientation_summary([rec, off, failed])
    below = [b for b in (5.0, 15.0, 30.0) if r.orientation_error_deg < b]
    assert o["n"] == 3 and o["successes"] == 2
    assert o["within"] == {f"{b:g}": (b in below) + (b > 20.0) for b in (5.0, 15.0, 30.0)}
    assert o["success_error_deg_q"][-1] == 20.0 and orientation_summary([{"success": True}]) is None
    strict = cfg.model_copy(update={"success": cfg.success.model_copy(update={"orientation_tolerance_deg": 1.0})})
    rt.config = strict
    pose = cfg.problems[0].target
    rt._judge_orientation(r, pose)
    assert not r.success and r.reason.startswith("orientation")


def test_pose_goal_sites_sit_on_their_frames(tmp_path):
    """MuJoCo measures a pose goal at the frame's own placement, for a link (panda_hand) and for a frame on a
    link (tcp): the goal sites equal Pinocchio's placements."""
    problems = textwrap.dedent("""\
        - {id: a, start: [0, -0.785, 0, -2.356, 0, 1.571, 0.785], target: {frame: tcp, position: [0.4, 0, 0.5]}}
        - {id: b, start: [0, -0.785, 0, -2.356, 0, 1.571, 0.785], target: {frame: panda_hand, position: [0.4, 0, 0.5]}}
        """)
    _, _, rt = load_scene_runtime(write_world_scene(tmp_path, problems))
    q = np.array([0.3, -0.5, 0.2, -2.0, 0.4, 1.8, 0.5])
    rt.sim.reset(q)
    kin = rt.system.kinematics
    kin.update(q, np.zeros(7))
    for frame, site in rt.goal_sites.items():
        placement = kin.placement(frame)
        np.testing.assert_allclose(rt.sim.data.site_xpos[site], placement.translation, atol=1e-9)
        np.testing.assert_allclose(rt.sim.data.site_xmat[site].reshape(3, 3), placement.rotation, atol=1e-9)
    assert set(rt.goal_sites) == {"tcp", "panda_hand"}


def test_validate_reports_an_unreadable_mesh_at_its_key(tmp_path):
    scene = write_world_scene(tmp_path, PROBLEMS)
    (tmp_path / "shelf.obj").write_text("not a mesh\n")
    result = RUNNER.invoke(app, ["validate", str(scene)])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "world.yaml:6:" in result.output and "obstacles[2].file: cannot read the mesh shelf.obj" in result.output


def test_import_robometrics_reads_sets_beyond_the_configuration_limits(tmp_path):
    """A benchmark file is data: 200 problems (more values than a configuration file may hold) are read, a chunk
    is imported with --skip/--limit, and a broken problem deep in the file is reported at its line."""
    import yaml

    (problem,) = yaml.safe_load(DEMO.read_text())["bookshelf_small_panda"][:1]
    big = tmp_path / "big.yaml"
    problems = [json.loads(json.dumps(problem)) for _ in range(200)]  # copies: no YAML aliases
    big.write_text(yaml.safe_dump({"s": problems}))
    out = tmp_path / "chunk.yaml"
    args = ["import", "robometrics", str(big), "--set", "s", "--skip", "190", "--limit", "5", "--out", str(out)]
    result = RUNNER.invoke(app, args)
    assert result.exit_code == 0, result.output
    cfg, _, _ = load_scene_runtime(out)
    assert [p.id for p in cfg.problems] == [f"s_{i:04d}" for i in range(190, 195)]
    broken = [*problems[:150], {**problem, "start": problem["start"][:6]}]
    big.write_text(yaml.safe_dump({"s": broken}))
    before = len(yaml.safe_dump({"s": problems[:150]}).splitlines())  # the lines of the 150 good problems
    result = RUNNER.invoke(app, [*args[:5], "--skip", "150", "--out", str(out)])
    assert result.exit_code == 2 and "s[150].start: List should have at least 7 items" in result.output
    assert int(result.output.split("big.yaml:")[1].split(":")[0]) > before


def test_import_robometrics_refuses_a_scene_the_loader_could_not_read(tmp_path):
    import yaml

    problems = yaml.safe_load(DEMO.read_text())["bookshelf_small_panda"]
    big = tmp_path / "big.yaml"
    big.write_text(yaml.safe_dump({"s": [json.loads(json.dumps(problems[i % 5])) for i in range(100)]}))
    out = tmp_path / "x.yaml"
    result = RUNNER.invoke(app, ["import", "robometrics", str(big), "--set", "s", "--out", str(out)])
    assert result.exit_code == 2 and "--limit:1:1: 100 problems make a scene of" in result.output
    fit = int(result.output.split("import at most ")[1].split()[0])
    result = RUNNER.invoke(
        app, ["import", "robometrics", str(big), "--set", "s", "--limit", str(fit), "--out", str(out)]
    )
    assert result.exit_code == 0 and len(load_scene(out)[0].problems) == fit
