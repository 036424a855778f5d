"""The public API: ``fabricctl.Controller`` built from files or objects, checked inputs, its reference, the same bits
as the CLI, and the examples (short horizons)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import fabricctl
from fabricctl.cli import app
from fabricctl.config.load import load_behavior
from fabricctl.experiments.checks import load_scene_runtime
from fabricctl.experiments.sweep import DETERMINISTIC_EXCLUDE, trajectory_digest
from fabricctl.sim.runner import run

ROOT = Path(__file__).resolve().parents[1]
GENERIC, PANDA = ROOT / "behaviors/franka/generic.yaml", ROOT / "behaviors/robots/panda.yaml"
START = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
TABLE = {"type": "box", "name": "table", "center": [0.55, 0.0, 0.05], "size": [0.5, 0.9, 0.04], "rpy": [0, 0, 0.2]}
POST = {"type": "cylinder", "name": "post", "center": [0.3, -0.35, 0.4], "radius": 0.03, "height": 0.6}


@pytest.fixture(scope="module")
def controller():
    return fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.25, 0.45], obstacles=[TABLE, POST])


def test_the_package_exports_its_api_lazily():
    code = "import sys, fabricctl; print(int('mujoco' in sys.modules or 'pinocchio' in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"  # `import fabricctl` (and so the CLI's start) loads no heavy module
    assert set(fabricctl.__all__) >= {"Controller", "ReferenceStream", "Integration", "load_behavior", "ConfigError"}
    for name in fabricctl.__all__:
        assert getattr(fabricctl, name) is not None
    assert (ROOT / "fabricctl/py.typed").exists()


@pytest.mark.parametrize(("q", "qd", "says"), [
    (np.zeros(6), np.zeros(7), "q: expected shape (7,), got (6,)"),
    (np.zeros((1, 7)), np.zeros(7), "q: expected shape (7,), got (1, 7)"),
    (START, [0, 0, np.nan, 0, 0, 0, 0], "qd: not finite at index 2"),
    (START, [0, 0, 0, np.inf, 0, 0, 0], "qd: not finite at index 3"),
    ("seven", np.zeros(7), "q: expected 7 numbers"),
    (np.zeros(7) + 0.1j, np.zeros(7), "q: expected 7 numbers"),
])  # fmt: skip
def test_bad_states_are_clear_errors(controller, q, qd, says):
    with pytest.raises(ValueError, match="^" + says.replace("(", r"\(").replace(")", r"\)")):
        controller.accel(q, qd)


def test_bad_construction_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="unknown frame 'panda_hnd'; did you mean 'panda_hand'"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2, 0.4], frame="panda_hnd")
    with pytest.raises(ValueError, match=r"goal: expected shape \(3,\)"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2])
    with pytest.raises(ValueError, match=r"orientation: not finite"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2, 0.4], frame="panda_hand",
                                        orientation=[1, 0, np.nan, 0])  # fmt: skip
    with pytest.raises(ValueError, match=r"obstacles\[0\]"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2, 0.4], obstacles=[{"type": "box"}])
    with pytest.raises(fabricctl.ConfigError, match="--set:1:18: overrides.goal.k: -1 is out of range"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2, 0.4], sets=["overrides.goal.k=-1"])
    with pytest.raises(ValueError, match="orientation: a pose goal names its frame"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2, 0.4], orientation=[1, 0, 0, 0])
    with pytest.raises(ValueError, match=r"base_pose: not finite at index 0"):
        fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.2, 0.4], base_pose=[np.nan, 0, 0])


def test_bad_updates_are_clear_errors(controller):
    """A bad runtime input is refused before the fabric is touched: the next tick is the one before it."""
    q, qd = np.array(START), np.linspace(-0.2, 0.2, 7)
    before = controller.accel(q, qd)
    cases = [
        (ValueError, r"goal: not finite at index 1", lambda: controller.set_goal([0.5, np.nan, 0.4])),
        (ValueError, r"goal: expected shape \(3,\), got \(2,\)", lambda: controller.set_goal([0.5, 0.4])),
        (TypeError, r"index: an obstacle's position in the world \(an int\), got 'a'",
         lambda: controller.set_obstacle_pose("a", [0.0, 0.0, 0.0])),
        (TypeError, r"got 1.0", lambda: controller.set_obstacle_pose(1.0, [0.0, 0.0, 0.0])),
        (ValueError, r"index: the world has 2 obstacles, not one numbered -1",
         lambda: controller.set_obstacle_pose(-1, [0.0, 0.0, 0.0])),
        (ValueError, r"center: not finite at index 1", lambda: controller.set_obstacle_pose(0, [0.5, np.nan, 0.0])),
        (ValueError, r"orientation: a quaternion \(w, x, y, z\) must not be zero",
         lambda: controller.set_obstacle_pose(0, [0.5, 0.0, 0.0], [0, 0, 0, 0])),
        (ValueError, r"orientation: expected shape \(4,\)",
         lambda: controller.set_obstacle_pose(0, [0.5, 0, 0], [1, 0, 0])),
        (ValueError, r"velocity: not finite",
         lambda: controller.set_obstacle_pose(0, [0.5, 0, 0], velocity=[0, np.inf, 0])),
    ]  # fmt: skip
    for error, says, call in cases:
        with pytest.raises(error, match=says):
            call()
    np.testing.assert_array_equal(controller.accel(q, qd), before)
    controller.set_obstacle_pose(np.int64(1), POST["center"])  # a numpy integer is an index
    np.testing.assert_array_equal(controller.accel(q, qd), before)


def test_a_velocity_for_an_obstacle_compiled_static_warns_once():
    """A static obstacle given a velocity keeps the static barrier (unbounded demand on a slow arm): a warning
    naming the fix, once per obstacle; one declared moving (``motion:``) gets the bounded barrier, no warning."""
    sphere = {"type": "sphere", "center": [0.62, 0.6, 0.45], "radius": 0.06}
    static = fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, -0.2, 0.45], obstacles=[sphere])
    with pytest.warns(RuntimeWarning, match="declare it moving"):
        static.set_obstacle_pose(0, [0.62, 0.59, 0.45], velocity=[0.0, -0.3, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        static.set_obstacle_pose(0, [0.62, 0.58, 0.45], velocity=[0.0, -0.3, 0.0])  # once
        static.set_obstacle_pose(0, [0.62, 0.58, 0.45])  # a pose alone: a moved static obstacle
        declared = fabricctl.Controller.from_files(
            GENERIC, PANDA, goal=[0.5, -0.2, 0.45], obstacles=[sphere | {"motion": {"velocity": [0.0, -0.3, 0.0]}}]
        )
        declared.set_obstacle_pose(0, [0.62, 0.59, 0.45], velocity=[0.0, -0.3, 0.0])


def test_a_behaviour_given_as_an_object_compiles_to_the_same_fabric():
    loaded = load_behavior(GENERIC)
    q, qd = np.array(START) + 0.1, np.linspace(-0.2, 0.3, 7)
    accels = []
    for behaviour in (GENERIC, loaded, loaded.config, loaded.config.model_dump()):
        ctl = fabricctl.Controller.from_files(behaviour, PANDA, goal=[0.5, 0.25, 0.45], obstacles=[TABLE])
        accels.append(ctl.accel(q, qd))
    for a in accels[1:]:
        np.testing.assert_array_equal(a, accels[0])


def test_with_goal_equals_a_controller_compiled_with_that_goal(controller):
    other = [0.45, -0.3, 0.35]
    fresh = fabricctl.Controller.from_files(GENERIC, PANDA, goal=other, obstacles=[TABLE, POST])
    q, qd = np.array(START) - 0.05, np.linspace(0.3, -0.1, 7)
    np.testing.assert_array_equal(controller.with_goal(other).accel(q, qd), fresh.accel(q, qd))
    assert not np.array_equal(controller.accel(q, qd), fresh.accel(q, qd))


def test_the_stream_is_the_reference_at_each_control_tick(controller):
    stream = controller.stream(START, period=0.002)
    reference = controller.reference(START)
    for k in range(1, 40):
        q, qd, qdd = stream.step()
        rq, rv, ra, sigma = reference.at(np.array([k * 0.002]))
        np.testing.assert_array_equal(q, rq[0])
        np.testing.assert_array_equal(qd, rv[0])
        np.testing.assert_array_equal(qdd, ra[0])
    assert stream.t == pytest.approx(39 * 0.002)
    free = controller.stream(START, period=0.002, time_scaling=False)
    free.step()
    assert free.sigma[0] == 1.0 and stream.sigma[0] < 1.0  # the Panda's rated limits slow the clock at the start


# ---------------------------------------------------------------------------------- the CLI's bits


def _cli_digests(tmp_path: Path, *args: str) -> dict[str, str]:
    out = tmp_path / "cli"
    r = CliRunner().invoke(app, ["run", *args, "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    digests = {}
    for f in sorted((out / "trajectories").glob("*.npz")):
        digests[f.stem] = trajectory_digest(dict(np.load(f)))
    return digests


def _library_run(runtime, controller, problem):
    """The problem run in the scene's MuJoCo model by the runner, tracking ``controller``'s reference."""
    runtime.sim.enable_obstacles([g for i in runtime.world_indices(problem) for g in runtime.obstacle_geoms[i]])
    runtime.sim.site = runtime.tcp_site
    target = np.array(problem.position(), dtype=float)
    return run(problem.id, controller, runtime.sim, np.array(problem.start), target, runtime.settings)


def test_a_loop_of_accel_begins_its_run_as_the_reference_does():
    ctl = fabricctl.Controller.from_files(ROOT / "behaviors/franka/generic_planned.yaml", PANDA,
                                          goal=[0.5, 0.25, 0.45], obstacles=[TABLE, POST])  # fmt: skip
    q0, zero = np.array(START), np.zeros(7)
    with pytest.raises(RuntimeError, match="begin"):
        ctl.accel(q0, zero)  # the planner layer has no path before the run's start
    notes = ctl.begin(q0)
    assert any("planned a path" in n for n in notes), notes
    loop = ctl.accel(q0, zero)
    np.testing.assert_array_equal(loop, ctl.reference(q0).A[0])  # the runner's first knot: the same fabric
    ctl.set_goal([0.45, -0.2, 0.5])
    with pytest.raises(RuntimeError, match="begin"):
        ctl.accel(q0, zero)  # a moved goal dropped the path


def test_a_controller_built_from_files_runs_the_bits_of_the_cli(tmp_path):
    scene = {
        "name": "library", "system": {"type": "robot", "robot": str(PANDA)}, "duration": 0.4,
        "integrator": {"method": "rk43", "dt": 0.005}, "tracking": {"dt": 0.001},
        "behavior": str(GENERIC), "obstacles": [TABLE, POST],
        "problems": [{"id": "reach", "start": START, "target": [0.5, 0.25, 0.45]}],
    }  # fmt: skip
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(scene))
    cli = _cli_digests(tmp_path, str(path))
    _, _, runtime = load_scene_runtime(path)
    problem = runtime.problem("reach")
    ctl = fabricctl.Controller.from_files(GENERIC, PANDA, goal=problem.target, obstacles=[TABLE, POST],
                                          integration=runtime.settings.integration)  # fmt: skip
    assert trajectory_digest(_library_run(runtime, ctl, problem).trajectory) == cli["reach"]


def test_a_scene_run_through_the_library_is_the_cli_sweep_record(tmp_path):
    """``fabricctl.load_scene`` → ``Scene.problems`` → ``fabricctl.run_problem`` gives ``fabricctl sweep``'s records
    (every field but ``wall_s``) on two cubby pairs, with the base at the scene's pose and moved."""
    data = yaml.safe_load((ROOT / "scenes/franka_cubbies.yaml").read_text())
    data["system"]["robot"], data["behavior"] = str(PANDA), str(ROOT / "behaviors/franka/cubbies.yaml")
    data["splits"] = {"few": {"pairs": [["front_top_left", "right_low"], ["left_high", "front_bottom_middle"]],
                              "base_offsets": {"dx": [0.0, -0.1], "dy": [0.0], "dtheta": [0.0]}}}  # fmt: skip
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "sweep"
    r = CliRunner().invoke(app, ["sweep", str(path), "--split", "few", "--workers", "1", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    cli = {rec["id"]: rec for rec in map(json.loads, (out / "results.jsonl").read_text().splitlines())}
    scene = fabricctl.load_scene(path)
    problems = scene.problems("few")
    assert [p.id for p in problems] == list(cli) and len(problems) == 4
    for problem in problems:
        record = fabricctl.run_problem(scene, problem)
        assert record["trajectory_sha1"] == cli[problem.id]["trajectory_sha1"] is not None
        assert {k: v for k, v in record.items() if k not in DETERMINISTIC_EXCLUDE} == {
            k: v for k, v in cli[problem.id].items() if k not in DETERMINISTIC_EXCLUDE
        }
    ctl = scene.controller(problems[0])
    assert isinstance(ctl, fabricctl.Controller)
    np.testing.assert_array_equal(ctl.goal.position, scene._worker.runtime((0.0, 0.0, 0.0)).cubbies["right_low"].target)
    q0 = scene.start(problems[0])
    assert np.isfinite(ctl.accel(q0, np.zeros(7))).all()
    with pytest.raises(KeyError, match="no problem 'nowhere'"):
        scene.problem("nowhere")
    with pytest.raises(ValueError, match="no split named 'vlidation'"):
        scene.problems("vlidation")


# ---------------------------------------------------------------------------------- the examples


@pytest.mark.parametrize("example", ["mujoco_loop.py", "reference_generator.py", "moving_obstacle.py"])
def test_the_examples_run(example):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, str(ROOT / "examples" / example), "--seconds", "0.05"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    result = yaml.safe_load(out.stdout.strip().splitlines()[-1].replace("'", '"'))
    assert result["seconds"] == pytest.approx(0.05)
    json.dumps(result)


def test_the_public_modules_type_check():
    pytest.importorskip("mypy")
    out = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr


def test_set_goal_and_moving_an_obstacle_equal_a_fresh_compile():
    """Runtime inputs: after ``set_goal`` (a pose goal) and ``set_obstacle_pose`` (the post: the world's second
    obstacle, the fabric's first solid) the next accelerations are those of a controller compiled with them."""
    quat, other_quat = [0.0, 1.0, 0.0, 0.0], [0.0, 0.9238795, 0.3826834, 0.0]
    ctl = fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.25, 0.45], frame="panda_hand",
                                          orientation=quat, obstacles=[TABLE, POST])  # fmt: skip
    moved_post = {**POST, "center": [0.35, -0.3, 0.45], "rpy": [0.3, 0.0, 0.0]}
    fresh = fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.45, -0.2, 0.5], frame="panda_hand",
                                            orientation=other_quat, obstacles=[TABLE, moved_post])  # fmt: skip
    q, qd = np.array(START), np.linspace(-0.3, 0.3, 7)
    before = ctl.accel(q, qd)
    ctl.set_goal([0.45, -0.2, 0.5], other_quat)
    ctl.set_obstacle_pose(1, moved_post["center"], fresh.world[1].quat)
    after = ctl.accel(q, qd)
    assert not np.allclose(before, after)
    np.testing.assert_array_equal(after, fresh.accel(q, qd))
    np.testing.assert_array_equal(ctl.fabric.reference_accel(q, qd), fresh.fabric.reference_accel(q, qd))
    np.testing.assert_array_equal(ctl.goal.position, fresh.goal.position)
    with pytest.raises(ValueError, match="index: the world has 2 obstacles"):
        ctl.set_obstacle_pose(2, [0, 0, 0])
    point = fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.25, 0.45])
    with pytest.raises(ValueError, match="compiled for a position goal"):
        point.set_goal([0.5, 0.2, 0.4], quat)


def test_set_obstacles_moves_the_whole_world_as_a_recompile_would():
    """``set_obstacles`` with every obstacle at a new pose (scene-file mappings) equals a controller compiled with
    that world; another number, kind or size of obstacles is refused and leaves the world as it was."""
    ctl = fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.25, 0.45], obstacles=[TABLE, POST])
    moved = [{**TABLE, "center": [0.6, 0.05, 0.04], "rpy": [0.0, 0.0, -0.1]},
             {**POST, "center": [0.35, -0.3, 0.45], "rpy": [0.3, 0.0, 0.0]}]  # fmt: skip
    fresh = fabricctl.Controller.from_files(GENERIC, PANDA, goal=[0.5, 0.25, 0.45], obstacles=moved)
    q, qd = np.array(START), np.linspace(-0.3, 0.3, 7)
    before = ctl.accel(q, qd)
    bad = [
        ([moved[0]], r"obstacles: the world has 2 obstacles, got 1"),
        ([moved[0], {**moved[1], "radius": 0.05}], r"obstacles\[1\]: radius 0.05, compiled 0.03"),
        ([moved[1], moved[0]], r"obstacles\[0\]: a solid where the world has a box"),
        ([{**moved[0], "size": [0.5, 0.9, 0.05]}, moved[1]], r"obstacles\[0\]: size"),
    ]
    for obstacles, says in bad:
        with pytest.raises(ValueError, match=says):
            ctl.set_obstacles(obstacles)
    np.testing.assert_array_equal(ctl.accel(q, qd), before)
    ctl.set_obstacles(moved)
    after = ctl.accel(q, qd)
    assert not np.allclose(before, after)
    np.testing.assert_array_equal(after, fresh.accel(q, qd))
    np.testing.assert_array_equal(ctl.fabric.reference_accel(q, qd), fresh.fabric.reference_accel(q, qd))
    assert [o.name for o in ctl.world] == ["table", "post"]
    np.testing.assert_array_equal(ctl.world[1].center, fresh.world[1].center)
