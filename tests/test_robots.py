"""Robot descriptions: Pinocchio kinematics and MuJoCo models from one robot file (no mocks)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pydantic
import pytest
import yaml

from fabricctl.robots import Robot, UnknownFrameError, load_robot
from fabricctl.sim.robot_model import ROBOT_CONAFFINITY, ROBOT_CONTYPE, RobotInMujoco, add_robot

ROBOTS_DIR = Path(__file__).resolve().parents[1] / "behaviors" / "robots"
PANDA = ROBOTS_DIR / "panda.yaml"
PLANAR = ROBOTS_DIR / "planar_arm.yaml"
BASE_POSE = (0.35, -0.2, 0.6)


@pytest.fixture(scope="module")
def panda() -> Robot:
    return load_robot(PANDA, base_pose=BASE_POSE)


@pytest.fixture(scope="module")
def planar() -> Robot:
    return load_robot(PLANAR, base_pose=BASE_POSE)


@pytest.fixture(params=["panda", "planar"])
def robot(request: pytest.FixtureRequest) -> Robot:
    return request.getfixturevalue(request.param)


def _compile(robot: Robot, box: tuple[np.ndarray, np.ndarray] | None = None, prefix: str = ""):
    spec = mujoco.MjSpec()
    info = add_robot(spec, robot, prefix=prefix)
    if box is not None:
        pos, half = box
        spec.worldbody.add_geom(
            name="box", type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=half, contype=0, conaffinity=2
        )
    model = spec.compile()
    return info, model, mujoco.MjData(model)


def _random_q(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(robot.lower, robot.upper)


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


def test_load_offline(panda: Robot, planar: Robot) -> None:
    assert panda.nq == 7 and planar.nq == 3
    assert panda.model.nq == panda.model.nv == 7
    assert not any("finger" in name for name in panda.model.names)
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert planar.joint_names == ["joint1", "joint2", "joint3"]
    assert panda.urdf_path.is_absolute() and panda.urdf_path.is_file()
    assert planar.urdf_path.is_file() and planar.planar and not panda.planar
    for robot in (panda, planar):
        names = robot.frame_names
        assert "tcp" in names and all(p.name in names for p in robot.collision_points)
    assert 12 <= len(panda.collision_points) <= 24
    assert len(planar.collision_points) == 9
    np.testing.assert_allclose(panda.default_configuration, [0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    np.testing.assert_allclose(planar.default_configuration, [np.pi / 2, -np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(planar.upper, np.pi)


def test_tcp_and_base_pose(panda: Robot, planar: Robot) -> None:
    kin = panda.kinematics()
    kin.update(panda.default_configuration, np.zeros(7))
    np.testing.assert_allclose(kin.position("tcp"), kin.position("panda_hand_tcp"), atol=1e-12)
    np.testing.assert_allclose(kin.position("panda_link0"), [BASE_POSE[0], BASE_POSE[1], 0.0], atol=1e-12)
    # Planar arm at q = 0: straight along the base x axis, tip at 0.5 + 0.4 + 0.3 = 1.2 m.
    kin = planar.kinematics()
    kin.update(np.zeros(3), np.zeros(3))
    x, y, th = BASE_POSE
    np.testing.assert_allclose(kin.position("tcp"), [x + 1.2 * np.cos(th), y + 1.2 * np.sin(th), 0], atol=1e-12)


def test_urdf_path_relative_to_robot_file(tmp_path: Path) -> None:
    urdf = Path(__file__).resolve().parents[1] / "fabricctl/robots/data/planar_arm.urdf"
    (tmp_path / "urdf").mkdir()
    (tmp_path / "urdf" / "arm.urdf").write_text(urdf.read_text())
    data = yaml.safe_load(PLANAR.read_text())
    data["urdf"] = "urdf/arm.urdf"
    (tmp_path / "arm.yaml").write_text(yaml.safe_dump(data))
    robot = load_robot(tmp_path / "arm.yaml")
    assert robot.urdf_path == (tmp_path / "urdf" / "arm.urdf").resolve() and robot.nq == 3


def test_joint_limit_overrides() -> None:
    data = yaml.safe_load(PLANAR.read_text())
    data["urdf"] = str(Path(__file__).resolve().parents[1] / "fabricctl/robots/data/planar_arm.urdf")
    lim = np.pi / 2 + 0.01
    data["joint_limits"] = {"lower": [-lim] * 3, "upper": [lim] * 3}
    robot = load_robot(data)
    np.testing.assert_allclose(robot.upper, lim)
    np.testing.assert_allclose(robot.model.lowerPositionLimit, -lim)
    robot = load_robot(data, joint_limits={"lower": [-1, -2, -3], "upper": [1, 2, 3]})
    np.testing.assert_allclose(robot.upper, [1, 2, 3])
    robot = load_robot(data, joint_limits=(np.array([-1.0, -1, -1]), np.array([0.5, 0.5, 0.5])))
    np.testing.assert_allclose(robot.upper, 0.5)
    with pytest.raises(ValueError, match="nq=3"):
        load_robot(data, joint_limits={"lower": [-1], "upper": [1]})
    with pytest.raises(pydantic.ValidationError):
        load_robot(data, joint_limits={"lower": [1, 0, 0], "upper": [0, 1, 1]})


def test_bad_robot_files() -> None:
    good = yaml.safe_load(PANDA.read_text())
    with pytest.raises(pydantic.ValidationError):
        load_robot({**good, "colision_points": []})
    with pytest.raises(pydantic.ValidationError):
        load_robot({**good, "collision_points": [{"name": "a", "parent": "panda_link1", "radius": -1}]})
    with pytest.raises(pydantic.ValidationError):
        load_robot({**good, "tcp": {"parent": "panda_hand", "offset": [0, 0]}})
    with pytest.raises(ValueError, match="did you mean 'panda_hand'"):
        load_robot({**good, "tcp": {"parent": "panda_hnd"}})
    with pytest.raises(ValueError, match="did you mean 'panda_finger_joint1'"):
        load_robot({**good, "locked_joints": {"panda_fingr_joint1": 0.04, "panda_finger_joint2": 0.04}})
    with pytest.raises(ValueError, match="nq=7"):
        load_robot({**good, "default_configuration": [0.0] * 6})
    with pytest.raises(FileNotFoundError):
        load_robot({**good, "urdf": "package://example-robot-data/nothing/here.urdf"})
    kin = load_robot(good).kinematics()
    with pytest.raises(KeyError, match="did you mean 'tcp'"):
        kin.frame_id("tpc")
    with pytest.raises(UnknownFrameError):
        kin.point("nope")


# --------------------------------------------------------------------------------------------
# Pinocchio vs MuJoCo
# --------------------------------------------------------------------------------------------


def test_pinocchio_and_mujoco_agree(robot: Robot) -> None:
    info, model, data = _compile(robot)
    idx = info.bind(model)
    kin = robot.kinematics()
    pdata = robot.model.createData()
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = _random_q(robot, rng)
        qd = rng.normal(size=robot.nq)
        data.qpos[idx.qpos_adr] = q
        data.qvel[idx.dof_adr] = qd
        mujoco.mj_forward(model, data)
        kin.update(q, qd)
        np.testing.assert_allclose(data.site_xpos[idx.tcp_site_id], kin.position("tcp"), rtol=0, atol=1e-9)
        for point, sid in zip(robot.collision_points, idx.point_site_ids, strict=True):
            np.testing.assert_allclose(data.site_xpos[sid], kin.position(point.name), rtol=0, atol=1e-9)
        # Same inertias: M(q) and bias forces (Coriolis + gravity) agree.
        mass = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass)
        mass_pin = pin.crba(robot.model, pdata, q)
        mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
        np.testing.assert_allclose(mass[np.ix_(idx.dof_adr, idx.dof_adr)], mass_pin, rtol=0, atol=1e-9)
        bias = pin.rnea(robot.model, pdata, q, qd, np.zeros(robot.nq))
        np.testing.assert_allclose(data.qfrc_bias[idx.dof_adr], bias, rtol=0, atol=1e-9)


def test_mujoco_model_structure(panda: Robot, planar: Robot) -> None:
    for robot, n in ((panda, 7), (planar, 3)):
        info, model, _ = _compile(robot)
        assert isinstance(info, RobotInMujoco)
        assert model.nu == n and model.nq == n and model.njnt == n
        assert info.actuator_names == info.joint_names == tuple(robot.joint_names)
        assert np.all(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
        assert np.all(model.dof_damping == 0) and np.all(model.dof_armature == 0)
        assert np.all(model.actuator_gear[:, 0] == 1) and np.all(model.actuator_ctrllimited == 1)
        np.testing.assert_array_equal(model.actuator_ctrlrange[:, 1], robot.rated.effort)  # the rated torques
        np.testing.assert_allclose(model.jnt_range, np.stack([robot.lower, robot.upper], axis=1))  # in radians
        assert np.all(model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
        assert np.all(model.actuator_gainprm[:, 0] == 1) and np.all(model.actuator_biastype == 0)
        assert model.opt.gravity[2] < 0
        idx = info.bind(model)
        np.testing.assert_array_equal(idx.qpos_adr, np.arange(n))
        assert len(idx.geom_ids) == model.ngeom > 0
        assert np.all(model.geom_contype == ROBOT_CONTYPE) and np.all(model.geom_conaffinity == ROBOT_CONAFFINITY)
        assert info.tcp_site == "tcp"
    # Two robots side by side, told apart by their prefixes.
    spec = mujoco.MjSpec()
    a, b = add_robot(spec, planar, prefix="a/"), add_robot(spec, planar, prefix="b/")
    model = spec.compile()
    assert model.nu == 6 and a.tcp_site == "a/tcp"
    assert not set(a.bind(model).qpos_adr) & set(b.bind(model).qpos_adr)


def test_mujoco_robot_scene_contact(panda: Robot) -> None:
    q = panda.default_configuration
    info, model, data = _compile(panda)
    data.qpos[info.bind(model).qpos_adr] = q
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    link4 = [i for i, n in enumerate(info.geom_names) if n.startswith("panda_link4")]
    centre = data.geom_xpos[info.bind(model).geom_ids[link4[0]]].copy()

    info, model, data = _compile(panda, box=(centre, np.array([0.05, 0.05, 0.05])))
    idx = info.bind(model)
    data.qpos[idx.qpos_adr] = q
    mujoco.mj_forward(model, data)
    assert data.ncon > 0
    box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "box")
    pairs = {tuple(sorted((int(c.geom1), int(c.geom2)))) for c in data.contact[: data.ncon]}
    assert all(box in p for p in pairs)
    hit = {g for p in pairs for g in p if g != box}
    assert hit <= idx.geom_id_set
    assert any(model.body(model.geom_bodyid[g]).name == "panda_link4" for g in hit)


# --------------------------------------------------------------------------------------------
# Jacobians and curvature terms
# --------------------------------------------------------------------------------------------


def test_jacobian_and_curvature_match_finite_differences(robot: Robot) -> None:
    kin = robot.kinematics()
    rng = np.random.default_rng(3)
    frames = ["tcp", robot.collision_points[0].name, robot.collision_points[-1].name]

    def jq(q: np.ndarray, qd: np.ndarray, frame: str) -> np.ndarray:
        kin.update(q, qd)
        return kin.point(frame)[1] @ qd

    for _ in range(3):
        q = _random_q(robot, rng)
        qd = rng.normal(size=robot.nq)
        for frame in frames:
            kin.update(q, qd)
            _, J, Jdqd = kin.point(frame)
            h = 1e-6
            J_fd = np.zeros_like(J)
            for i in range(robot.nq):
                e = np.zeros(robot.nq)
                e[i] = h
                kin.update(q + e, qd)
                p_plus = kin.position(frame)
                kin.update(q - e, qd)
                J_fd[:, i] = (p_plus - kin.position(frame)) / (2 * h)
            np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6)
            h = 1e-5
            Jdqd_fd = (jq(q + h * qd, qd, frame) - jq(q - h * qd, qd, frame)) / (2 * h)
            np.testing.assert_allclose(Jdqd, Jdqd_fd, rtol=0, atol=1e-5)


# --------------------------------------------------------------------------------------------
# Collision spheres cover the collision geometry
# --------------------------------------------------------------------------------------------


def test_panda_spheres_cover_collision_geometry(panda: Robot) -> None:
    """Every vertex of each link's collision geometry lies within radius + 0.02 m of a sphere of
    that link (vertices in body frame: mesh vertices or box corners, from the compiled MuJoCo model)."""
    info, model, _ = _compile(panda)
    idx = info.bind(model)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    covered_links = set()
    for gid in idx.geom_ids:
        body = model.body(model.geom_bodyid[gid]).name
        spheres = [p for p in panda.collision_points if p.parent == body]
        assert spheres, f"no collision sphere on {body}"
        if model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_MESH:
            mid = model.geom_dataid[gid]
            start, count = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
            local = model.mesh_vert[start : start + count].astype(float)
        else:
            assert model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX
            local = corners * model.geom_size[gid]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[gid])
        verts = local @ rot.reshape(3, 3).T + model.geom_pos[gid]
        centres = np.array([p.offset for p in spheres])
        radii = np.array([p.radius for p in spheres])
        excess = (np.linalg.norm(verts[:, None] - centres[None], axis=2) - radii).min(axis=1)
        assert excess.max() <= 0.02, f"{body}: a vertex is {excess.max():.3f} m outside its spheres"
        covered_links.add(body)
    expected = {f"panda_link{i}" for i in range(0, 8)} | {"panda_hand", "panda_leftfinger", "panda_rightfinger"}
    assert covered_links == expected
