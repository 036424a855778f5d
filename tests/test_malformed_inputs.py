"""Malformed behaviour, layer, scene and robot files and command-line options, each through the real CLI.

Every case must exit with code 2, report ``FILE:LINE:COL: key.path: message`` (all problems of the file at
once) and never print a traceback. The broken files live in ``tests/data/broken``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fabricctl.cli import app

ROOT = Path(__file__).resolve().parents[1]
BROKEN = ROOT / "tests/data/broken"
RUNNER = CliRunner()

PARTICLES = str(ROOT / "scenes/particles.yaml")
ARM = str(ROOT / "scenes/planar_arm.yaml")
CUBBIES = str(ROOT / "scenes/franka_cubbies.yaml")
GATED = str(ROOT / "behaviors/particles/geometric_gated_vd2.yaml")


def b(name: str) -> str:
    return str(BROKEN / name)


# (argv, [(file name, line or None for "any", key path or None, message fragment), ...])
# line None: the file is a shipped one that others edit; key None: no key to name (an empty file, a list at
# the top level, a command-line option). A YAML syntax error names the key it lies in (read off the text).
CASES: dict[str, tuple[list[str], list[tuple[str, int | None, str | None, str]]]] = {
    # ---- YAML itself
    "bad_yaml_syntax": (
        ["validate", b("bad_yaml_syntax.yaml")],
        [("bad_yaml_syntax.yaml", 5, "objective", "invalid YAML")],
    ),
    "bad_yaml_in_a_list": (
        ["validate", b("bad_yaml_in_list.yaml")],
        [("bad_yaml_in_list.yaml", 10, "layers[0].terms[1].params", "expected ',' or ']'")],
    ),
    "tab_indent": (["validate", b("tab_indent.yaml")], [("tab_indent.yaml", 4, "execution", "tab characters")]),
    "duplicate_key": (["validate", b("duplicate_key.yaml")], [("duplicate_key.yaml", 5, "execution", "duplicate key")]),
    "empty_file": (["validate", b("empty_file.yaml")], [("empty_file.yaml", 1, None, "file is empty")]),
    "top_level_list": (["validate", b("top_level_list.yaml")], [("top_level_list.yaml", 2, None, "must be a mapping")]),
    # ---- behaviour schema (all errors of a file at once)
    "wrong_type": (
        ["validate", b("wrong_type.yaml")],
        [
            ("wrong_type.yaml", 3, "layers", "expected a list, found an integer"),
            ("wrong_type.yaml", 7, "objective.params.k", "expected a number, found a string"),
        ],
    ),
    "unknown_top_key": (
        ["validate", b("unknown_top_key.yaml")],
        [("unknown_top_key.yaml", 3, "objectve", "did you mean 'objective'?")],
    ),
    "unknown_term_key": (
        ["validate", b("unknown_term_key.yaml")],
        [("unknown_term_key.yaml", 8, "layers[0].terms[0].parms", "did you mean 'params'?")],
    ),
    "unknown_term_type": (
        ["validate", b("unknown_term_type.yaml")],
        [("unknown_term_type.yaml", 5, "objective.type", "did you mean 'attraction'?")],
    ),
    "unknown_param": (
        ["validate", b("unknown_param.yaml")],
        [("unknown_param.yaml", 8, "layers[0].terms[0].params.k_bb", "did you mean 'k_b'?")],
    ),
    "nan_param": (
        ["validate", b("nan_param.yaml")],
        [("nan_param.yaml", 6, "objective.params.k", "must be a finite number")],
    ),
    "out_of_range": (
        ["validate", b("out_of_range.yaml")],
        [("out_of_range.yaml", 8, "layers[0].terms[0].params.k_b", "allowed range: 0 < value <= 10000")],
    ),
    "negative_damping": (
        ["validate", b("negative_damping.yaml")],
        [("negative_damping.yaml", 4, "execution.beta", "must be greater than 0")],
    ),
    "unknown_law": (
        ["validate", b("unknown_law.yaml")],
        [("unknown_law.yaml", 4, "execution", "did you mean 'speed_control'?")],
    ),
    # ---- composition: layers, extends, names
    "empty_layer": (
        ["validate", b("empty_layer.yaml")],
        [("empty_layer.yaml", 5, "layers[0].terms", "expected at least 1 items, found 0")],
    ),
    "empty_layer_file": (
        ["validate", b("empty_layer_file.yaml")],
        [("empty.yaml", 4, "terms", "expected at least 1 items, found 0")],
    ),
    "layer_file_typo": (
        ["validate", b("layers/typo.yaml")],
        [("typo.yaml", 4, "term", "did you mean 'terms'?")],
    ),
    "missing_layer_file": (
        ["validate", b("missing_layer_file.yaml")],
        [("missing_layer_file.yaml", 3, "layers[0]", "layer file not found")],
    ),
    "missing_extends": (
        ["validate", b("missing_extends.yaml")],
        [("missing_extends.yaml", 2, "extends", "file not found")],
    ),
    "circular_extends": (
        ["validate", b("circular_a.yaml")],
        [("circular_b.yaml", 2, "extends", "circular extends: circular_a.yaml -> circular_b.yaml -> circular_a.yaml")],
    ),
    "duplicate_term_names": (
        ["validate", b("duplicate_term_names.yaml")],
        [("duplicate_term_names.yaml", 9, "layers[1].terms[0].name", "duplicate term name 'circle'")],
    ),
    "unknown_disable": (
        ["validate", b("unknown_disable.yaml")],
        [("unknown_disable.yaml", 9, "disable[0]", "did you mean 'circle'?")],
    ),
    "unknown_override": (
        ["validate", b("unknown_override.yaml")],
        [("unknown_override.yaml", 6, "overrides.gaol", "did you mean 'goal'?")],
    ),
    "bad_override_param": (
        ["validate", b("bad_override_param.yaml")],
        [("bad_override_param.yaml", 6, "overrides.goal.k", "must be greater than 0")],
    ),
    # ---- behaviour against a scene (compile stage)
    "unknown_frame": (
        ["validate", b("unknown_frame.yaml"), "--scene", ARM],
        [("unknown_frame.yaml", 6, "objective.params.frame", "did you mean 'tcp'? valid frames: base, ee")],
    ),
    "unknown_points": (
        ["validate", b("unknown_points.yaml"), "--scene", ARM],
        [("unknown_points.yaml", 9, "layers[0].terms[0].params.points[1]", "did you mean 'link2_b'?")],
    ),
    "frame_on_point_system": (
        ["validate", b("frame_on_point.yaml"), "--scene", PARTICLES],
        [("frame_on_point.yaml", 6, "objective.params.frame", "a point: it has no frame 'tcp'")],
    ),
    "configuration_length": (
        ["validate", b("configuration_length.yaml"), "--scene", ARM],
        [("configuration_length.yaml", 8, "layers[0].terms[0].params.configuration", "the system has 3 joints")],
    ),
    "unknown_frame_via_scene": (
        ["validate", b("scene_unknown_frame.yaml")],
        [("unknown_frame.yaml", 6, "objective.params.frame", "unknown frame 'tcpp'")],
    ),
    "unknown_frame_on_run": (
        ["run", ARM, "-b", b("unknown_frame.yaml")],
        [("unknown_frame.yaml", 6, "objective.params.frame", "unknown frame 'tcpp'")],
    ),
    "unknown_points_on_tree": (
        ["tree", ARM, "-b", b("unknown_points.yaml")],
        [("unknown_points.yaml", 9, "layers[0].terms[0].params.points[1]", "unknown frame 'lnk2_b'")],
    ),
    "nan_on_check": (
        ["check", b("nan_param.yaml"), "--scene", PARTICLES],
        [("nan_param.yaml", 6, "objective.params.k", "finite")],
    ),
    # ---- scenes
    "scene_negative_mass": (
        ["validate", b("scene_negative_mass.yaml")],
        [("scene_negative_mass.yaml", 4, "system.mass", "must be greater than 0")],
    ),
    "scene_base_pose_length": (
        ["validate", b("scene_base_pose_length.yaml")],
        [("scene_base_pose_length.yaml", 6, "system.base_pose", "expected at least 3 items, found 2")],
    ),
    "scene_unknown_obstacle_type": (
        ["validate", b("scene_unknown_obstacle_type.yaml")],
        [("scene_unknown_obstacle_type.yaml", 5, "obstacles[0]", "valid type values: box, capsule, circle, cylinder")],
    ),
    "scene_bad_motion": (
        ["validate", b("scene_bad_motion.yaml")],
        [
            ("scene_bad_motion.yaml", 5, "obstacles[0].motion", "exactly one of `velocity`, `waypoints` or `circle`"),
            ("scene_bad_motion.yaml", 6, "obstacles[1]", "motion.waypoints[0]: expected 2 coordinates"),
            ("scene_bad_motion.yaml", 9, "problems[0]", "goal_changes[0].position: expected 2 coordinates"),
        ],
    ),
    "scene_dt_out_of_range": (
        ["validate", b("scene_dt_out_of_range.yaml")],
        [
            ("scene_dt_out_of_range.yaml", 5, "integrator.method", "did you mean 'rk4'?"),
            ("scene_dt_out_of_range.yaml", 5, "integrator.dt", "allowed range: 0 < value <= 0.1"),
        ],
    ),
    "scene_missing_robot": (
        ["validate", b("scene_missing_robot.yaml")],
        [("scene_missing_robot.yaml", 5, "system.robot", "robot file not found")],
    ),
    "scene_missing_duration": (
        ["validate", b("scene_missing_duration.yaml")],
        [("scene_missing_duration.yaml", 2, "duration", "missing required key 'duration'")],
    ),
    "scene_problem_sizes": (
        ["validate", b("scene_problem_sizes.yaml")],
        [
            ("scene_problem_sizes.yaml", 8, "problems[0].start", "expected 2 coordinates, found 3"),
            ("scene_problem_sizes.yaml", 9, "problems[1].id", "duplicate problem id 'p0'"),
            ("scene_problem_sizes.yaml", 9, "problems[1].obstacles[0]", "no obstacle 1"),
        ],
    ),
    "scene_missing_behavior": (
        ["validate", b("scene_missing_behavior.yaml")],
        [("scene_missing_behavior.yaml", 5, "behavior", "behaviour file not found")],
    ),
    "scene_with_broken_robot": (
        ["validate", b("scene_bad_robot.yaml")],
        [("robot_unknown_parent.yaml", 8, "collision_points[1].parent", "unknown frame 'lnk2'")],
    ),
    # ---- robot files
    "robot_bad_key": (
        ["validate", b("robot_bad_key.yaml")],
        [("robot_bad_key.yaml", 5, "tcp_frame", "unknown key 'tcp_frame'")],
    ),
    "robot_unknown_parent": (
        ["validate", b("robot_unknown_parent.yaml")],
        [("robot_unknown_parent.yaml", 8, "collision_points[1].parent", "did you mean 'link2'?")],
    ),
    "robot_negative_radius": (
        ["validate", b("robot_negative_radius.yaml")],
        [("robot_negative_radius.yaml", 7, "collision_points[0].radius", "must be greater than 0")],
    ),
    "robot_unknown_joint_and_sizes": (
        ["validate", b("robot_unknown_joint.yaml")],
        [
            ("robot_unknown_joint.yaml", 4, "locked_joints.joint4", "did you mean 'joint3'?"),
            ("robot_unknown_joint.yaml", 6, "default_configuration", "expected 3 values"),
        ],
    ),
    "robot_missing_urdf": (
        ["validate", b("robot_missing_urdf.yaml")],
        [("robot_missing_urdf.yaml", 3, "urdf", "URDF not found")],
    ),
    # ---- command-line options
    "set_without_equals": (
        ["validate", GATED, "--set", "execution.v_d"],
        [("--set", 1, "execution.v_d", "expected KEY.PATH=VALUE")],
    ),
    "set_bad_key_path": (
        ["run", PARTICLES, "--set", "layers[x].name=a"],
        [("--set", 1, "layers[x].name", "list index must be an integer")],
    ),
    "set_out_of_range": (
        ["run", PARTICLES, "--set", "execution.v_d=-2"],
        [("--set", 1, "execution.v_d", "must be greater than 0")],
    ),
    "set_unknown_key": (
        ["run", PARTICLES, "--set", "execution.vd=3"],
        [("--set", 1, "execution.vd", "did you mean 'v_d'?")],
    ),
    "unknown_cubby_from_to": (
        ["run", CUBBIES, "--from", "front_top_lef", "--to", "right_low,lft_high"],
        [
            ("franka_cubbies.yaml", None, "cubbies.sets", "unknown cubby 'front_top_lef' given to --from"),
            ("franka_cubbies.yaml", None, "cubbies.sets", "did you mean 'left_high'?"),
        ],
    ),
    "unknown_problem_id": (
        ["run", PARTICLES, "--problem", "p99"],
        [("particles.yaml", None, "problems", "no problem 'p99'")],
    ),
    "bad_layers_option": (
        ["run", PARTICLES, "--layers", "one"],
        [("--layers", 1, None, "expected layer numbers")],
    ),
}


def test_at_least_25_malformed_inputs():
    assert len(CASES) >= 25


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_input_is_reported_with_position(case):
    argv, expected = CASES[case]
    result = RUNNER.invoke(app, argv)
    out = result.output
    assert result.exit_code == 2, f"exit {result.exit_code}, output:\n{out}\n{result.exception!r}"
    assert "Traceback" not in out
    lines = out.splitlines()
    for fname, line, key, fragment in expected:
        line_re = r"\d+" if line is None else str(line)
        where = rf"(?:^|/){re.escape(fname)}:{line_re}:\d+: "
        where += rf"{re.escape(key)}: " if key is not None else ""
        heads = [i for i, text in enumerate(lines) if re.search(where, text)]
        assert heads, f"no line matching {where!r} in:\n{out}"
        # the fragment is in the message or its hint (the lines up to the next issue)
        blocks = ["\n".join(lines[i : i + 3]) for i in heads]
        assert any(fragment in blk for blk in blocks), f"{fragment!r} not near {where!r} in:\n{out}"


def test_every_error_of_a_file_at_once_and_every_file_reported():
    result = RUNNER.invoke(app, ["validate", b("wrong_type.yaml"), GATED, b("unknown_law.yaml")])
    assert result.exit_code == 2
    assert "wrong_type.yaml:3:9: layers:" in result.output
    assert "wrong_type.yaml:7:15: objective.params.k:" in result.output
    assert f"{GATED}: ok" in result.output
    assert "unknown_law.yaml:4:18: execution:" in result.output


def test_shipped_files_validate():
    files = sorted(str(p) for p in (ROOT / "behaviors").rglob("*.yaml")) + sorted(
        str(p) for p in (ROOT / "scenes").glob("*.yaml")
    )
    result = RUNNER.invoke(app, ["validate", *files])
    assert result.exit_code == 0, result.output
    assert result.output.count(": ok (") == len(files)


def test_unknown_kind_of_file(tmp_path):
    p = tmp_path / "what.yaml"
    p.write_text("colour: blue\n")
    result = RUNNER.invoke(app, ["validate", str(p)])
    assert result.exit_code == 2
    assert f"{p}:1:1: cannot tell what kind of file this is" in result.output


def test_missing_file_on_the_command_line():
    result = RUNNER.invoke(app, ["validate", b("no_such_file.yaml")])
    assert result.exit_code == 2
    assert "no_such_file.yaml: file not found" in result.output
    assert "Traceback" not in result.output
