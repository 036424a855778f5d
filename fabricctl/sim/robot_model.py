"""Build a :class:`~fabricctl.robots.Robot` into a ``mujoco.MjSpec`` from the same URDF Pinocchio reads.

The URDF is parsed here (not by MuJoCo's URDF importer) so that the MuJoCo tree is exactly the
Pinocchio one:

* one body per URDF link, named ``prefix + link``; a child body sits at
  ``T_child = T_origin · T_joint(q_lock)`` in its parent, where ``T_joint`` is the joint motion at the
  locked value for a locked joint and the identity otherwise (the movable joints then add a
  hinge/slide at the body origin about ``axis``);
* the root link is welded to the world at ``T_base = (Rz(θ), [x, y, 0])``;
* inertias from ``<inertial>``: ``I_body = R I Rᵀ`` about ``ipos``; links without one get zero mass;
* collision geometry only (``<visual>`` is dropped): boxes, cylinders, spheres, capsules and STL/OBJ
  meshes, with ``contype=2, conaffinity=2``: robot–robot contacts (self-collision; MuJoCo leaves out parent–child
  pairs) and, with the scene geoms' ``contype=0, conaffinity=2``, robot–scene contacts, never scene–scene;
* joints without damping, armature or friction loss, limited to the robot's position range (MuJoCo enforces
  it); one ``motor`` actuator per joint, gear 1, named after the joint, its control range ``±effort`` of the
  robot's rated limits (none without them);
* sites ``prefix + "tcp"`` and ``prefix + point.name`` for each collision point (a sphere of that radius).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from fabricctl.robots.description import Robot, resolve_uri

__all__ = ["RobotInMujoco", "RobotIndices", "add_robot", "ROBOT_CONTYPE", "ROBOT_CONAFFINITY"]

ROBOT_CONTYPE = 2
ROBOT_CONAFFINITY = 2
_MESH_SUFFIXES = {".stl", ".obj", ".msh"}
_SITE_GROUP = 4  # hidden by default in the viewer


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotIndices:
    """Indices of one robot in a compiled ``mujoco.MjModel``; ``q = data.qpos[qpos_adr]``."""

    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    joint_ids: np.ndarray
    actuator_ids: np.ndarray
    geom_ids: np.ndarray
    geom_id_set: frozenset[int]
    tcp_site_id: int
    point_site_ids: np.ndarray
    """Site ids of the collision points, in ``robot.collision_points`` order."""

    def is_robot_geom(self, geom_id: int) -> bool:
        """True if ``geom_id`` belongs to this robot."""
        return int(geom_id) in self.geom_id_set


@dataclass(frozen=True)
class RobotInMujoco:
    """Names of what :func:`add_robot` put into the spec (all carry the prefix)."""

    robot_name: str
    prefix: str
    joint_names: tuple[str, ...]
    """MuJoCo joint names in Pinocchio ``q`` order."""
    actuator_names: tuple[str, ...]
    """Motor actuators, same order as ``joint_names``."""
    geom_names: tuple[str, ...]
    tcp_site: str
    point_sites: dict[str, str]
    """Collision point name -> site name, in ``robot.collision_points`` order."""
    body_names: dict[str, str] = field(default_factory=dict)
    """URDF link name -> MuJoCo body name."""
    root_body: str = ""

    def bind(self, model: mujoco.MjModel) -> RobotIndices:
        """Look up the addresses of this robot in a compiled model."""

        def oid(kind: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(model, kind, name)
            if i < 0:
                raise KeyError(f"{name!r} not found in the compiled MuJoCo model")
            return i

        joint_ids = np.array([oid(mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names], dtype=int)
        geom_ids = np.array([oid(mujoco.mjtObj.mjOBJ_GEOM, n) for n in self.geom_names], dtype=int)
        return RobotIndices(
            qpos_adr=model.jnt_qposadr[joint_ids].copy(),
            dof_adr=model.jnt_dofadr[joint_ids].copy(),
            joint_ids=joint_ids,
            actuator_ids=np.array([oid(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in self.actuator_names], dtype=int),
            geom_ids=geom_ids,
            geom_id_set=frozenset(int(g) for g in geom_ids),
            tcp_site_id=oid(mujoco.mjtObj.mjOBJ_SITE, self.tcp_site),
            point_site_ids=np.array([oid(mujoco.mjtObj.mjOBJ_SITE, n) for n in self.point_sites.values()], dtype=int),
        )


# --------------------------------------------------------------------------------------------
# URDF parsing (the subset robot descriptions use)
# --------------------------------------------------------------------------------------------


def _floats(text: str | None, default: tuple[float, ...]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    return np.array([float(v) for v in text.split()], dtype=float)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _axis_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis, dtype=float)])


def _rpy_quat(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: ``R = Rz(y) Ry(p) Rx(r)``."""
    r, p, y = rpy
    ex, ey, ez = np.eye(3)
    return _quat_mul(_axis_quat(ez, y), _quat_mul(_axis_quat(ey, p), _axis_quat(ex, r)))


def _quat_mat(q: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float))
    return mat.reshape(3, 3)


@dataclass(frozen=True)
class _Origin:
    pos: np.ndarray
    quat: np.ndarray

    @staticmethod
    def parse(element: ET.Element | None) -> _Origin:
        if element is None:
            return _Origin(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        xyz = _floats(element.get("xyz"), (0.0, 0.0, 0.0))
        rpy = _floats(element.get("rpy"), (0.0, 0.0, 0.0))
        return _Origin(xyz, _rpy_quat(rpy))


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: _Origin
    axis: np.ndarray


def _parse_urdf(path: Path) -> tuple[dict[str, ET.Element], list[_Joint]]:
    root = ET.parse(path).getroot()
    links = {link.get("name", ""): link for link in root.findall("link")}
    joints = []
    for j in root.findall("joint"):
        axis = _floats(j.find("axis").get("xyz") if j.find("axis") is not None else None, (1.0, 0.0, 0.0))
        norm = np.linalg.norm(axis)
        joints.append(
            _Joint(
                name=j.get("name", ""),
                type=j.get("type", ""),
                parent=j.find("parent").get("link", ""),
                child=j.find("child").get("link", ""),
                origin=_Origin.parse(j.find("origin")),
                axis=axis / norm if norm > 0 else axis,
            )
        )
    return links, joints


# --------------------------------------------------------------------------------------------
# Builder
# --------------------------------------------------------------------------------------------


def _set_inertial(body: mujoco.MjsBody, link: ET.Element) -> None:
    body.explicitinertial = True
    inertial = link.find("inertial")
    mass_el = inertial.find("mass") if inertial is not None else None
    mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
    if inertial is None or mass <= 0.0:
        body.mass = 0.0
        body.inertia = [0.0, 0.0, 0.0]
        return
    origin = _Origin.parse(inertial.find("origin"))
    el = inertial.find("inertia")
    g = {k: float(el.get(k, "0")) if el is not None else 0.0 for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    tensor = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
    rot = _quat_mat(origin.quat)
    tensor = rot @ tensor @ rot.T  # inertia about the centre of mass, in body axes
    body.mass = mass
    body.ipos = origin.pos
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.fullinertia = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]


def _add_collision_geoms(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, link: ET.Element, urdf_dir: Path, prefix: str
) -> list[str]:
    names = []
    link_name = link.get("name", "")
    for i, col in enumerate(link.findall("collision")):
        geometry = col.find("geometry")
        shape = next(iter(geometry), None) if geometry is not None else None
        if shape is None:
            continue
        origin = _Origin.parse(col.find("origin"))
        name = f"{prefix}{link_name}_collision{i}"
        geom = body.add_geom(name=name, pos=origin.pos, quat=origin.quat)
        if shape.tag == "box":
            geom.type = mujoco.mjtGeom.mjGEOM_BOX
            geom.size = 0.5 * _floats(shape.get("size"), (0.0, 0.0, 0.0))
        elif shape.tag in ("cylinder", "capsule"):
            geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER if shape.tag == "cylinder" else mujoco.mjtGeom.mjGEOM_CAPSULE
            geom.size = [float(shape.get("radius", "0")), 0.5 * float(shape.get("length", "0")), 0.0]
        elif shape.tag == "sphere":
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = [float(shape.get("radius", "0")), 0.0, 0.0]
        elif shape.tag == "mesh":
            path = resolve_uri(shape.get("filename", ""), urdf_dir)
            if path.suffix.lower() not in _MESH_SUFFIXES:
                raise ValueError(f"{link_name}: collision mesh {path.name} is not STL/OBJ/MSH; MuJoCo cannot load it")
            mesh = spec.add_mesh(name=f"{prefix}{link_name}_mesh{i}", file=str(path))
            mesh.scale = _floats(shape.get("scale"), (1.0, 1.0, 1.0))
            geom.type = mujoco.mjtGeom.mjGEOM_MESH
            geom.meshname = mesh.name
        else:
            raise ValueError(f"{link_name}: unsupported URDF collision geometry <{shape.tag}>")
        geom.contype = ROBOT_CONTYPE
        geom.conaffinity = ROBOT_CONAFFINITY
        geom.rgba = [0.75, 0.75, 0.8, 1.0]
        names.append(name)
    return names


def add_robot(spec: mujoco.MjSpec, robot: Robot, *, prefix: str = "") -> RobotInMujoco:
    """Add ``robot`` (its URDF, locked joints welded, at its base pose) to ``spec``'s world body.

    Returns the names of the joints (in Pinocchio ``q`` order), actuators, collision geoms and sites.
    """
    urdf_path = Path(robot.urdf_path)
    links, joints = _parse_urdf(urdf_path)
    children: dict[str, list[_Joint]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    child_links = {j.child for j in joints}
    roots = [name for name in links if name not in child_links]
    if len(roots) != 1:
        raise ValueError(f"{urdf_path.name}: expected one root link, found {roots}")
    q_index = {name: i for i, name in enumerate(robot.joint_names)}
    limits = {n: (float(robot.lower[i]), float(robot.upper[i])) for n, i in q_index.items()}
    angle = 180.0 / np.pi if spec.compiler.degree else 1.0  # the spec's unit of hinge ranges

    # Order siblings like Pinocchio's depth-first numbering so that MuJoCo's qpos order matches q.
    def first_q(link: str) -> float:
        best = float("inf")
        for j in children.get(link, []):
            best = min(best, q_index.get(j.name, float("inf")), first_q(j.child))
        return best

    x, y, theta = robot.base_pose
    root = roots[0]
    root_body = spec.worldbody.add_body(
        name=prefix + root, pos=[x, y, 0.0], quat=_axis_quat(np.array([0.0, 0.0, 1.0]), theta)
    )
    bodies = {root: root_body}
    joint_child = {j.name: j.child for j in joints}
    geom_names = _add_collision_geoms(spec, root_body, links[root], urdf_path.parent, prefix)
    _set_inertial(root_body, links[root])
    mj_joints: dict[str, str] = {}

    stack = [root]
    while stack:
        parent = stack.pop()
        siblings = sorted(
            children.get(parent, []), key=lambda jj: min(q_index.get(jj.name, float("inf")), first_q(jj.child))
        )
        for j in siblings:
            pos, quat = j.origin.pos, j.origin.quat
            locked = j.name in robot.locked_joints
            if j.type in ("revolute", "continuous", "prismatic") and locked:
                value = robot.locked_joints[j.name]
                if j.type == "prismatic":
                    pos = pos + _quat_mat(quat) @ (value * j.axis)
                else:
                    quat = _quat_mul(quat, _axis_quat(j.axis, value))
            elif j.type not in ("revolute", "continuous", "prismatic", "fixed"):
                raise ValueError(f"{urdf_path.name}: joint {j.name!r} of type {j.type!r} is not supported")
            body = bodies[parent].add_body(name=prefix + j.child, pos=pos, quat=quat)
            bodies[j.child] = body
            _set_inertial(body, links[j.child])
            if j.type != "fixed" and not locked:
                if j.name not in q_index:
                    raise ValueError(f"joint {j.name!r} is movable in the URDF but not in the Pinocchio model")
                hinge = j.type != "prismatic"
                body.add_joint(
                    name=prefix + j.name,
                    type=mujoco.mjtJoint.mjJNT_HINGE if hinge else mujoco.mjtJoint.mjJNT_SLIDE,
                    axis=j.axis,
                    pos=[0.0, 0.0, 0.0],
                    damping=0.0,
                    armature=0.0,
                    frictionloss=0.0,
                    limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                    range=[v * (angle if hinge else 1.0) for v in limits[j.name]],
                )
                mj_joints[j.name] = prefix + j.name
            geom_names += _add_collision_geoms(spec, body, links[j.child], urdf_path.parent, prefix)
        stack.extend(jj.child for jj in siblings)

    missing = [n for n in robot.joint_names if n not in mj_joints]
    if missing:
        raise ValueError(f"Pinocchio joints {missing} were not found in {urdf_path.name}")

    def body_of(frame: str) -> mujoco.MjsBody:
        if frame in bodies:
            return bodies[frame]
        if frame in joint_child:
            return bodies[joint_child[frame]]
        if frame == "universe":
            return spec.worldbody
        raise ValueError(f"frame {frame!r} is neither a link nor a joint of {urdf_path.name}")

    tcp_site = prefix + "tcp"
    body_of(robot.tcp.parent).add_site(
        name=tcp_site,
        pos=list(robot.tcp.offset),
        size=[0.01, 0.0, 0.0],
        group=_SITE_GROUP,
        rgba=[0.1, 0.8, 0.1, 1.0],
    )
    point_sites = {}
    for p in robot.collision_points:
        name = prefix + p.name
        body_of(p.parent).add_site(
            name=name,
            pos=list(p.offset),
            size=[p.radius, 0.0, 0.0],
            group=_SITE_GROUP,
            rgba=[0.9, 0.4, 0.1, 0.3],
        )
        point_sites[p.name] = name

    actuators = []
    for i, jname in enumerate(robot.joint_names):
        act = spec.add_actuator(name=mj_joints[jname], target=mj_joints[jname])
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        if robot.rated is None:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:  # the robot gets the clipped torque, as a real one does
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            tau = float(robot.rated.effort[i])
            act.ctrlrange = [-tau, tau]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuators.append(act.name)

    return RobotInMujoco(
        robot_name=robot.name,
        prefix=prefix,
        joint_names=tuple(mj_joints[n] for n in robot.joint_names),
        actuator_names=tuple(actuators),
        geom_names=tuple(geom_names),
        tcp_site=tcp_site,
        point_sites=point_sites,
        body_names={link: prefix + link for link in bodies},
        root_body=prefix + root,
    )
