"""``fabricctl import robometrics``: a robometrics problem file (MπNets / MotionBenchMaker sets for the Panda) as
one scene: per problem its start, its ``panda_hand`` pose goal and its own cuboids and cylinders
(``problems[].obstacles``); robometrics' success rule (hand within 1 cm of the goal, no collision, no joint limit
crossed; orientation error reported, not judged); one split per imported set.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import Field, ValidationError

from fabricctl.config.errors import ConfigError, Issue, format_keypath, unknown_name_hint
from fabricctl.config.source import MAX_NODES, FiniteFloat, StrictModel

_Pose = Annotated[list[FiniteFloat], Field(min_length=7, max_length=7, description="x y z qw qx qy qz")]
_Positive = Annotated[FiniteFloat, Field(gt=0)]

NOTE = """\
# Imported by `fabricctl import robometrics` from {source} (set {set_name}).
# Problems: robometrics (github.com/fishbotics/robometrics), MIT licence; the MπNets data (MIT) and the
# MotionBenchMaker data (BSD-3). Keep this note with any copy of this file.
"""


class Cuboid(StrictModel):
    dims: Annotated[list[_Positive], Field(min_length=3, max_length=3, description="full side lengths (m)")]
    pose: _Pose


class Cylinder(StrictModel):
    height: _Positive
    radius: _Positive
    pose: _Pose


class Obstacles(StrictModel):
    cuboid: dict[str, Cuboid] = Field(default_factory=dict)
    cylinder: dict[str, Cylinder] = Field(default_factory=dict)


class GoalPose(StrictModel):
    frame: Literal["panda_hand"]
    position_xyz: Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
    quaternion_wxyz: Annotated[list[FiniteFloat], Field(min_length=4, max_length=4)]


class Problem(StrictModel):
    start: Annotated[list[FiniteFloat], Field(min_length=7, max_length=7)]
    goal_pose: GoalPose
    obstacles: Obstacles = Field(default_factory=Obstacles)
    world_frame: Literal["panda_link0"] = "panda_link0"
    goal_ik: list[list[FiniteFloat]] = Field(default_factory=list)
    collision_buffer_ik: FiniteFloat = 0.0


def parse(path: Path) -> tuple[str, object]:
    """The text of the robometrics file ``path`` and its data."""
    if not path.is_file():
        raise ConfigError.simple(str(path), "no such file", "the robometrics problem file (YAML)")
    text = path.read_text(encoding="utf-8")
    try:
        return text, yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = dict(line=mark.line + 1, col=mark.column + 1) if mark else {}
        raise ConfigError.simple(str(path), f"invalid YAML: {exc.problem}", **at) from None


def read_set(
    path: Path, set_name: str, skip: int, limit: int | None, parsed: tuple[str, object] | None = None
) -> list[Problem]:
    """Problems ``skip … skip + limit`` of set ``set_name``. A benchmark file is data, not configuration: it is
    read with yaml's safe C loader without the configuration files' size limits (the full sets are tens of MB);
    a problem that does not fit the format is reported at its ``FILE:LINE:COL`` (positions from a second,
    composing pass that only runs then)."""
    text, data = parsed or parse(path)
    if not isinstance(data, dict) or set_name not in data:
        sets = list(data) if isinstance(data, dict) else []
        hint = unknown_name_hint(set_name, sets, what="sets") + f" (in {path})"
        raise ConfigError.simple("--set", f"no problem set {set_name!r}", hint, line=1, col=1)
    items = data[set_name]
    if not isinstance(items, list):
        raise ConfigError.simple(str(path), f"{set_name}: expected a list of problems", keypath=set_name)
    end = len(items) if limit is None else skip + limit
    problems = []
    for i, item in enumerate(items[skip:end], start=skip):
        try:
            problems.append(Problem.model_validate(item))
        except ValidationError as exc:
            raise ConfigError(_located(path, text, (set_name, i), exc)) from None
    return problems


def _located(path: Path, text: str, prefix: tuple, exc: ValidationError) -> list[Issue]:
    """Each pydantic error of the problem at ``prefix`` at the line and column of the deepest node it names."""
    root = yaml.compose(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    issues = []
    for e in exc.errors(include_url=False):
        kp = (*prefix, *e["loc"])
        node, mark = root, root.start_mark
        for part in kp:
            if isinstance(node, yaml.MappingNode):
                node = next((v for k, v in node.value if k.value == str(part)), None)
            elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
                node = node.value[part]
            else:
                node = None
            if node is None:
                break
            mark = node.start_mark
        issues.append(Issue(str(path), mark.line + 1, mark.column + 1, format_keypath(kp), e["msg"]))
    return issues


def set_names(data: object, text: str) -> list[str]:
    """The sets ``text`` names: ``all`` (every set of the file's ``data``, in file order) or names joined by
    commas."""
    if text.strip() != "all":
        names = list(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    else:
        names = list(data) if isinstance(data, dict) else []
    if not names:
        raise ConfigError.simple("--set", f"no set named in {text!r}", "a set's name, several joined by commas, or all",
                                 line=1, col=1)  # fmt: skip
    return names


def convert(
    path: Path, set_name: str, limit: int | None, out: Path, robot: Path, behavior: Path, skip: int = 0
) -> dict:
    """The scene (a mapping) of problems ``skip … skip + limit`` of each set ``set_name`` names (one, several
    joined by commas, or ``all``: ``set_names``) of the robometrics file ``path``, a split per set;
    ``robot``/``behavior`` are the files it names, written relative to ``out``'s directory."""
    parsed = parse(path)  # once for all the sets read from it
    names = set_names(parsed[1], set_name)
    obstacles: list[dict] = []
    scene_problems: list[dict] = []
    splits = {}
    for name in names:
        ids = _convert_set(read_set(path, name, skip, limit, parsed), name, skip, obstacles, scene_problems)
        splits[name] = {"description": f"robometrics set {name}", "problems": "all" if len(names) == 1 else ids}
    rel = Path(os.path.relpath(robot.resolve(), out.resolve().parent))
    one = names[0] if len(names) == 1 else None
    return {
        "name": f"robometrics_{one or path.stem}",
        "description": f"robometrics {f'set {one}' if one else f'{len(names)} sets'}: {len(scene_problems)} problems "
        f"from {path.name}",
        "system": {"type": "robot", "robot": rel.as_posix(), "base_pose": [0.0, 0.0, 0.0]},
        "duration": 15.0,
        "integrator": {"method": "rk43", "dt": 0.005},
        "tracking": {"dt": 0.001, "kp": 400.0, "kd": 40.0},
        # robometrics' rule: the hand within 1 cm of the goal position, no collision, no joint limit crossed
        "success": {"tolerance": 0.01, "rest_speed": 0.1, "stop_at_rest": True, "max_speed": 20.0},
        "behavior": Path(os.path.relpath(behavior.resolve(), out.resolve().parent)).as_posix(),
        "obstacles": obstacles,
        "problems": scene_problems,
        "splits": splits,
    }


def _convert_set(problems: list[Problem], set_name: str, skip: int, obstacles: list, scene_problems: list) -> list[str]:
    """Append the obstacles and problems of set ``set_name`` (``problems`` from its ``skip``-th on); their ids."""
    ids = []
    for i, p in enumerate(problems, start=skip):
        pid = f"{set_name}_{i:04d}"
        names = []
        for kind, shapes in (("cuboid", p.obstacles.cuboid), ("cylinder", p.obstacles.cylinder)):
            for name, shape in shapes.items():
                ob: dict = {"name": f"{pid}/{name}"}
                if kind == "cuboid":
                    ob.update(type="box", size=list(shape.dims))
                else:
                    ob.update(type="cylinder", radius=shape.radius, height=shape.height)
                ob.update(center=list(shape.pose[:3]), orientation=list(shape.pose[3:]))
                obstacles.append(ob)
                names.append(ob["name"])
        g = p.goal_pose
        ids.append(pid)
        scene_problems.append(
            {
                "id": pid,
                "start": list(p.start),
                "target": {"frame": g.frame, "position": list(g.position_xyz), "orientation": list(g.quaternion_wxyz)},
                "obstacles": names,
            }
        )
    return ids


def _nodes(value) -> int:
    """YAML nodes of ``value`` as the loader counts them (every mapping key, value and collection)."""
    if isinstance(value, dict):
        return 1 + sum(1 + _nodes(v) for v in value.values())
    if isinstance(value, list):
        return 1 + sum(_nodes(v) for v in value)
    return 1


def write_scene(scene: dict, out: Path, source: Path, set_name: str) -> None:
    """``scene`` as YAML with the schema modeline and the licence note of the problems; refused if the
    configuration loader could not read it back (more than ``MAX_NODES`` values), with how many would fit."""
    n = _nodes(scene)
    if n > MAX_NODES:
        fit = int(len(scene["problems"]) * MAX_NODES / n * 0.95)
        raise ConfigError.simple(
            "--limit",
            f"{len(scene['problems'])} problems make a scene of {n} values, more than a scene may hold ({MAX_NODES})",
            f"import at most {fit} problems per scene: --limit {fit}, then --skip {fit} --limit {fit}, …",
            line=1,
            col=1,
        )
    header = "# yaml-language-server: $schema=" + _schema_path(out) + "\n"
    header += NOTE.format(source=source.name, set_name=set_name)
    out.write_text(header + yaml.dump(scene, Dumper=_Dumper, sort_keys=False, width=120), encoding="utf-8")


class _Dumper(yaml.SafeDumper):
    """Lists of numbers on one line."""


def _list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, int | float) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _list)


def _schema_path(out: Path) -> str:
    schemas = Path(__file__).resolve().parents[2] / "behaviors" / "schemas" / "scene.schema.json"
    return Path(os.path.relpath(schemas, out.resolve().parent)).as_posix()
