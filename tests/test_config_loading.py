"""YAML loading with positions, pydantic error conversion, --set overrides (fabricctl.config)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Annotated, Literal

import pytest
import yaml
from pydantic import Field

from fabricctl.config import (
    ConfigError,
    FiniteFloat,
    Issue,
    IssueCollector,
    PositionLoader,
    Source,
    StrictModel,
    apply_overrides,
    format_keypath,
    load_source,
    parse_keypath,
    parse_set,
    suggest,
    validate,
    with_overrides,
)

# ----------------------------------------------------------------------------- models (behaviour-like)


class Term(StrictModel):
    name: str
    type: str
    params: dict[str, FiniteFloat] = {}
    weight: float = Field(1.0, gt=0, le=10)


class Layer(StrictModel):
    name: str
    combine: Literal["sum", "priority"] = "sum"
    terms: list[Term]


class Obstacle(StrictModel):
    shape: Literal["sphere"]
    radius: float = Field(gt=0)


class Box(StrictModel):
    shape: Literal["box"]
    size: list[float]


class Behaviour(StrictModel):
    name: str
    dt: FiniteFloat = Field(0.01, gt=0, lt=1)
    layers: list[Layer]
    obstacles: dict[str, Annotated[Obstacle | Box, Field(discriminator="shape")]] = {}


GOOD = """\
name: reach
dt: 0.002
layers:
  - name: base
    terms:
      - name: goal
        type: attractor
        params: {k: 2.0, alpha: 10}
      - name: damp
        type: damper
        params:
          k_b: 5
obstacles:
  ball: {shape: sphere, radius: 0.1}
"""


def write(tmp_path: Path, text: str, name: str = "behaviour.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def errors_of(fn, *args, **kwargs) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        fn(*args, **kwargs)
    return info.value


# ----------------------------------------------------------------------------- loading & positions


def test_load_good_file_and_positions(tmp_path):
    p = write(tmp_path, GOOD)
    src = load_source(p)
    assert src.path == p
    assert src.data["layers"][0]["terms"][1]["params"] == {"k_b": 5}
    assert src.position(("name",)) == (1, 1)
    assert src.value_position(("name",)) == (1, 7)
    assert src.position(("layers", 0)) == (4, 5)  # list item start (after "- ")
    assert src.position(("layers", 0, "terms", 1, "params", "k_b")) == (12, 11)
    assert src.value_position(("layers", 0, "terms", 0, "params", "alpha")) == (8, 33)
    # missing keypath -> nearest existing parent
    assert src.position(("layers", 0, "terms", 1, "params", "nope")) == (11, 9)
    assert src.position("layers[0].terms[1].params.k_b") == (12, 11)
    model = validate(src, Behaviour)
    assert model.layers[0].terms[0].params["alpha"] == 10.0
    assert isinstance(model.obstacles["ball"], Obstacle)


def test_loader_is_safe():
    assert issubclass(PositionLoader, yaml.SafeLoader)
    err = errors_of(Source.from_string, "a: !!python/object/apply:os.system ['true']\n", "x.yaml")
    assert err.issues[0].line == 1


def test_unknown_key_exact_position_and_did_you_mean(tmp_path):
    p = write(
        tmp_path,
        """\
        name: reach
        layers:
          - name: base
            terms:
              - name: goal
                type: attractor
                wieght: 2
        """,
    )
    err = errors_of(validate, load_source(p), Behaviour)
    assert len(err.issues) == 1
    issue = err.issues[0]
    assert (issue.line, issue.col) == (7, 9)
    assert issue.keypath == "layers[0].terms[0].wieght"
    assert issue.path == str(p)
    assert "unknown key 'wieght'" in issue.message
    assert "did you mean 'weight'?" in issue.hint
    assert "name, params, type, weight" in issue.hint
    text = str(err)
    assert text.splitlines()[0] == f"{p}:7:9: layers[0].terms[0].wieght: unknown key 'wieght'"
    assert text.splitlines()[1].startswith("  hint: did you mean 'weight'?")


def test_did_you_mean_top_level_and_discriminated_union_in_dict(tmp_path):
    p = write(
        tmp_path,
        """\
        name: reach
        layrs: []
        layers: []
        obstacles:
          ball: {shape: sphere, radius: 0.1, radus: 2}
          crate: {shape: box, size: [1, 2], sise: 3}
        """,
    )
    err = errors_of(validate, load_source(p), Behaviour)
    by_kp = {i.keypath: i for i in err.issues}
    assert "did you mean 'layers'?" in by_kp["layrs"].hint
    assert (by_kp["obstacles.ball.radus"].line, by_kp["obstacles.ball.radus"].col) == (5, 38)
    assert "did you mean 'radius'?" in by_kp["obstacles.ball.radus"].hint
    # the Box member is picked from shape: box
    assert "did you mean 'size'?" in by_kp["obstacles.crate.sise"].hint
    assert "radius" not in by_kp["obstacles.crate.sise"].hint


class Robot(StrictModel):
    kind: Literal["robot"]
    robot: str  # same spelling as the tag: pydantic's loc is ("system", "robot", ...)
    dof: int = Field(7, ge=1)


class Point(StrictModel):
    kind: Literal["point"]
    dim: int = 2


class Scene(StrictModel):
    system: Annotated[Robot | Point, Field(discriminator="kind")]
    items: list[Layer | str] = []
    plain: list[Robot | Point] = []


def test_union_locations_and_noise_filtering():
    src = Source.from_string(
        textwrap.dedent(
            """\
            system: {kind: robot, robot: r.yaml, dof: 0, dfo: 1}
            items:
              - base.yaml
              - {nmae: x, terms: []}
            plain:
              - {kind: point, dim: x}
            """
        ),
        "scene.yaml",
    )
    err = errors_of(validate, src, Scene)
    got = [(i.keypath, i.line, i.col, i.message) for i in err.issues]
    assert got == [
        ("system.dof", 1, 43, "0 is out of range: must be greater than or equal to 1"),
        ("system.dfo", 1, 46, "unknown key 'dfo'"),
        ("items[1].name", 4, 5, "missing required key 'name'"),  # at the item's '{'
        ("items[1].nmae", 4, 6, "unknown key 'nmae'"),  # no "expected a string" from the str member
        ("plain[0].dim", 6, 24, "expected an integer, found a string ('x')"),  # no Robot-member noise
    ]
    assert "did you mean 'dof'?" in err.issues[1].hint


def test_all_errors_reported_at_once(tmp_path):
    p = write(
        tmp_path,
        """\
        name: reach
        layers:
          - name: base
            combine: summ
            terms:
              - name: goal
                type: attractor
                weight: -1
              - type: damper
        """,
    )
    err = errors_of(validate, load_source(p), Behaviour)
    assert len(err.issues) == 3
    assert [(i.keypath, i.line, i.col) for i in err.issues] == [
        ("layers[0].combine", 4, 14),
        ("layers[0].terms[0].weight", 8, 17),
        ("layers[0].terms[1].name", 9, 9),  # missing -> position of the parent mapping
    ]
    literal, rng, missing = err.issues
    assert "did you mean 'sum'?" in literal.hint and "priority" in literal.hint
    assert "greater than 0" in rng.message
    assert rng.hint == "allowed range: 0 < value <= 10"
    assert "missing required key 'name'" in missing.message
    assert len(str(err).splitlines()) == 3 + 2  # 3 issues, 2 with hints


def test_out_of_range_message_includes_bound(tmp_path):
    p = write(tmp_path, "name: r\ndt: 5\nlayers: []\n")
    (issue,) = errors_of(validate, load_source(p), Behaviour).issues
    assert (issue.keypath, issue.line, issue.col) == ("dt", 2, 5)
    assert issue.message == "5 is out of range: must be less than 1"
    assert issue.hint == "allowed range: 0 < value < 1"


@pytest.mark.parametrize("spelling", [".nan", ".inf", "-.inf", "nan", "'inf'"])
def test_nan_and_inf_rejected(tmp_path, spelling):
    term = f"{{name: t, type: x, params: {{k: {spelling}}}}}"
    p = write(tmp_path, f"name: r\nlayers:\n  - name: l\n    terms:\n      - {term}\n")
    (issue,) = errors_of(validate, load_source(p), Behaviour).issues
    assert issue.keypath == "layers[0].terms[0].params.k"
    assert (issue.line, issue.col) == (5, 40)
    assert "finite" in issue.message


def test_wrong_type_says_expected_and_found(tmp_path):
    p = write(tmp_path, "name: r\nlayers:\n  - name: l\n    terms: {a: 1}\n")
    (issue,) = errors_of(validate, load_source(p), Behaviour).issues
    assert issue.keypath == "layers[0].terms"
    assert issue.message == "expected a list, found a mapping (keys: a)"
    assert (issue.line, issue.col) == (4, 5)


def test_bad_yaml_syntax_position(tmp_path):
    p = write(tmp_path, "name: r\nlayers: [1, 2\nfoo: 3\n")
    (issue,) = errors_of(load_source, p).issues
    assert (issue.line, issue.col) == (3, 4)
    assert issue.message.startswith("invalid YAML")
    assert issue.keypath == "layers"  # the key the broken flow list belongs to, read off the text
    assert str(issue).startswith(f"{p}:3:4: layers: invalid YAML")


def test_tab_indentation_hint(tmp_path):
    p = write(tmp_path, "name: r\nlayers:\n\t- 1\n")
    (issue,) = errors_of(load_source, p).issues
    assert (issue.line, issue.col) == (3, 1)
    assert "tab" in issue.hint


def test_duplicate_key_at_second_occurrence(tmp_path):
    p = write(tmp_path, "name: r\nlayers:\n  - name: a\n    terms: []\n    name: b\n")
    (issue,) = errors_of(load_source, p).issues
    assert (issue.line, issue.col) == (5, 5)
    assert "duplicate key 'name'" in issue.message
    assert "line 3, column 5" in issue.hint


def test_merge_keys_may_override_without_duplicate_error():
    src = Source.from_string("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 3\n")
    assert src.data["d"] == {"x": 3, "y": 2}
    assert src.position(("d", "x")) == (4, 3)


def test_missing_file_message(tmp_path):
    write(tmp_path, GOOD, "reach.yaml")
    err = errors_of(load_source, tmp_path / "raech.yaml")
    (issue,) = err.issues
    assert issue.path == str(tmp_path / "raech.yaml")
    assert "file not found" in issue.message
    assert "reach.yaml" in issue.hint
    assert str(err).startswith(f"{tmp_path / 'raech.yaml'}: file not found")


@pytest.mark.parametrize("text", ["", "# only a comment\n", "---\n"])
def test_empty_file(tmp_path, text):
    (issue,) = errors_of(load_source, write(tmp_path, text)).issues
    assert "empty" in issue.message
    assert issue.line >= 1


@pytest.mark.parametrize("text", ["- a\n- b\n", "just text\n"])
def test_top_level_must_be_mapping(tmp_path, text):
    (issue,) = errors_of(load_source, write(tmp_path, text)).issues
    assert "top level must be a mapping" in issue.message
    assert (issue.line, issue.col) == (1, 1)


def test_validate_sub_tree_with_prefix(tmp_path):
    src = load_source(write(tmp_path, GOOD.replace("type: damper", "type: damper\n        gain: 1")))
    err = errors_of(validate, src, Layer, keypath_prefix=("layers", 0))
    (issue,) = err.issues
    assert issue.keypath == "layers[0].terms[1].gain"
    assert (issue.line, issue.col) == (11, 9)


# ----------------------------------------------------------------------------- --set overrides


def test_parse_set_values_and_paths():
    assert parse_set("a.b=3") == (("a", "b"), 3)
    assert parse_set("a.b=true") == (("a", "b"), True)
    assert parse_set("a=[1,2]") == (("a",), [1, 2])
    assert parse_set("layers[0].terms[1].params.k_b=30") == (("layers", 0, "terms", 1, "params", "k_b"), 30)
    assert parse_set("name=foo=bar") == (("name",), "foo=bar")
    assert parse_set('m["a.b"]=1') == (("m", "a.b"), 1)
    assert parse_set("x=") == (("x",), None)


def test_keypath_round_trip():
    kp = ("layers", 0, "terms", 2, "params", "k_b")
    assert format_keypath(kp) == "layers[0].terms[2].params.k_b"
    assert parse_keypath("layers[0].terms[2].params.k_b") == kp
    assert parse_keypath(format_keypath(("a", "b.c", -1))) == ("a", "b.c", -1)


def test_apply_overrides_nested_and_list_paths(tmp_path):
    src = load_source(write(tmp_path, GOOD))
    data = apply_overrides(
        src.data,
        ["layers[0].terms[1].params.k_b=30", "dt=0.005", "layers[0].terms[-1].params.new=1", "extra.a.b=2"],
    )
    assert data["layers"][0]["terms"][1]["params"] == {"k_b": 30, "new": 1}
    assert data["dt"] == 0.005
    assert data["extra"] == {"a": {"b": 2}}  # missing mapping keys are created
    assert src.data["layers"][0]["terms"][1]["params"] == {"k_b": 5}  # input untouched
    assert apply_overrides({"a": 1}, [(("b", "c"), [1])]) == {"a": 1, "b": {"c": [1]}}


def test_overridden_values_are_positioned_at_origin(tmp_path):
    src = with_overrides(load_source(write(tmp_path, GOOD)), ["layers[0].terms[1].params.k_b=.nan", "dt=3"])
    assert src.origin_of(("dt",)) == "--set" and src.origin_of(("name",)) is None
    err = errors_of(validate, src, Behaviour)
    rendered = [str(i).splitlines()[0] for i in err.issues]
    # --set:N:COL: the N-th override, the column of its value
    assert "--set:2:4: dt: 3 is out of range: must be less than 1" in rendered
    assert any(r.startswith("--set:1:31: layers[0].terms[1].params.k_b: nan") for r in rendered)
    # untouched entries keep their file positions
    assert src.locate(("layers", 0, "terms", 0, "name")) == (str(tmp_path / "behaviour.yaml"), 6, 15)


def test_set_errors_name_the_path(tmp_path):
    src = load_source(write(tmp_path, GOOD))
    err = errors_of(
        apply_overrides,
        src.data,
        ["layers[3].name=x", "name.sub=1", "layers[0].terms.damp.params.k_b=1"],
    )
    assert len(err.issues) == 3
    past_end, under_scalar, by_name = err.issues
    assert past_end.path == "--set" and (past_end.line, past_end.col) == (1, 1)
    assert past_end.keypath == "layers[3].name"
    assert "out of range" in past_end.message and "valid indices: 0..0" in past_end.hint
    assert under_scalar.keypath == "name.sub"
    assert "name is a string" in under_scalar.message
    assert "existing keys: name, dt, layers, obstacles" in under_scalar.hint
    assert "did you mean layers[0].terms[1]?" in by_name.hint
    assert str(err).startswith("--set:1:1: layers[3].name: index 3 is out of range")


def test_set_syntax_errors():
    assert "KEY.PATH=VALUE" in errors_of(parse_set, "novalue").issues[0].message
    (issue,) = errors_of(parse_set, "a..b=1").issues
    assert issue.path == "--set" and issue.col == 3
    assert "value is not valid YAML" in errors_of(parse_set, "a=[1,").issues[0].message


# ----------------------------------------------------------------------------- helpers


def test_suggest():
    assert suggest("atractor", ["attractor", "repeller", "damper"]) == "attractor"
    assert suggest("Damper", ["attractor", "damper"]) == "damper"
    assert suggest("zzz", ["attractor", "damper"]) is None
    assert suggest("x", []) is None


def test_issue_collector_and_at(tmp_path):
    src = load_source(write(tmp_path, GOOD))
    issues = IssueCollector()
    issues.at(src, ("layers", 0, "terms", 0, "type"), "unknown term type 'attractor'", "did you mean 'x'?")
    with issues.catch():
        raise ConfigError.at(src, "obstacles.ball", "obstacle outside workspace")
    issues.add(Issue("other.yaml", 2, 3, "frame", "unknown frame"))
    a, b, c = issues.issues
    assert (a.line, a.col, a.keypath) == (7, 15, "layers[0].terms[0].type")  # scalar -> value position
    assert (b.line, b.col) == (14, 3)  # mapping -> key position
    assert str(c) == "other.yaml:2:3: frame: unknown frame"


# ----------------------------------------------------------------------------- libyaml's parser, same results

ROOT = Path(__file__).resolve().parents[1]
_FILES = sorted(p for p in ROOT.glob("**/*.yaml") if "runs" not in p.parts and p.stat().st_size < 2**21)


@pytest.mark.parametrize("text", [
    "a: 1\nb: [1, 2, {c: 3}]\n",
    "ünïcode: 'ä'\nkey: {x: [1, 2], 'y ü': 'ß'}\nlist:\n  - é: 1\n    ö: [a, b]\n",
    "base: &b {k: 1, m: 2}\nuse:\n  <<: *b\n  k: 3\n",
    "s: |\n  multi\n  line\nt: >\n  folded\n  text\nu: \"q\\u00e9\"\n",
    "x: ~\ny: .inf\nz: 0x1f\nw: 1_000\nv: 2001-12-14\n",
    "\ufeffbom: 1\n",
])  # fmt: skip
def test_libyaml_parser_gives_the_reference_loaders_data_and_positions(text):
    from fabricctl.config.source import FastLoader, PositionLoader, _parse

    assert FastLoader is not None
    fast, ref = _parse(FastLoader, "t", text), _parse(PositionLoader, "t", text)
    assert fast[1] == ref[1] and fast[2] == ref[2]


@pytest.mark.parametrize("text", ["a:\t1\n", "a: 1\n\tb: 2\n", "k: \u2028x\n", "a: {b: 1\n", "a: 1\na: 2\n",
                                  "a: \x07\n"])  # fmt: skip
def test_a_text_libyaml_reads_differently_is_reported_as_the_reference_loader_reports_it(text):
    from fabricctl.config.source import PositionLoader, _parse

    try:
        ref = _parse(PositionLoader, "t.yaml", text)
    except yaml.YAMLError:
        with pytest.raises(ConfigError):
            Source.from_string(text, "t.yaml")
    else:
        src = Source.from_string(text, "t.yaml")
        assert src.data == ref[1] and src.key_positions == ref[2][0]


def test_libyaml_parser_gives_the_reference_loaders_data_and_positions_on_every_shipped_file():
    from fabricctl.config.source import FastLoader, PositionLoader, _parse

    assert len(_FILES) > 40
    for path in _FILES:
        text = path.read_text(encoding="utf-8")
        try:
            ref = _parse(PositionLoader, str(path), text)
        except (yaml.YAMLError, ConfigError):
            with pytest.raises((yaml.YAMLError, ConfigError)):
                _parse(FastLoader, str(path), text)
            continue
        fast = _parse(FastLoader, str(path), text)
        assert fast[1] == ref[1] and fast[2] == ref[2], path


def test_mutated_files_load_or_fail_as_with_the_reference_loader_alone():
    """Random small edits of the shipped files (the kind a user makes): the same data and positions, or an error,
    as the pure-Python loader gives (6,000 such cases agreed when the libyaml path was written)."""
    import random

    from fabricctl.config.source import PositionLoader, _parse

    rng = random.Random(11)
    texts = [p.read_text(encoding="utf-8") for p in _FILES if p.stat().st_size < 20_000]
    pieces = [*":-[]{},#&*!|>'\"%@` \n?", "  ", "\n  ", "- ", ": ", "\\", "é", ".inf", "~", "<<: ", "\r\n", "&a ", "*a",
              "!!str ", "\t"]  # fmt: skip
    for _ in range(400):
        t = rng.choice(texts)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(t))
            t = t[:i] + rng.choice(pieces) + t[i:] if rng.random() < 0.5 else t[:i] + t[i + rng.randint(1, 3):]
        try:
            root, data, positions = _parse(PositionLoader, "t", t)
            ref = (data, positions) if isinstance(data, dict) else None
        except (yaml.YAMLError, ConfigError, RecursionError):
            ref = None
        try:
            src = Source.from_string(t, "t")
            got = (src.data, (src.key_positions, src.value_positions, src.collection_paths))
        except ConfigError:
            got = None
        assert got == ref, t
