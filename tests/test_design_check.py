"""``fabricctl check`` (the design linter), ``tree`` and ``schema``.

The linter must pass on every shipped behaviour with its scene, and fail — naming the term and the property —
on each kind of fault. Users cannot write code, so faults are either term parameterisations the schema allows
(``tests/data/broken/check_gated_forcing.yaml``) or test-only term types registered here for the duration of a
test (a geometry whose policy is HD1, a metric with a negative eigenvalue, a metric that depends on the speed,
a forcing metric with curl, a curvature term inconsistent with its energy).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml
from pydantic import Field
from typer.testing import CliRunner

from fabricctl.cli import app
from fabricctl.config.load import detect_kind
from fabricctl.config.schema import all_schemas, dumps
from fabricctl.config.source import load_source
from fabricctl.experiments.design_check import PROPERTIES, run_check
from fabricctl.fabric.spec import Spec
from fabricctl.fabric.tree import Channels
from fabricctl.maps.basic import Offset
from fabricctl.terms import REGISTRY
from fabricctl.terms.base import Params, Placement, TermType
from fabricctl.terms.fabric_term import FabricTerm
from fabricctl.terms.shapes import Constant, Shape, SmoothNorm

ROOT = Path(__file__).resolve().parents[1]
RUNNER = CliRunner()
FAST = {"samples": 6, "trajectories": 2}

SHIPPED = [
    *[(p, "scenes/particles.yaml") for p in sorted((ROOT / "behaviors/particles").glob("*.yaml"))],
    *[(p, "scenes/planar_arm.yaml") for p in sorted((ROOT / "behaviors/planar_arm").glob("*.yaml"))],
    (ROOT / "behaviors/franka/cubbies.yaml", "scenes/franka_cubbies.yaml"),
]
SHIPPED = [(b, s) for b, s in SHIPPED if detect_kind(load_source(b)) == "behavior" and (ROOT / s).exists()]


# ----------------------------------------------------------------------------------------- shipped files


@pytest.mark.parametrize("behavior,scene", SHIPPED, ids=[f"{b.parent.name}/{b.stem}" for b, _ in SHIPPED])
def test_check_passes_on_every_shipped_behaviour(behavior, scene):
    report = run_check(behavior, ROOT / scene, **FAST)
    bad = [(t.term, p, r.detail) for t in report.terms for p, r in t.failures()]
    assert report.ok, bad
    assert report.states == FAST["samples"]
    for t in report.terms:  # every property that applies was evaluated
        assert t.results["metric PSD"].status == "pass"


def test_check_command_table_and_exit_code_on_a_shipped_behaviour():
    result = RUNNER.invoke(
        app,
        [
            "check",
            str(ROOT / "behaviors/particles/geometric_gated_vd2.yaml"),
            "--scene",
            str(ROOT / "scenes/particles.yaml"),
            "--samples",
            "5",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "all terms pass" in result.output
    for prop in ("geometry HD2", "metric HD0", "metric PSD", "energy conserved"):
        assert prop in result.output


def test_check_json_output():
    result = RUNNER.invoke(
        app,
        [
            "check",
            str(ROOT / "behaviors/particles/geometric_gated_vd2.yaml"),
            "--scene",
            str(ROOT / "scenes/particles.yaml"),
            "--samples",
            "4",
            "--json",
        ],
    )
    assert result.exit_code == 0
    doc = json.loads(result.stdout)
    assert doc["ok"] is True
    assert {t["term"] for t in doc["terms"]} == {"circle", "goal", "(whole fabric)"}
    assert set(doc["terms"][0]["results"]) == set(PROPERTIES)


# ----------------------------------------------------------------------------------------- broken designs


def test_gated_forcing_term_fails_the_potential_check():
    """A parameterisation users can write: a forcing term with a velocity-gated metric has no potential."""
    path = ROOT / "tests/data/broken/check_gated_forcing.yaml"
    result = RUNNER.invoke(app, ["check", str(path), "--scene", str(ROOT / "scenes/particles.yaml"), "--samples", "6"])
    assert result.exit_code == 1, result.output
    assert re.search(r"FAIL term circle \(circle_repulsion\): forcing ∇ψ: force depends on the velocity", result.output)
    assert "Traceback" not in result.output


@dataclass(frozen=True)
class Bowl(Shape):
    """``g = 1 + c ‖x‖²``: a smooth, position-dependent, positive metric."""

    c: float = 0.5

    def __call__(self, x):
        return 1.0 + self.c * float(x @ x), 2.0 * self.c * x


@dataclass(frozen=True)
class Tilted(Shape):
    """``g = 1 + x₀²``: anisotropic, so ``g ∇ψ₁`` of a radial ``ψ₁`` is not a gradient field."""

    def __call__(self, x):
        grad = np.zeros_like(x)
        grad[0] = 2.0 * x[0]
        return 1.0 + float(x[0] ** 2), grad


@dataclass
class FaultyTerm(FabricTerm):
    fault: str = ""

    def evaluate(self, x, xd):
        ch = super().evaluate(x, xd)
        speed = float(np.linalg.norm(xd))
        if self.fault == "hd1":  # π = −‖ẋ‖ ∇ψ₁: homogeneous of degree 1, not 2
            _, dpsi = self.potential(x)
            return Channels(geometry=Spec.policy(ch.energy.M, -speed * dpsi), energy=ch.energy)
        if self.fault == "speed_metric":  # metric grows with the speed: not HD0
            s = 1.0 + speed
            return Channels(geometry=Spec(s * ch.geometry.M, s * ch.geometry.f), energy=ch.energy)
        if self.fault == "curvature":  # fe dropped: the energy spec no longer belongs to Le = g ‖ẋ‖²
            return Channels(geometry=ch.geometry, energy=Spec(ch.energy.M, np.zeros_like(x)))
        return ch


class NoParams(Params):
    k: float = Field(2.0, gt=0)


FAULTS = {
    # type name: (metric, role, fault, property that must fail)
    "broken_hd1": (Bowl(), "geometry", "hd1", "geometry HD2"),
    "broken_negative_metric": (Constant(-1.0), "geometry", "", "metric PSD"),
    "broken_speed_metric": (Bowl(), "geometry", "speed_metric", "metric HD0"),
    "broken_curl": (Tilted(), "forcing", "", "forcing ∇ψ"),
    "broken_curvature": (Bowl(), "geometry", "curvature", "energy conserved"),
}


def _faulty_type(name: str) -> type[TermType]:
    metric, default_role, fault, _ = FAULTS[name]

    class Faulty(TermType):
        Params = NoParams
        role = default_role

        def place(self, p, ctx, term, layer, role, form):
            space = ctx.add_space(f"root/{term}", ctx.point_space(None), Offset(ctx.goal()))
            t = FaultyTerm(term, layer, metric, SmoothNorm(p.k, 2.0), role, form, fault=fault)
            return [Placement(space, t)]

    Faulty.name = name
    return Faulty


@pytest.mark.parametrize("kind", list(FAULTS))
def test_check_fails_naming_the_term_and_the_property(kind, tmp_path, monkeypatch):
    monkeypatch.setitem(REGISTRY, kind, _faulty_type(kind))
    behavior = tmp_path / "broken.yaml"
    behavior.write_text(
        "name: broken\n"
        "layers:\n"
        "  - name: test\n"
        f"    terms: [{{name: bad, type: {kind}}}]\n"
        "objective: {name: goal, type: attraction}\n"
        "execution: {law: damping, beta: 4.0}\n"
    )
    scene = str(ROOT / "scenes/particles.yaml")
    prop = FAULTS[kind][3]
    result = RUNNER.invoke(app, ["check", str(behavior), "--scene", scene, "--samples", "6"])
    assert result.exit_code == 1, result.output
    assert f"FAIL term bad ({kind}): {prop}:" in result.output
    assert "Traceback" not in result.output
    report = run_check(behavior, scene, **FAST)
    terms = {t.term: t for t in report.terms}
    assert terms["bad"].results[prop].status == "fail"
    assert terms["goal"].ok  # the sound term next to it still passes


# ----------------------------------------------------------------------------------------- tree


def test_tree_shows_spaces_maps_dimensions_terms_layers_and_channels():
    result = RUNNER.invoke(
        app, ["tree", str(ROOT / "scenes/planar_arm.yaml"), "-b", str(ROOT / "behaviors/planar_arm/geometric.yaml")]
    )
    assert result.exit_code == 0, result.output
    out = result.output
    assert "root  R³  configuration space" in out
    assert re.search(r"limit/0/lower  R¹  ← CoordinateLimit\(index=0, sign=1, limit=-?\d", out)
    assert re.search(r"frame:tcp  R³  ← FramePoint\(frame=tcp\) from R³", out)
    assert "frame:link1_a/circle0  R¹  ← SphereDistance(" in out
    assert re.search(r"◆ goal  attraction  layer=objective  form=geometric  channel=forcing", out)
    assert re.search(r"◆ circle  circle_repulsion  layer=obstacle  form=geometric  channel=geometry", out)


def test_tree_with_set_override():
    result = RUNNER.invoke(
        app, ["tree", str(ROOT / "scenes/particles.yaml"), "--set", "fabric=lagrangian", "--problem", "p03"]
    )
    assert result.exit_code == 0, result.output
    assert "problem p03" in result.output
    assert "form=lagrangian  channel=forcing" in result.output


# ----------------------------------------------------------------------------------------- schemas


def _strict_json(text: str):
    def reject(constant):
        raise ValueError(f"{constant} is not JSON")

    return json.loads(text, parse_constant=reject)


def test_shipped_schemas_are_up_to_date():
    for kind, schema in all_schemas().items():
        path = ROOT / "behaviors/schemas" / f"{kind}.schema.json"
        assert path.exists(), f"run `fabricctl schema --out behaviors/schemas` ({path} missing)"
        _strict_json(path.read_text(encoding="utf-8"))  # no NaN / Infinity: editors reject them
        jsonschema.Draft202012Validator.check_schema(_strict_json(path.read_text(encoding="utf-8")))
        assert path.read_text(encoding="utf-8") == dumps(schema), (
            f"{path} is stale: run `fabricctl schema --out behaviors/schemas`"
        )


def _shipped_yaml() -> list[Path]:
    return sorted((ROOT / "behaviors").rglob("*.yaml")) + sorted((ROOT / "scenes").glob("*.yaml"))


@pytest.mark.parametrize("path", _shipped_yaml(), ids=lambda p: str(p.relative_to(ROOT)))
def test_shipped_file_has_a_modeline_to_its_schema_and_satisfies_it(path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    m = re.fullmatch(r"# yaml-language-server: \$schema=(\S+)", first)
    assert m, f"{path}: first line should be the schema modeline"
    kind = detect_kind(load_source(path))
    target = (path.parent / m.group(1)).resolve()
    assert target == (ROOT / "behaviors/schemas" / f"{kind}.schema.json").resolve()
    schema = json.loads(target.read_text(encoding="utf-8"))
    errors = [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(yaml.safe_load(path.read_text()))]
    assert not errors, errors


def test_schema_knows_each_term_types_params():
    schema = all_schemas()["layer"]
    validator = jsonschema.Draft202012Validator(schema)
    good = {"name": "l", "terms": [{"name": "c", "type": "circle_repulsion", "params": {"k_b": 3}}]}
    assert not list(validator.iter_errors(good))
    typo = {"name": "l", "terms": [{"name": "c", "type": "circle_repulsion", "params": {"kb": 3}}]}
    assert any("'kb' was unexpected" in e.message for e in validator.iter_errors(typo))
    negative = {"name": "l", "terms": [{"name": "c", "type": "circle_repulsion", "params": {"k_b": -3}}]}
    assert list(validator.iter_errors(negative))
    unknown = {"name": "l", "terms": [{"name": "c", "type": "circle_repulsoin"}]}
    assert list(validator.iter_errors(unknown))


def test_schema_allows_partial_files_that_extend():
    v = jsonschema.Draft202012Validator(all_schemas()["behavior"])
    assert not list(v.iter_errors({"extends": "base.yaml", "execution": {"v_d": 4.0}}))
    assert list(v.iter_errors({"execution": {"v_d": 4.0}}))  # without extends `law` is required
    assert list(v.iter_errors({"extends": "base.yaml", "execution": {"v_dd": 4.0}}))


def test_schema_command_writes_the_four_files(tmp_path):
    result = RUNNER.invoke(app, ["schema", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "behavior.schema.json",
        "layer.schema.json",
        "robot.schema.json",
        "scene.schema.json",
    ]
    result = RUNNER.invoke(app, ["schema", "--kind", "robot"])
    assert json.loads(result.stdout)["title"] == "fabricctl robot file"
