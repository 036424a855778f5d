"""``fabricctl tune``: bad input, the objective's order, and a tiny real study on particles — resumed (in process,
after Ctrl-C and after a kill), hold-outs never run during the search, the overlay reproducing the best trial."""

from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import yaml
from typer.testing import CliRunner

from fabricctl.cli import app
from fabricctl.config.errors import ConfigError
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.splits import resolve_split
from fabricctl.experiments.sweep import make_backend
from fabricctl.experiments.tune import Evaluator, block_params, check_holdouts, run_tune, score
from fabricctl.report.tune_report import study_figure

ROOT = Path(__file__).resolve().parents[1]
PARTICLES = ROOT / "scenes/particles.yaml"
BEHAVIOR = ROOT / "behaviors/particles/geometric_gated_vd2.yaml"
PARAMS = ["overrides.goal.k=5:20:log", "execution.alpha_beta=2:10"]
TRAIN, HOLD = ["p00", "p13"], ["p06"]


def tiny_scene(tmp_path: Path) -> Path:
    """The particle scene with 2 training particles and 1 held out, 6 s each (they arrive after ≈ 4.8 s)."""
    d = yaml.safe_load(PARTICLES.read_text())
    d["behavior"] = str(BEHAVIOR)
    d["duration"] = 6.0
    d["splits"] = {"train": {"problems": TRAIN}, "hold": {"problems": HOLD}}
    path = tmp_path / "particles.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


class Recording:
    """A real process backend that records the problem ids of every run it is given, in order."""

    def __init__(self):
        self.inner = make_backend("process", 2, keep=True)
        self.runs: list[list[str]] = []
        self.name = "process"

    @property
    def used_workers(self):
        return self.inner.used_workers

    def run(self, job, problems, on_result):
        self.runs.append([p.id for p in problems])
        self.inner.run(job, problems, on_result)

    def close(self):
        self.inner.close()


def trials_in(out: Path) -> list:
    study = optuna.load_study(study_name=None, storage=f"sqlite:///{out / 'study.db'}")
    return study.get_trials(deepcopy=False)


# --------------------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "extra, says",
    [
        (["--param", "overrides.gaol.k=1:5"], ["--param:1", "overrides.gaol.k", "no term named 'gaol'", "'goal'?"]),
        (["--param", "overrides.goal.k=60:5"], ["--param:1", "overrides.goal.k", "LOW 60 is not below HIGH 5", "hint"]),
        (["--param", "overrides.goal.k=0:5:log"], ["overrides.goal.k", "log range needs LOW > 0", "hint"]),
        (["--param", "execution.alpha_eta=-1:5"], ["--param:1", "execution.alpha_eta", "-1", "hint"]),
        (["--param", "overrides.goal.k=1:5", "--param", "execution.alpah_eta=1:5"], ["--param:2", "alpah_eta"]),
        (["--param", "layers[0].terms[0].params.k_b=1:5"], ["list item", "overrides.TERM.PARAM"]),
        (["--param", "overrides.goal.k"], ["expected KEYPATH=LOW:HIGH", "hint"]),
        (["--param", "overrides.goal.k=1:5", "--split", "nosuch"], ["no split named 'nosuch'", "train"]),
        (["--param", "overrides.goal.k=1:5", "--holdout", "train"], ["--holdout train", "tuned on", "e.g."]),
        (["--param", "overrides.goal.k=1:5", "--holdout", "holdo"], ["no split named 'holdo'", "did you mean"]),
        ([], ["nothing to tune", "tune:"]),
    ],
)
def test_bad_input_is_an_error_naming_the_key_with_a_hint_exit_2(tmp_path, extra, says):
    args = ["tune", str(PARTICLES), "-b", str(BEHAVIOR), "--trials", "1", "--out", str(tmp_path / "o")]
    if "--split" not in extra:
        args += ["--split", "train"]
    res = CliRunner().invoke(app, args + extra)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and res.exception is None or isinstance(res.exception, SystemExit)
    for s in says:
        assert s in res.output, res.output
    assert not (tmp_path / "o" / "study.db").exists()  # nothing ran, no study made


def test_a_tune_block_supplies_the_parameters_and_its_mistakes_are_located(tmp_path):
    good = tmp_path / "b.yaml"
    good.write_text(f"extends: {BEHAVIOR}\ntune:\n  params:\n    overrides.goal.k: {{low: 5, high: 20, log: true}}\n"
                    "    execution.r: {low: 0.5, high: 2}\n")  # fmt: skip
    got = block_params(load_behavior(good))
    assert [(p.name, p.low, p.high, p.log) for p in got] == [("overrides.goal.k", 5, 20, True),
                                                             ("execution.r", 0.5, 2, False)]
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {BEHAVIOR}\ntune:\n  params:\n    overrides.goal.k: {{low: 20, high: 5}}\n")
    with pytest.raises(ConfigError) as err:
        load_behavior(bad)
    assert f"{bad.name}:4" in str(err.value) and "low 20 must be below high 5" in str(err.value)


# --------------------------------------------------------------------------------------------- the objective


def rec(pid, ok, t=None, c=None):
    return {"id": pid, "success": ok, "reason": "reached" if ok else "timeout", "duration_s": t, "min_clearance": c}


def test_one_more_success_outweighs_any_time_or_clearance_and_ties_prefer_faster_then_clearer():
    class P:
        def __init__(self, i):
            self.id = i

    probs = [P("a"), P("b")]
    one_fast = score([rec("a", True, 0.0, 1.0), rec("b", False)], probs, 10.0)["objective"]
    two_slow = score([rec("a", True, 10.0, 0.0), rec("b", True, 10.0, 0.0)], probs, 10.0)["objective"]
    assert two_slow > one_fast
    faster = score([rec("a", True, 3.0, 0.02), rec("b", True, 3.0, 0.02)], probs, 10.0)["objective"]
    slower = score([rec("a", True, 4.0, 0.02), rec("b", True, 4.0, 0.02)], probs, 10.0)["objective"]
    clearer = score([rec("a", True, 4.0, 0.05), rec("b", True, 4.0, 0.05)], probs, 10.0)["objective"]
    assert faster > slower and clearer > slower
    assert score([rec("a", False), rec("b", False)], probs, 10.0)["objective"] == 0.0


def test_a_fragile_failure_counts_below_a_stall_and_splits_can_weigh_alike():
    class P:
        def __init__(self, i):
            self.id = i

    probs = [P("a"), P("b")]

    def failing(reason):
        return {**rec("b", False), "reason": reason}

    stall = score([rec("a", True, 3.0, 0.02), failing("timeout: stalled 0.3 m short of the target")], probs, 10.0)
    for reason in ("diverged at t=1.2s (speed 3e+04)", "joint 2 reference acceleration 8.1 > 7.5 rad/s² at t=0.1s",
                   "joint 4 speed 2.3 > 2.175 rad/s at t=1.0s", "joint limit crossed: joint 2 at -1.77 < -1.76 rad"):
        worse = score([rec("a", True, 1.0, 0.09), failing(reason)], probs, 10.0)
        assert worse["fragile"] == 1 and stall["objective"] > worse["objective"], reason
    assert stall["fragile"] == 0
    # weigh="splits": split A (one problem) counts as much as split B (three problems)
    probs = [P(i) for i in "abcd"]
    w = {"a": 0.5, "b": 1 / 6, "c": 1 / 6, "d": 1 / 6}
    lose_a = [rec("a", False), *(rec(i, True, 3.0, 0.02) for i in "bcd")]
    lose_b = [rec("a", True, 3.0, 0.02), rec("b", False), *(rec(i, True, 3.0, 0.02) for i in "cd")]
    assert score(lose_a, probs, 10.0)["objective"] == pytest.approx(score(lose_b, probs, 10.0)["objective"])
    assert score(lose_a, probs, 10.0, w)["objective"] < score(lose_b, probs, 10.0, w)["objective"]
    groups = {"a": "A", "b": "B", "c": "B", "d": "B"}
    diverged = [{**rec("a", False), "reason": "diverged at t=0.0s"}, *lose_b[1:]]
    assert score(diverged, probs, 10.0, w, groups)["by_split"] == {"A": [0, 1, 1], "B": [2, 0, 3]}


def _families(tmp_path: Path) -> Path:
    """The cubby scene with a tuning family and four candidate hold-out families."""
    d = yaml.safe_load((ROOT / "scenes/franka_cubbies.yaml").read_text())
    d["behavior"] = str(ROOT / "behaviors/franka/cubbies.yaml")
    d["system"]["robot"] = str(ROOT / "behaviors/robots/panda.yaml")
    base = {"variants": 2, "pairs": 2, "size": [0.26, 0.3], "dx": [-0.1, 0.1], "dtheta": [-0.3, 0.3]}
    d["splits"] = {
        "tune_worlds": {"family": {**base, "seed": 1}},
        "same_seed": {"family": {**base, "seed": 1, "size": [0.24, 0.25]}},
        "same_ranges": {"family": {**base, "seed": 2}},
        "other_sizes": {"family": {**base, "seed": 3, "size": [0.24, 0.255]}},
        "other_layouts": {"family": {**base, "seed": 4, "layouts": [[3, 3]]}},
    }
    path = tmp_path / "cubbies.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


@pytest.mark.parametrize("held, says", [("same_seed", "same worlds"), ("same_ranges", "every world range")])
def test_a_holdout_family_drawing_the_tuning_worlds_is_refused(tmp_path, held, says):
    scene = _families(tmp_path)
    args = ["tune", str(scene), "--split", "tune_worlds", "--holdout", held, "--trials", "1",
            "--param", "overrides.goal.k=5:40", "--out", str(tmp_path / "o")]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, res.output
    assert f"--holdout {held}" in res.output and says in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o" / "study.db").exists()


def test_a_holdout_family_of_other_worlds_is_accepted(tmp_path):
    cfg, _ = load_scene(_families(tmp_path))
    check_holdouts(cfg, ["tune_worlds"], ["other_sizes"])
    check_holdouts(cfg, ["tune_worlds"], ["other_layouts"])  # 3 × 3 shelves, the tuning family the scene's 2 × 3
    check_holdouts(cfg, ["tune_worlds"], ["validation", "test"])  # splits without a family: named, not refused


def test_the_shipped_holdout_families_are_other_worlds_than_the_tuning_sample():
    """The Franka scene's study split and hold-outs (README § Tuning): ``held_3x4`` and ``held_far`` are accepted
    against ``robust_tune_sample``; the robustness family itself (its ranges) and its tuning part (its seed) are not."""
    cfg, _ = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    check_holdouts(cfg, ["robust_tune_sample"], ["held_3x4", "held_far", "validation", "test"])
    for held, says in (("robust", "every world range"), ("robust_tune", "seed 121")):
        with pytest.raises(ValueError, match=says):
            check_holdouts(cfg, ["robust_tune_sample"], [held])


# --------------------------------------------------------------------------------------------- a tiny study


def test_a_study_resumes_never_runs_holdouts_during_search_and_its_overlay_reproduces_the_best(tmp_path):
    scene, out = tiny_scene(tmp_path), tmp_path / "study"
    backend = Recording()
    try:
        kw = dict(out=out, holdout="hold", backend_obj=backend, seed=3, figure=study_figure)
        doc = run_tune(scene, BEHAVIOR, "train", PARAMS, 2, **kw)
        # search: two trials on the training particles only, then the hold-out sweep, once, last
        assert backend.runs == [TRAIN, TRAIN, HOLD]
        assert doc["complete_trials"] == 2 and doc["problem_runs_this_run"] == 4
        assert doc["best_trials"][-1]["start"] or doc["best_trials"][0]["start"]  # trial 0 is the input itself
        assert [h["split"] for h in doc["holdout"]] == ["hold"] and doc["holdout"][0]["held_out"] is True
        study = optuna.load_study(study_name=None, storage=f"sqlite:///{out / 'study.db'}")
        assert [p["id"] for p in study.user_attrs["definition"]["problems"]] == TRAIN
        stored = json.dumps([study.user_attrs, *(t.user_attrs for t in study.trials)])
        assert HOLD[0] not in stored  # nothing about the hold-out reached the study

        with pytest.raises(ValueError, match="--resume"):  # an existing study is not silently extended
            run_tune(scene, BEHAVIOR, "train", PARAMS, 3, **kw)
        with pytest.raises(ValueError, match="different configuration"):
            run_tune(scene, BEHAVIOR, "train", ["overrides.goal.k=5:30:log"], 3, resume=True, **kw)
        backend.runs.clear()
        doc = run_tune(scene, BEHAVIOR, "train", PARAMS, 3, resume=True, **kw)
        assert backend.runs == [TRAIN, HOLD]  # one more trial, not three
        assert doc["complete_trials"] == 3 and doc["trials_this_run"] == 1
        assert [t.number for t in trials_in(out)] == [0, 1, 2]
    finally:
        backend.close()

    # the overlay: only the tuned keys over the input, and it runs exactly as the best trial did (fresh workers)
    best, overlay = doc["best"], Path(doc["overlay"])
    text = overlay.read_text()
    assert "split 'train'" in text and "never evaluated" in text and "study" in text
    data = yaml.safe_load(text)
    assert set(data) == {"name", "extends", "overrides", "execution"}
    assert data["overrides"] == {"goal": {"k": best["params"]["overrides.goal.k"]}}
    assert data["execution"] == {"law": "speed_control", "alpha_beta": best["params"]["execution.alpha_beta"]}
    modeline = re.match(r"# yaml-language-server: \$schema=(\S+)\n", text)
    assert modeline, "the overlay keeps the input's schema modeline"
    schema = ROOT / "behaviors/schemas/behavior.schema.json"  # relative to the overlay or absolute, wherever it is
    assert (overlay.parent / modeline.group(1)).resolve() == schema.resolve()
    cfg, src = load_scene(scene)
    problems = resolve_split(cfg, "train", [], src)
    fresh = make_backend("process", 1)
    again = Evaluator(cfg, str(scene.parent), overlay, problems, fresh)(load_behavior(overlay).config)
    assert again["objective"] == best["objective"] and again["digest"] == best["digest"]
    held = json.loads((out / "holdout/hold/results.json").read_text())
    assert held["held_out"] is True and [r["id"] for r in held["problems"]] == HOLD
    assert (out / "tune.png").stat().st_size > 0


def _count(db: Path, sql: str) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db) as con:
            return con.execute(sql).fetchone()[0]
    except sqlite3.OperationalError:  # tables not made yet
        return 0


COMPLETE = "SELECT count(*) FROM trials WHERE state = 'COMPLETE'"
EVALUATING = ("SELECT count(*) FROM trials t JOIN trial_user_attributes a ON a.trial_id = t.trial_id "
              "WHERE t.state = 'RUNNING' AND a.key = 'owner'")  # fmt: skip


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "sigkill"])
def test_an_interrupted_or_killed_study_resumes_with_the_cut_trial_queued_again(tmp_path, sig):
    scene, out = tiny_scene(tmp_path), tmp_path / "study"
    args = [sys.executable, "-m", "fabricctl", "tune", str(scene), "-b", str(BEHAVIOR), "--split", "train",
            "--trials", "3", "--workers", "1", "--out", str(out)] + [a for p in PARAMS for a in ("--param", p)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    t0 = time.monotonic()
    while _count(out / "study.db", COMPLETE) < 1 or _count(out / "study.db", EVALUATING) < 1:  # trial 2 running
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 300, "no trial completed"
        time.sleep(0.02)
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=120)
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "Traceback" not in err and "--resume" in err, err
    else:
        assert proc.returncode == -signal.SIGKILL
    cut = [t for t in trials_in(out) if t.state.name in ("RUNNING", "FAIL")]
    assert len(cut) == 1  # the trial in flight: failed by the Ctrl-C, left running by the kill

    res = subprocess.run(args + ["--resume", "--json"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    trials = trials_in(out)
    complete = [t for t in trials if t.state.name == "COMPLETE"]
    assert doc["complete_trials"] == len(complete) == 3
    assert not [t for t in trials if t.state.name == "RUNNING"]  # a killed trial is not left running
    for t in cut:  # each cut trial ran again, with its own parameters, once
        again = [c for c in complete if c.user_attrs.get("requeued_from") == t.number]
        assert len(again) == 1 and again[0].params == t.params
