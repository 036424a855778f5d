"""What the problem-running commands report: every speed and behaviour in tables, JSON and figures; valid JSON
for damping laws; the reproducible effective configuration; exit codes; stdout for results, stderr for progress."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import fabricctl.report.run_figures as run_figures
from fabricctl.cli import app
from fabricctl.terms import REGISTRY

ROOT = Path(__file__).resolve().parents[1]
PARTICLES = str(ROOT / "scenes/particles.yaml")
FRANKA = str(ROOT / "scenes/franka_cubbies.yaml")
B = ROOT / "behaviors/particles"
RUNNER = CliRunner()


def invoke(*args: str):
    return RUNNER.invoke(app, [str(a) for a in args])


def strict_json(text: str):
    """JSON as the standard defines it: ``NaN``/``Infinity`` are errors."""
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"invalid JSON constant {c}"))


@pytest.fixture
def figures(monkeypatch) -> dict[str, list]:
    """What the figure functions are asked to draw, by figure file name."""
    drawn: dict[str, list] = {}
    for fn in ("paths_figure", "speed_figure"):
        monkeypatch.setattr(run_figures, fn, lambda panels, out, **kw: drawn.setdefault(out.name, list(panels)))
    return drawn


def test_compare_reports_and_draws_every_speed(tmp_path, figures):
    r = invoke("compare", PARTICLES, "-p", "p00", "--speeds", "2,4", "-b", B / "geometric_gated_vd2.yaml",
               "--out", tmp_path)
    assert r.exit_code == 0, r.output
    doc = strict_json((tmp_path / "compare.json").read_text())
    assert [run["v_d"] for run in doc["behaviors"][0]["runs"]] == [2.0, 4.0]
    assert "consistency" in doc["behaviors"][0]
    (title, series), = figures["speed.png"]
    assert {s.label for s in series} == {"v_d=2 m/s", "v_d=4 m/s"}
    assert {s.v_d for s in series} == {2.0, 4.0}
    (panel,) = figures["paths.png"]
    assert [g.label for g in panel.groups] == ["v_d=2 m/s", "v_d=4 m/s"]
    assert "v_d=4 m/s" in r.stdout


def test_compare_of_a_damping_law_writes_valid_json_without_nan(tmp_path, figures):
    r = invoke("compare", PARTICLES, "-p", "p00", "-b", B / "damping_beta4.yaml", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    run = strict_json((tmp_path / "compare.json").read_text())["behaviors"][0]["runs"][0]
    assert run["v_d"] is None and run["execution"] == "damping β=4"
    assert "nan" not in r.stdout.lower()
    (title, series), = figures["speed.png"]
    assert series[0].v_d is None and series[0].label == "p00 · damping β=4"


def test_consistency_reports_every_behaviour(tmp_path, figures):
    behaviors = [B / "geometric_gated_vd2.yaml", B / "lagrangian_gated_vd2.yaml"]
    r = invoke("consistency", PARTICLES, "--targets", "p00", "--speeds", "2,4", "-b", behaviors[0],
               "-b", behaviors[1], "--out", tmp_path, "--json")
    assert r.exit_code == 0, r.output
    doc = strict_json(r.stdout)
    assert doc == strict_json((tmp_path / "consistency.json").read_text())
    assert [b["name"] for b in doc["behaviors"]] == ["geometric_gated_vd2", "lagrangian_gated_vd2"]
    for b in doc["behaviors"]:
        assert len(b["table"]) == 2 and b["table"][0][1] > 0.0
        assert set(b["achieved_speed"]) == {"2", "4"}
    panels = figures["paths_speeds.png"]
    assert [p.title.split(":")[0] for p in panels] == ["geometric_gated_vd2", "lagrangian_gated_vd2"]
    assert all([g.label for g in p.groups] == ["v_d=2 m/s", "v_d=4 m/s"] for p in panels)
    assert len(figures["speeds.png"]) == 2


def test_video_without_out_fails_before_simulating():
    r = invoke("run", FRANKA, "--video")
    assert r.exit_code == 2
    assert "--video needs --out" in r.output
    assert "problems to run" not in r.output  # nothing ran


def test_run_records_from_to_layers_and_exit_codes(tmp_path):
    args = ("run", FRANKA, "--from", "front_top_left", "--to", "right_low", "--layers", "1")
    r = invoke(*args, "--out", tmp_path)
    assert r.exit_code == 0, r.output  # the command ran; the problem failed
    effective = json.loads((tmp_path / "effective_config.json").read_text())
    assert (effective["from"], effective["to"], effective["layers"]) == ("front_top_left", "right_low", [1])
    assert "failure" in r.stdout and "1 problems to run" in r.stderr
    assert invoke(*args, "--fail-under", "0.5").exit_code == 1
    assert invoke(*args, "--fail-under", "0").exit_code == 0
    assert invoke(*args, "--fail-under", "2").exit_code == 2  # bad input
    doc = strict_json(invoke(*args, "--json").stdout)  # stdout: exactly one JSON document
    assert doc["success_rate"] == 0.0


def test_terms_lists_every_term_type_and_law_with_ranges():
    r = invoke("terms")
    assert r.exit_code == 0, r.output
    for name in [*REGISTRY, "speed_control", "damping", "energized"]:
        assert name in r.stdout
    row = next(line for line in invoke("terms", "circle_repulsion").stdout.splitlines() if " k_b " in line)
    assert "> 0" in row and "barrier gain" in row
    assert invoke("terms", "no_such_term").exit_code == 2
