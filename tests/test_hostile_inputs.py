"""Hostile inputs (issue 15): no file can hang, exhaust memory or crash the CLI; resume and concurrent sweeps
never mix results.

Each case runs the real CLI in a subprocess: exit code 2, the message, no traceback. Bombs and huge files are
also measured — wall time < 5 s and peak memory < 500 MB (``resource.getrusage(RUSAGE_CHILDREN)`` of a wrapper
process whose only child is the CLI) — and are rejected while parsing starts (or before the file is opened), so
the bounds hold with wide margins on a loaded 2-core machine.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from fabricctl.config.source import MAX_DEPTH, MAX_FILE_MB, MAX_NODES

ROOT = Path(__file__).resolve().parents[1]
PARTICLES = ROOT / "scenes/particles.yaml"
GATED = ROOT / "behaviors/particles/geometric_gated_vd2.yaml"

# the CLI as a grandchild: the wrapper's RUSAGE_CHILDREN is then the CLI's alone
_MEASURED = """
import json, resource, subprocess, sys, time
t0 = time.perf_counter()
p = subprocess.run([sys.executable, "-c", "from fabricctl.cli import app; app()", *sys.argv[1:]],
                   capture_output=True, text=True, timeout=60)
wall = time.perf_counter() - t0
mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
print(json.dumps({"rc": p.returncode, "out": p.stdout, "err": p.stderr, "wall_s": wall, "mb": mb}))
"""


def measured(*args: str, cwd: Path = ROOT, env: dict | None = None) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", _MEASURED, *map(str, args)],
        capture_output=True, text=True, timeout=90, cwd=cwd, env={**os.environ, **(env or {})},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def rejected(res: dict, *fragments: str) -> str:
    """Exit 2, no traceback, every fragment in the message; returns stderr."""
    err = res["err"]
    assert res["rc"] == 2, (res["rc"], err, res["out"])
    assert "Traceback" not in err, err
    for f in fragments:
        assert f in err, (f, err)
    return err


def cheap(res: dict) -> None:
    assert res["wall_s"] < 5.0, f"took {res['wall_s']:.2f} s"
    assert res["mb"] < 500, f"peaked at {res['mb']:.0f} MB"


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def behaviour_with(tmp_path: Path, extra: str, name: str = "b.yaml") -> Path:
    """The gated particles behaviour (its layer by absolute path) with the top-level lines of ``extra`` added
    or replacing its own."""
    text = GATED.read_text().replace("[obstacle_gated.yaml]", f"[{GATED.parent / 'obstacle_gated.yaml'}]")
    keys = {line.split(":")[0] for line in extra.splitlines() if line[:1].isalpha()}
    kept = [line for line in text.splitlines(keepends=True) if line.split(":")[0] not in keys]
    return write(tmp_path / name, "".join(kept) + extra)


def bomb(levels: int = 9, width: int = 9) -> str:
    """A "billion laughs": level i repeats level i-1 ``width`` times (width**levels nodes expanded)."""
    refs = ["[" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        refs.append("[" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(f"a{i}: &a{i} {r}" for i, r in enumerate(refs)) + "\n"


# --------------------------------------------------------------------------------------------- resource bombs


def test_alias_bomb_in_a_behaviour_file_is_rejected_at_the_alias(tmp_path):
    path = write(tmp_path / "bomb.yaml", "name: bomb\n" + bomb())
    res = measured("validate", path)
    err = rejected(res, f"alias expansion exceeds {MAX_NODES} nodes")
    line, col = err.split(f"{path}:", 1)[1].split(":")[:2]
    assert path.read_text().splitlines()[int(line) - 1][int(col) - 1] == "*"  # at the alias that tips it over
    cheap(res)


def test_alias_bomb_as_a_set_value_points_at_the_option(tmp_path):
    value = "[" + ", ".join(f"&l{i} [" + ", ".join([f"*l{i - 1}" if i else "x"] * 9) + "]" for i in range(9)) + "]"
    assert len(value) < 450
    res = measured("validate", GATED, "--set", "execution.v_d=2", "--set", f"x={value}")
    rejected(res, "--set:2:", f"x: alias expansion exceeds {MAX_NODES} nodes")
    cheap(res)


def test_a_50_mb_file_is_refused_unread_with_the_limit_and_how_to_raise_it(tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "w") as f:
        f.write("name: huge\nlayers:\n")
        f.write("  - x\n" * (50 * 2**20 // 6))
    res = measured("validate", path)
    rejected(res, f"{path}: file is 50 MB, over the limit of {MAX_FILE_MB:g} MB", "FABRICCTL_MAX_FILE_MB")
    cheap(res)


@pytest.mark.parametrize("shape", ["flow", "block"])
def test_a_file_just_under_the_size_limit_stops_at_the_node_limit(tmp_path, shape):
    n = int(0.95 * MAX_FILE_MB * 2**20) // 6
    body = "x: [" + "1, " * n + "1]\n" if shape == "flow" else "layers:\n" + "  - x\n" * n
    path = write(tmp_path / "big.yaml", "name: big\n" + body)
    res = measured("validate", path)
    rejected(res, f"{path}:", f"more than {MAX_NODES} values")
    cheap(res)


def test_the_size_limit_is_the_one_the_environment_sets(tmp_path):
    res = measured("validate", GATED, env={"FABRICCTL_MAX_FILE_MB": "0.0005"})
    rejected(res, "over the limit of 0.0005 MB")


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: Path("/dev/zero"), "is a character device, not a regular file"),
        (lambda d: (os.mkfifo(d / "fifo.yaml"), d / "fifo.yaml")[1], "is a FIFO (named pipe), not a regular file"),
        (lambda d: d, "is a directory, not a file"),
    ],
    ids=["dev_zero", "fifo", "directory"],
)
def test_only_regular_files_are_opened(tmp_path, make, message):
    path = make(tmp_path)
    res = measured("run", PARTICLES, "-b", path)
    rejected(res, f"{path}: {message}")
    cheap(res)


def test_deep_nesting_is_an_error_not_a_recursion_error(tmp_path):
    path = write(tmp_path / "deep.yaml", "name: deep\nx: " + "[" * 10_000 + "]" * 10_000 + "\n")
    res = measured("validate", path)
    rejected(res, f"{path}:2:", f"nesting deeper than {MAX_DEPTH} levels")
    cheap(res)


def test_a_long_extends_chain_is_an_error(tmp_path):
    for i in range(1200):
        write(tmp_path / f"b{i}.yaml", f"extends: b{i + 1}.yaml\n" if i < 1199 else GATED.read_text())
    res = measured("validate", tmp_path / "b0.yaml")
    rejected(res, "extends: extends chain longer than 32 files")
    cheap(res)


# --------------------------------------------------------------------------------------------- symlink loops


def _scene_copy(tmp_path: Path, base: Path, **changes) -> Path:
    data = yaml.safe_load(base.read_text())
    data["behavior"] = str((base.parent / data["behavior"]).resolve())
    if "robot" in data["system"]:
        data["system"]["robot"] = str((base.parent / data["system"]["robot"]).resolve())
    for key, value in changes.items():
        *parents, last = key.split(".")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    return write(tmp_path / f"scene_{base.name}", yaml.safe_dump(data, sort_keys=False))


@pytest.mark.parametrize("where", ["extends", "system.robot", "behavior"])
def test_a_symlink_loop_is_reported_where_it_is_named(tmp_path, where):
    (tmp_path / "loop.yaml").symlink_to("loop.yaml")
    loop = str(tmp_path / "loop.yaml")
    if where == "extends":
        res = measured("validate", behaviour_with(tmp_path, f"extends: {loop}\n"))
    elif where == "system.robot":
        res = measured("validate", _scene_copy(tmp_path, ROOT / "scenes/planar_arm.yaml", **{"system.robot": loop}))
    else:
        res = measured("validate", _scene_copy(tmp_path, PARTICLES, behavior=loop))
    rejected(res, f"{where}: ", f"{loop}: symlink loop")


# --------------------------------------------------------------------------------------------- numeric ranges


@pytest.mark.parametrize(
    ("edit", "where", "bound"),
    [
        ({"duration": 1e308}, "duration", "0 < value <= 3600"),
        ({"tracking.kp": 1e308}, "tracking.kp", "0 <= value <= 1000000"),
    ],
)
def test_scene_numbers_out_of_their_physical_range(tmp_path, edit, where, bound):
    res = measured("run", _scene_copy(tmp_path, PARTICLES, **edit), "--problem", "p00")
    rejected(res, f"{where}: 1e+308 is out of range", f"allowed range: {bound}")


@pytest.mark.parametrize(
    ("option", "bound"),
    [("execution.v_d=1e308", "0 < value <= 100"), ("objective.params.k=1e12", "0 < value <= 10000")],
)
def test_behaviour_numbers_out_of_their_physical_range(option, bound):
    res = measured("run", PARTICLES, "--set", option, "--problem", "p00")
    rejected(res, f"--set:1:{option.index('=') + 2}: {option.split('=')[0]}: ", "is out of range", bound)


def _run_json(*args: str, cwd: Path) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", "from fabricctl.cli import app; app()", "run", *args, "--json"],
        capture_output=True, text=True, timeout=120, cwd=cwd,
    )  # fmt: skip
    assert "Traceback" not in proc.stderr, proc.stderr
    return json.loads(proc.stdout)


def test_a_mujoco_warning_ends_the_problem_with_that_reason(tmp_path):
    # in range, but k_p·dt² = 100: the tracking loop explodes and MuJoCo resets the state
    scene = _scene_copy(tmp_path, PARTICLES, tracking={"dt": 0.01, "kp": 1e6, "kd": 40.0})
    (p,) = _run_json(str(scene), "--problem", "p00", cwd=tmp_path)["problems"]
    assert not p["success"] and p["reason"].startswith("MuJoCo: "), p["reason"]
    assert "unstable" in p["reason"] or "bad control" in p["reason"]


def test_a_divergence_reason_prints_numbers_with_four_significant_digits(tmp_path):
    scene = _scene_copy(tmp_path, PARTICLES, **{"success.max_speed": 0.123456})
    (p,) = _run_json(str(scene), "--problem", "p00", cwd=tmp_path)["problems"]
    speed, limit = p["reason"].split("speed ")[1].split(" > ")
    assert p["reason"].startswith("diverged") and limit == "0.1235", p["reason"]
    assert len(speed.replace(".", "").lstrip("0")) <= 4, p["reason"]


# --------------------------------------------------------------------------------------------- messages


def test_set_errors_point_at_the_option_not_the_file():
    res = measured("run", PARTICLES, "--set", "execution.v_d=2", "--set", "nonexistent.key=1")
    err = rejected(res, "--set:2:1: nonexistent: unknown key 'nonexistent'")
    assert ".yaml:" not in err.splitlines()[0]


def test_validate_resolves_every_collision_mesh_of_a_robot(tmp_path):
    robot = yaml.safe_load((ROOT / "behaviors/robots/planar_arm.yaml").read_text())
    urdf = (ROOT / "fabricctl/robots/data/planar_arm.urdf").read_text()
    links = urdf.count("</collision>")
    assert links, "the test needs a URDF with collision elements"
    broken = urdf.replace("</collision>", "</collision><collision><geometry><mesh filename='gone.stl'/></geometry>"
                          "</collision>", 1)  # fmt: skip
    write(tmp_path / "arm.urdf", broken)
    robot["urdf"] = "arm.urdf"
    path = write(tmp_path / "arm.yaml", yaml.safe_dump(robot, sort_keys=False))
    rejected(measured("validate", path), f"{path}:", "urdf: collision mesh 'gone.stl' of link", "not found")
    write(tmp_path / "arm.urdf", urdf)
    assert measured("validate", path)["rc"] == 0  # the same robot file with the mesh-free URDF is fine


def test_a_file_of_another_kind_is_said_so_once_without_echoing_it(tmp_path):
    secret = write(tmp_path / "secrets", "".join(f"secret_{i}: s3cr3t-value-{i}\n" for i in range(24)))
    res = measured("validate", behaviour_with(tmp_path, f"layers: [{secret}]\n"))
    err = rejected(res, f"{secret}:1:1: not a layer file: none of its 24 top-level keys")
    assert "s3cr3t" not in err and "secret_1" not in err, err
    assert err.count("\n") <= 2, err  # one issue and its hint


def test_unknown_key_quotes_at_most_a_short_single_line_excerpt(tmp_path):
    long_key = "k" * 500
    res = measured("validate", behaviour_with(tmp_path, f'"{long_key}\\nsecond line": 1\n'))
    err = rejected(res, "unknown key 'kkkk")
    first = err.splitlines()[0].split("b.yaml:", 1)[1]
    assert "second line" not in err and len(first) < 150, first


# --------------------------------------------------------------------------------------------- sweeps


def _arm_sweep_files(tmp_path: Path) -> tuple[Path, Path]:
    robot = yaml.safe_load((ROOT / "behaviors/robots/planar_arm.yaml").read_text())
    robot_path = write(tmp_path / "arm.yaml", yaml.safe_dump(robot, sort_keys=False))
    scene = _scene_copy(tmp_path, ROOT / "scenes/planar_arm.yaml", duration=0.2)
    data = yaml.safe_load(scene.read_text())
    data["system"]["robot"] = str(robot_path)
    data["problems"] = data["problems"][:1]
    write(scene, yaml.safe_dump(data, sort_keys=False))
    return scene, robot_path


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", "from fabricctl.cli import app; app()", *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw,
    )  # fmt: skip


def test_resume_refuses_after_a_robot_file_edit(tmp_path):
    scene, robot = _arm_sweep_files(tmp_path)
    out = tmp_path / "out"
    args = ["sweep", scene, "--split", "default", "--workers", "1", "--out", out]
    proc = _cli(*args, cwd=tmp_path)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode in (0, 1), err
    assert str(robot) in json.loads((out / "effective_config.json").read_text())["inputs"]
    robot.write_text(robot.read_text().replace("radius: 0.03", "radius: 0.05"))
    proc = _cli(*args, "--resume", cwd=tmp_path)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 2 and "Traceback" not in err, err
    assert f"cannot resume {out}" in err and f"inputs.{robot}" in err, err


def test_the_fingerprint_lists_every_file_a_run_reads(tmp_path):
    from fabricctl.config.load import check_scene, input_files, load_behavior

    write(tmp_path / "base.yaml", GATED.read_text().replace("[obstacle_gated.yaml]", "[layer.yaml]"))
    write(tmp_path / "layer.yaml", (GATED.parent / "obstacle_gated.yaml").read_text())
    behaviour = write(tmp_path / "b.yaml", "extends: base.yaml\nname: child\n")
    scene = _scene_copy(tmp_path, ROOT / "scenes/planar_arm.yaml")
    data = yaml.safe_load(scene.read_text())
    data["obstacles"].append({"type": "mesh", "file": "rock.stl", "center": [2.0, 2.0, 0.0]})
    write(scene, yaml.safe_dump(data, sort_keys=False))
    write(tmp_path / "rock.stl", "solid rock\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
          "vertex 0 0.1 0\nendloop\nendfacet\nendsolid rock\n")  # a scene's mesh is read: one triangle
    names = [p.name for p in input_files(check_scene(scene), load_behavior(behaviour))]
    assert names[0] == scene.name and len(names) == len(set(names))
    assert {"rock.stl", "b.yaml", "base.yaml", "layer.yaml", "planar_arm.yaml", "planar_arm.urdf"} <= set(names)


def _particles_sweep_scene(tmp_path: Path, duration: float) -> Path:
    scene = _scene_copy(tmp_path, PARTICLES, duration=duration)
    data = yaml.safe_load(scene.read_text())
    data["splits"] = {"small": {"problems": ["p00", "p04", "p09", "p13"]}}
    return write(scene, yaml.safe_dump(data, sort_keys=False))


def _wait(pred, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not pred():
        assert proc.poll() is None, f"the sweep ended early: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.05)


def test_two_sweeps_on_one_out_cannot_both_run_and_a_stale_lock_is_taken_over(tmp_path):
    scene = _particles_sweep_scene(tmp_path, duration=3.0)
    out = tmp_path / "out"
    args = ["sweep", scene, "--split", "small", "--workers", "1", "--out", out]
    first = _cli(*args, cwd=tmp_path)
    try:
        _wait(lambda: (out / "sweep.lock").exists() and (out / "effective_config.json").exists(), first)
        second = _cli(*args, "--resume", cwd=tmp_path)
        _, err = second.communicate(timeout=60)
        assert second.returncode == 2 and "Traceback" not in err, err
        assert f"in use by another sweep (pid {first.pid}" in err, err
    finally:
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    lines = (out / "results.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["id"] for line in lines) == ["p00", "p04", "p09", "p13"]  # once each
    assert not (out / "sweep.lock").exists()
    write(out / "sweep.lock", "999999999\n")  # left by a killed sweep: no process holds it
    proc = _cli(*args, "--resume", "--json", cwd=tmp_path)
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert json.loads(stdout)["resumed"] == 4


def test_a_second_ctrl_c_still_writes_results_and_the_summary(tmp_path):
    scene = _particles_sweep_scene(tmp_path, duration=3.0)
    out = tmp_path / "out"
    proc = _cli("sweep", scene, "--split", "small", "--workers", "1", "--out", out, cwd=tmp_path,
                start_new_session=True)  # fmt: skip
    _wait(lambda: (out / "results.jsonl").exists() and (out / "results.jsonl").read_text().count("\n") >= 1, proc)
    for _ in range(40):  # Ctrl-C, then keep pressing it while the sweep stops and writes its results
        if proc.poll() is not None:
            break
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.02)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted:" in err and "--resume" in err, err
    doc = json.loads((out / "results.json").read_text())
    assert doc["interrupted"] is True and 1 <= doc["n"] < 4
