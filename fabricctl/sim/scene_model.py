"""The MuJoCo model of a scene, built with ``mujoco.MjSpec``: the system (a point on slide joints, or a
robot from its description) plus obstacle geoms. Robot geoms use ``contype=2, conaffinity=2`` (a point's
``conaffinity=0``) and scene geoms ``contype=0, conaffinity=2``: every contact MuJoCo reports is a system–scene
collision or a robot's self-collision, never scene–scene."""

from __future__ import annotations

import mujoco
import numpy as np

from fabricctl.geometry import Box, Circle, Solid

SYSTEM_CONTYPE, SCENE_CONAFFINITY = 2, 2
_AXES = "xyz"


Obstacle = Circle | Box | Solid


def add_obstacles(
    spec: mujoco.MjSpec, obstacles: list[Obstacle], moving: frozenset[int] = frozenset()
) -> list[list[str]]:
    """Scene geoms: circles as tall cylinders along z, boxes, spheres, cylinders and capsules as themselves,
    meshes as MuJoCo meshes — one per connected part of the mesh (MuJoCo collides with the convex hull of each),
    or the whole mesh for a ``convex`` one. The obstacles ``moving`` sit in mocap bodies of their own (named as
    the obstacle; the runner moves them, ``sim/motion.py``; drawn blue), the others in the world body. Returns the
    geom names of each obstacle."""
    names = []
    for i, ob in enumerate(obstacles):
        name = getattr(ob, "name", "") or f"obstacle{i}"
        common = dict(contype=0, conaffinity=SCENE_CONAFFINITY, rgba=[0.8, 0.5, 0.3, 1])
        parent = spec.worldbody
        if i in moving:
            c = np.zeros(3)
            c[: len(ob.center)] = ob.center
            parent = spec.worldbody.add_body(name=name, mocap=True, pos=c)
            ob = _at_origin(ob)
            common["rgba"] = [0.35, 0.3, 0.85, 1]  # moving obstacles in blue
        if isinstance(ob, Circle):
            c = np.zeros(3)
            c[: len(ob.center)] = ob.center
            parent.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[ob.radius, 1.0, 0], pos=c, **common
            )
            names.append([name])
            continue
        pose = dict(pos=list(map(float, ob.center)), quat=list(ob.quaternion() if isinstance(ob, Box) else ob.quat))
        if isinstance(ob, Box):
            parent.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(0.5 * ob.size), **pose, **common
            )
            names.append([name])
        elif ob.kind == "mesh":
            parts = [np.arange(len(ob.faces))] if ob.convex else mesh_parts(ob.faces)
            geoms = []
            for j, tri in enumerate(parts):
                gname = name if j == 0 else f"{name}/{j}"
                used, faces = np.unique(ob.faces[tri], return_inverse=True)
                spec.add_mesh(
                    name=f"mesh:{gname}",
                    uservert=ob.vertices[used].reshape(-1).tolist(),
                    userface=faces.reshape(-1).tolist(),
                )
                parent.add_geom(
                    name=gname, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"mesh:{gname}", **pose, **common
                )
                geoms.append(gname)
            names.append(geoms)
        else:
            kind = {
                "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
                "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
            }[ob.kind]
            parent.add_geom(name=name, type=kind, size=[ob.radius, 0.5 * ob.length, 0], **pose, **common)
            names.append([name])
    return names


def mesh_parts(faces: np.ndarray) -> list[np.ndarray]:
    """The triangles of each connected part of a mesh (triangles sharing a vertex are connected)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nv = int(faces.max()) + 1
    rows = np.repeat(np.arange(len(faces)), 3)
    incidence = coo_matrix((np.ones(rows.size), (rows, faces.reshape(-1))), shape=(len(faces), nv)).tocsr()
    _, label = connected_components(incidence @ incidence.T, directed=False)
    return [np.flatnonzero(label == c) for c in range(label.max() + 1)]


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


def _at_origin(ob: Obstacle) -> Obstacle:
    """``ob`` centred at its body's origin (a mocap body carries the centre)."""
    from dataclasses import replace

    return replace(ob, center=np.zeros_like(np.asarray(ob.center, dtype=float)))
