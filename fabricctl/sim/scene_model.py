"""The MuJoCo model of a scene, built with ``mujoco.MjSpec``: the system (a point on slide joints, or a
robot from its description) plus obstacle geoms. Robot/point geoms use ``contype=2, conaffinity=0`` and scene
geoms ``contype=0, conaffinity=2``: every contact MuJoCo reports is a system–scene collision."""

from __future__ import annotations

import mujoco
import numpy as np

from fabricctl.geometry import Box, Circle

SYSTEM_CONTYPE, SCENE_CONAFFINITY = 2, 2
_AXES = "xyz"


Obstacle = Circle | Box


def add_obstacles(spec: mujoco.MjSpec, obstacles: list[Obstacle]) -> list[str]:
    """Scene geoms: circles as tall cylinders along z, boxes as boxes; returns their names."""
    names = []
    for i, ob in enumerate(obstacles):
        name = getattr(ob, "name", "") or f"obstacle{i}"
        common = dict(name=name, contype=0, conaffinity=SCENE_CONAFFINITY, rgba=[0.8, 0.5, 0.3, 1])
        if isinstance(ob, Circle):
            c = np.zeros(3)
            c[: len(ob.center)] = ob.center
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[ob.radius, 1.0, 0], pos=c, **common)
        else:
            quat = [np.cos(ob.yaw / 2), 0, 0, np.sin(ob.yaw / 2)]
            spec.worldbody.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX, size=list(0.5 * ob.size), pos=list(ob.center), quat=quat, **common
            )
        names.append(name)
    return names


def add_point(spec: mujoco.MjSpec, dim: int, radius: float, mass: float) -> None:
    """A point mass on ``dim`` slide joints, each with a unit-gear motor."""
    body = spec.worldbody.add_body(name="point")
    for i in range(dim):
        axis = [0.0, 0.0, 0.0]
        axis[i] = 1.0
        body.add_joint(name=_AXES[i], type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
        spec.add_actuator(name=_AXES[i], target=_AXES[i], trntype=mujoco.mjtTrn.mjTRN_JOINT)
    body.add_geom(
        name="point",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[radius, 0, 0],
        mass=mass,
        contype=SYSTEM_CONTYPE,
        conaffinity=0,
    )
    body.add_site(name="tcp")


def new_spec(timestep: float, gravity: bool) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False  # joint ranges in radians, like everything else
    spec.option.timestep = timestep
    spec.option.gravity = [0.0, 0.0, -9.81 if gravity else 0.0]
    spec.worldbody.add_light(pos=[0.0, -1.0, 3.0], dir=[0.0, 0.3, -1.0], diffuse=[0.7, 0.7, 0.7])
    return spec
