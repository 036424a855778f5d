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
from pydantic import Field

from fabricctl.config.errors import ConfigError, unknown_name_hint
from fabricctl.config.source import FiniteFloat, StrictModel, load_source, validate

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


def convert(path: Path, set_name: str, limit: int | None, out: Path, robot: Path, behavior: Path) -> dict:
    """The scene (a mapping) of set ``set_name`` of the robometrics file ``path`` (its first ``limit``
    problems); ``robot``/``behavior`` are the files it names, written relative to ``out``'s directory."""
    src = load_source(path)
    if set_name not in src.data:
        hint = unknown_name_hint(set_name, list(src.data), what="sets") + f" (in {path})"
        raise ConfigError.simple("--set", f"no problem set {set_name!r}", hint, line=1, col=1)
    problems = validate(src, list[Problem], keypath_prefix=(set_name,))
    if limit is not None:
        problems = problems[:limit]
    obstacles: list[dict] = []
    scene_problems: list[dict] = []
    for i, p in enumerate(problems):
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
        scene_problems.append(
            {
                "id": pid,
                "start": list(p.start),
                "target": {"frame": g.frame, "position": list(g.position_xyz), "orientation": list(g.quaternion_wxyz)},
                "obstacles": names,
            }
        )
    rel = Path(os.path.relpath(robot.resolve(), out.resolve().parent))
    return {
        "name": f"robometrics_{set_name}",
        "description": f"robometrics set {set_name}: {len(scene_problems)} problems from {path.name}",
        "system": {"type": "robot", "robot": rel.as_posix(), "base_pose": [0.0, 0.0, 0.0]},
        "duration": 15.0,
        "integrator": {"method": "rk43", "dt": 0.005},
        "tracking": {"dt": 0.001, "kp": 400.0, "kd": 40.0},
        # robometrics' rule: the hand within 1 cm of the goal position, no collision, no joint limit crossed
        "success": {"tolerance": 0.01, "rest_speed": 0.1, "stop_at_rest": True, "max_speed": 20.0},
        "behavior": Path(os.path.relpath(behavior.resolve(), out.resolve().parent)).as_posix(),
        "obstacles": obstacles,
        "problems": scene_problems,
        "splits": {set_name: {"description": f"robometrics set {set_name}", "problems": "all"}},
    }


def write_scene(scene: dict, out: Path, source: Path, set_name: str) -> None:
    """``scene`` as YAML with the schema modeline and the licence note of the problems."""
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
