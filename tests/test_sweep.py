"""Splits and sweeps: split resolution and errors, resume after a kill, determinism across backends and
worker counts, failures that stay inside their problem."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from fabricctl.config.errors import ConfigError
from fabricctl.config.load import check_scene, input_files, load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.experiments.splits import SplitProblem, problem_id, resolve_split
from fabricctl.experiments.sweep import (
    ProcessBackend,
    RayBackend,
    ResultsLog,
    SweepJob,
    Worker,
    comparable,
    effective_config,
    failure_record,
    reason_kind,
    run_sweep,
)

ROOT = Path(__file__).resolve().parents[1]
PI6 = math.pi / 6


# --------------------------------------------------------------------------------------------- helpers


def write_scene(tmp_path: Path, base: str, edit) -> Path:
    data = yaml.safe_load((ROOT / "scenes" / base).read_text())
    if "robot" in data["system"]:  # paths in the temp copy point back into the repo
        data["system"]["robot"] = str((ROOT / "scenes" / data["system"]["robot"]).resolve())
    data["behavior"] = str((ROOT / "scenes" / data["behavior"]).resolve())
    edit(data)
    path = tmp_path / f"scene_{base}"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def particles_scene(tmp_path: Path, ids=("p00", "p04", "p09", "p13"), duration: float = 2.0) -> Path:
    def edit(d):
        d["duration"] = duration
        d["splits"] = {"small": {"problems": list(ids)}}

    return write_scene(tmp_path, "particles.yaml", edit)


def setup(scene_path: Path, split: str, sets=()):
    cfg, src = load_scene(scene_path)
    b = load_behavior(Path(cfg.behavior), list(sets))
    rt = SceneRuntime.build(cfg, scene_path.parent)
    problems = resolve_split(cfg, split, list(rt.cubbies), src, str(scene_path))
    job = SweepJob(cfg, str(scene_path.parent), b.config)
    eff = effective_config(
        scene_path=scene_path,
        scene=cfg,
        behavior_path=Path(cfg.behavior),
        behavior=b.config,
        sets=list(sets),
        layers=None,
        split=split,
        problems=problems,
        inputs=input_files(check_scene(scene_path), b),
    )
    return job, problems, eff


def cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", "from fabricctl.cli import app; app()", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=kw.pop("cwd", ROOT),
        **kw,
    )


def jsonl_lines(path: Path) -> list[dict]:
    text = path.read_text()
    assert text == "" or text.endswith("\n"), "results.jsonl ends mid-line"
    return [json.loads(line) for line in text.splitlines()]  # every line is valid JSON


def wait_for_results(path: Path, n: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and path.read_text().count("\n") >= n:
            return
        assert proc.poll() is None, f"sweep ended early: {proc.communicate()}"
        time.sleep(0.05)
    raise AssertionError("no result appeared")


# --------------------------------------------------------------------------------------------- splits


@pytest.fixture(scope="module")
def franka():
    cfg, src = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    names = list(SceneRuntime.build(cfg, ROOT / "scenes").cubbies)
    return cfg, src, names


def test_shipped_splits_follow_the_paper(franka):
    cfg, src, names = franka
    train = resolve_split(cfg, "train", names, src)
    assert len(train) == 6
    side = lambda c: c.split("_")[0]  # noqa: E731
    moves = {(side(p.start_cubby), side(p.goal_cubby)) for p in train}
    assert {("front", "right"), ("right", "front"), ("left", "right"), ("front", "left")} <= moves
    lr = lambda c: "left" if "left" in c else "right" if "right" in c else "middle"  # noqa: E731
    assert any({lr(p.start_cubby), lr(p.goal_cubby)} == {"left", "right"} for p in train)
    ud = lambda c: "up" if ("top" in c or "high" in c) else "down"  # noqa: E731
    assert {(ud(p.start_cubby), ud(p.goal_cubby)) for p in train} >= {("up", "down"), ("down", "up")}

    val = resolve_split(cfg, "validation", names, src)
    assert len(val) == 90 == len({p.id for p in val}) and all(p.base_offset == (0, 0, 0) for p in val)
    assert {(p.start_cubby, p.goal_cubby) for p in val} == {(a, b) for a in names for b in names if a != b}

    test = resolve_split(cfg, "test", names, src)
    assert len(test) == 90 and all(p.base_offset == pytest.approx((0, 0, PI6)) for p in test)
    assert test[0].id == f"{val[0].id}@dx=0,dy=0,dth=0.5236"

    pert = resolve_split(cfg, "perturbed", names, src)
    assert len(pert) == 36 == len({p.id for p in pert})
    assert {(p.start_cubby, p.goal_cubby) for p in pert} == {(p.start_cubby, p.goal_cubby) for p in train}
    want = {(-0.1, dy, dth) for dy in (-0.1, 0.1) for dth in (-PI6, 0.0, PI6)}
    assert {tuple(round(v, 9) for v in p.base_offset) for p in pert} == {tuple(round(v, 9) for v in o) for o in want}
    assert "front_top_left->right_low@dx=-0.1,dy=0.1,dth=0.5236" in {p.id for p in pert}


def test_offset_list_and_grid_give_the_same_stable_ids(tmp_path):
    offsets = [[-0.1, dy, dth] for dy in (-0.1, 0.1) for dth in (-PI6, 0.0, PI6)]

    def edit(d):
        d["splits"] = {
            "two": {"pairs": [["left_high", "right_low"], ["front_top_left", "left_low"]]},
            "listed": {"pairs": "two", "base_offsets": offsets},
            "grid": {"pairs": "two", "base_offsets": {"dx": [-0.1], "dy": [-0.1, 0.1], "dtheta": [-PI6, 0.0, PI6]}},
        }

    path = write_scene(tmp_path, "franka_cubbies.yaml", edit)
    cfg, src = load_scene(path)
    names = list(SceneRuntime.build(cfg, path.parent).cubbies)
    listed = resolve_split(cfg, "listed", names, src)
    grid = resolve_split(cfg, "grid", names, src)
    assert sorted(p.id for p in listed) == sorted(p.id for p in grid)
    assert len(listed) == 12
    assert problem_id("a->b", (0.0, 0.0, 0.0)) == "a->b"
    assert problem_id("a->b", (-0.1, 0.1, PI6)) == "a->b@dx=-0.1,dy=0.1,dth=0.5236"
    assert problem_id("a->b", (-0.0, 1e-6, 0.5)) == "a->b@dx=0,dy=0,dth=0.5"


@pytest.mark.parametrize(
    "splits, message, where",
    [
        ({"s": {"pairs": [["front_top_left", "rigth_low"]]}}, "unknown cubby 'rigth_low'", "splits.s.pairs[0][1]"),
        ({"s": {"pairs": [["left_low", "left_low"]]}}, "two different cubbies", "splits.s.pairs[0]"),
        ({"s": {"pairs": "trian"}, "train": {"pairs": "all"}}, "`pairs` is `all` or a split's name", "did you mean"),
        ({"a": {"pairs": "b"}, "b": {"pairs": "a"}}, "in a circle", "splits.a"),
        ({"s": {"pairs": [["left_low", "right_low"], ["left_low", "right_low"]]}}, "appears twice", "splits.s"),
        ({"s": {"pairs": "all", "problems": "all"}}, "not both", "splits.s"),
        ({"s": {"pairs": "all", "base_offset": [0, 0, 1], "base_offsets": [[0, 0, 1]]}}, "not both", "splits.s"),
        ({"s": {"pairs": "all", "base_offset": [0, 1]}}, "", "splits.s.base_offset"),
        ({"s": {"problems": ["x"]}}, "unknown problem 'x'", "splits.s.problems[0]"),
    ],
)
def test_bad_splits_name_file_line_and_key(tmp_path, franka, splits, message, where):
    path = write_scene(tmp_path, "franka_cubbies.yaml", lambda d: d.update(splits=splits))
    with pytest.raises(ConfigError) as err:
        cfg, src = load_scene(path)
        resolve_split(cfg, "s" if "s" in splits else "a", franka[2], src)
    text = str(err.value)
    assert text.startswith(f"{path}:") and text.split(":")[1].isdigit(), text
    assert message in text and where in text, text


def test_point_scenes_refuse_base_offsets_and_unknown_splits_are_named(tmp_path):
    path = particles_scene(tmp_path)
    cfg, src = load_scene(path)
    cfg.splits["moved"] = cfg.splits["small"].model_copy(update={"base_offset": (0.1, 0.0, 0.0)})
    with pytest.raises(ConfigError, match="need a robot system"):
        resolve_split(cfg, "moved", [], src)
    with pytest.raises(ValueError, match="did you mean 'small'"):
        resolve_split(cfg, "smal", [], src)
    assert [p.id for p in resolve_split(cfg, "default", [], src)] == [f"p{i:02d}" for i in range(14)]


# --------------------------------------------------------------------------------------------- results files


class FakeBackend:
    """Returns a canned result per problem, instantly."""

    name = "fake"

    def __init__(self):
        self.ran: list[str] = []

    def run(self, job, problems, on_result):
        for p in problems:
            self.ran.append(p.id)
            on_result({"id": p.id, "success": True, "reason": "reached", "wall_s": 0.0})


def test_results_log_drops_a_line_cut_short_and_keeps_complete_ones(tmp_path):
    log = ResultsLog(tmp_path / "results.jsonl")
    log.append({"id": "a", "success": True})
    log.append({"id": "b", "success": False})
    with open(log.path, "ab") as f:
        f.write(b'{"id": "c", "succ')  # SIGKILL mid-write
    assert list(log.load()) == ["a", "b"]
    assert log.path.read_text().count("\n") == 2 and log.path.read_text().endswith("\n")
    with open(log.path, "ab") as f:
        f.write(b'{"id": "d", "success": true}')  # complete, newline lost
    assert list(log.load()) == ["a", "b", "d"] and log.path.read_text().endswith("}\n")
    log.path.write_text('{"id": "a"}\nnot json\n{"id": "b"}\n')
    with pytest.raises(ValueError, match=r"results.jsonl:2: not a JSON result line"):
        log.load()


def test_resume_runs_only_missing_problems_and_refuses_a_changed_configuration(tmp_path):
    path = particles_scene(tmp_path)
    job, problems, eff = setup(path, "small")
    out = tmp_path / "out"
    ResultsLog(out / "results.jsonl").path.parent.mkdir()
    (out / "effective_config.json").write_text(json.dumps(eff))
    ResultsLog(out / "results.jsonl").append({"id": problems[1].id, "success": False, "reason": "x", "wall_s": 1})
    fake = FakeBackend()
    outcome = run_sweep(job, problems, out, backend=fake, effective=eff, resume=True)
    assert fake.ran == [p.id for p in problems if p.id != problems[1].id]
    assert [r["id"] for r in outcome.records] == [p.id for p in problems] and outcome.resumed == 1
    assert [r["id"] for r in jsonl_lines(out / "results.jsonl")] == [problems[1].id] + fake.ran

    with pytest.raises(ValueError, match="already holds results"):
        run_sweep(job, problems, out, backend=FakeBackend(), effective=eff)
    _, _, eff2 = setup(path, "small", sets=["execution.v_d=3.0"])
    with pytest.raises(ValueError, match=r"behavior\.execution\.v_d: 2\.0 → 3\.0"):
        run_sweep(job, problems, out, backend=FakeBackend(), effective=eff2, resume=True)
    again = FakeBackend()
    run_sweep(job, problems, out, backend=again, effective=eff, resume=True)
    assert again.ran == []
    run_sweep(job, problems, out, backend=again, effective=eff, overwrite=True)
    assert again.ran == [p.id for p in problems]


# --------------------------------------------------------------------------------------------- workers


def test_failures_inside_a_problem_are_results(tmp_path):
    job, problems, _ = setup(particles_scene(tmp_path), "small")
    w = Worker(job)
    rec = w.run(SplitProblem(id="ghost", problem="nope"))
    assert rec["success"] is False and rec["reason"].startswith("setup:") and rec["final_error"] is None
    assert reason_kind("contact right_side0/panda_link5 at t=1.2s") == "contact"
    assert reason_kind("error: LinAlgError: singular") == "error (LinAlgError)"
    assert reason_kind(failure_record(problems[0], "worker crashed: exit code -9")["reason"]) == "worker crashed"


class _CrashingProblem(SplitProblem):
    """Unpickling this in a worker kills the worker process (a stand-in for a segfault)."""

    def __reduce__(self):
        return (os._exit, (3,))


def test_a_dead_worker_costs_only_its_problem(tmp_path):
    job, problems, _ = setup(particles_scene(tmp_path, ids=("p00", "p13"), duration=0.5), "small")
    got = []
    boom = _CrashingProblem(id="boom", problem="p00")
    ProcessBackend(1).run(job, [problems[0], boom, problems[1]], got.append)
    by_id = {r["id"]: r for r in got}
    assert sorted(by_id) == sorted(["boom", problems[0].id, problems[1].id])
    assert by_id["boom"]["reason"] == "worker crashed: exit code 3 while running this problem"
    assert "wall_s" in by_id[problems[1].id] and by_id[problems[1].id]["final_error"] is not None


def test_cubby_results_do_not_depend_on_worker_count_or_order(tmp_path):
    """Three short cubby problems over two base poses: 1 worker, 2 workers, and in-process in reverse order."""

    def edit(d):
        d["duration"] = 0.4
        d["splits"] = {
            "few": {
                "pairs": [["front_top_left", "right_low"], ["left_high", "front_bottom_middle"]],
                "base_offsets": [[0, 0, 0], [-0.1, -0.1, 0.0]],
            }
        }

    job, problems, _ = setup(write_scene(tmp_path, "franka_cubbies.yaml", edit), "few")
    problems = problems[:3]
    one, two = [], []
    ProcessBackend(1).run(job, problems, one.append)
    ProcessBackend(2).run(job, problems, two.append)
    w = Worker(job)
    local = [w.run(p) for p in reversed(problems)]
    assert comparable(one) == comparable(two) == comparable(local)
    assert len(comparable(one)) == 3 and all(r["final_error"] is not None for r in one)


def test_ray_backend_gives_the_process_backend_results(tmp_path):
    pytest.importorskip("ray")
    job, problems, _ = setup(particles_scene(tmp_path, duration=1.5), "small")
    via_ray, via_pool = [], []
    RayBackend(2).run(job, problems, via_ray.append)
    ProcessBackend(2).run(job, problems, via_pool.append)
    assert comparable(via_ray) == comparable(via_pool)
    assert len(via_ray) == len(problems)


# --------------------------------------------------------------------------------------------- the command


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["sigkill", "sigint"])
def test_a_killed_sweep_resumes_without_repeating_or_losing_a_problem(tmp_path, sig):
    ids = tuple(f"p{i:02d}" for i in range(0, 14, 2))
    scene = particles_scene(tmp_path, ids=ids, duration=2.5)
    out = tmp_path / "out"
    args = ["sweep", str(scene), "--split", "small", "--workers", "1", "--out", str(out)]
    proc = cli(*args, start_new_session=True)  # its own process group: a Ctrl-C / kill reaches its workers too
    results = out / "results.jsonl"
    wait_for_results(results, 1, proc)
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert proc.returncode == 130, err
        assert "Traceback" not in err and "--resume" in err
        doc = json.loads((out / "results.json").read_text())
        assert doc["interrupted"] is True and doc["n"] >= 1
    else:
        assert proc.returncode == -signal.SIGKILL
    before = jsonl_lines(results)
    assert 1 <= len(before) < len(ids)
    prefix = results.read_text()

    proc = cli(*args, "--resume", "--json")
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    doc = json.loads(stdout)
    after = jsonl_lines(results)
    assert results.read_text().startswith(prefix)  # finished results untouched
    assert sorted(r["id"] for r in after) == sorted(ids)  # none lost, none twice
    assert doc["resumed"] == len(before) and doc["n"] == doc["n_total"] == len(ids)
    assert [p["id"] for p in doc["problems"]] == list(ids) and doc["split"] == "small" and doc["wall_s"] > 0
    assert {"scene", "behavior", "problems", "success_rate", "n"} <= set(doc)
