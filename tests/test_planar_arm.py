"""Planar 3-dof arm of the paper's Sec. VIII (Fig. 3): real Pinocchio kinematics and MuJoCo runs, no mocks.

- the frame maps' ``J`` and ``J̇q̇`` (tool frame, collision points, and collision point → circle distance)
  equal finite differences;
- Pinocchio and the scene's MuJoCo model agree on link, tool and collision-point positions;
- on problem 1 (target near the obstacle) the geometric fabric reaches the target while the Lagrangian fabric,
  with the same terms and constants, stalls short of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pytest

from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric.tree import TaskMap
from fabricctl.maps.basic import SphereDistance
from fabricctl.maps.frame import FramePoint
from fabricctl.report.arm_figure import arm_figure, arm_points
from tests.helpers import check_map

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "planar_arm.yaml"
GEOMETRIC = ROOT / "behaviors" / "planar_arm" / "geometric.yaml"
LAGRANGIAN = ROOT / "behaviors" / "planar_arm" / "lagrangian.yaml"
RNG = np.random.default_rng(3)


@pytest.fixture(scope="module")
def runtime() -> SceneRuntime:
    cfg, _ = load_scene(SCENE)
    return SceneRuntime.build(cfg, SCENE.parent)


@dataclass
class PreparedFrame(TaskMap):
    """A ``FramePoint`` that runs the kinematics pass itself (the tree's ``prepare`` step), so that
    finite differences can evaluate it at shifted configurations."""

    kinematics: object
    frame: str
    dim: int = 3

    def __call__(self, q, qd):
        self.kinematics.update(q, qd)
        return FramePoint(self.kinematics, self.frame)(q, qd)


@dataclass
class Composed(TaskMap):
    """``x = ψ(φ(q))``: ``J = J_ψ J_φ``, ``J̇q̇ = J_ψ J̇_φ q̇ + J̇_ψ ẏ`` (chain rule, as the tree pulls back)."""

    inner: TaskMap
    outer: TaskMap

    @property
    def dim(self) -> int:
        return self.outer.dim

    def __call__(self, q, qd):
        y, Jy, cy = self.inner(q, qd)
        x, Jx, cx = self.outer(y, Jy @ qd)
        return x, Jx @ Jy, Jx @ cy + cx


def test_lagrangian_differs_from_geometric_by_fabric_kind_only():
    g = load_behavior(GEOMETRIC).config.model_dump()
    lag = load_behavior(LAGRANGIAN).config.model_dump()
    assert g["fabric"] == "geometric" and lag["fabric"] == "lagrangian"
    assert {k for k in g if g[k] != lag[k]} == {"fabric", "name"}


def test_scene_problems(runtime):
    """Sec. VIII: limits ±π with the obstacle on problems 1-2, ±(π/2 + 0.01) without it on problem 3."""
    p1, p2, p3 = runtime.config.problems
    np.testing.assert_allclose(runtime.settings.upper, np.pi)
    assert p1.obstacles == [0] and p2.obstacles == [0] and p3.obstacles == []
    assert p1.joint_limits is None and p2.joint_limits is None
    np.testing.assert_allclose(p3.joint_limits.upper, np.pi / 2 + 0.01)
    np.testing.assert_allclose(p3.joint_limits.lower, -(np.pi / 2 + 0.01))
    assert np.all(np.abs(p3.start) < np.pi / 2)


@pytest.mark.parametrize("frame", ["tcp", "link1_b", "link2_c", "link3_a", "link3_c"])
def test_frame_maps_match_finite_differences(runtime, frame):
    robot = runtime.system.robot
    kin = robot.kinematics()
    fmap = PreparedFrame(kin, frame)
    (center, radius) = runtime.circles[0]
    for _ in range(5):
        q = RNG.uniform(robot.lower, robot.upper)
        qd = RNG.normal(size=robot.nq)
        check_map(fmap, q, qd, tol_j=1e-7, tol_c=1e-5)
        kin.update(q, qd)
        if np.linalg.norm(kin.position(frame) - center) > 0.05:  # away from the circle's centre
            check_map(Composed(fmap, SphereDistance(center, radius)), q, qd, tol_j=1e-6, tol_c=1e-4)


def test_pinocchio_and_mujoco_agree_in_the_scene_model(runtime):
    robot, sim = runtime.system.robot, runtime.sim
    model, data = sim.model, sim.data
    kin = robot.kinematics()
    links = ["link1", "link2", "link3", "ee"]
    frames = ["tcp", *(c.name for c in robot.collision_points)]
    for _ in range(10):
        q = RNG.uniform(robot.lower, robot.upper)
        sim.reset(q)
        kin.update(q, np.zeros(robot.nq))
        xpos = [data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)] for link in links]
        for link, x in zip(links, xpos, strict=True):
            np.testing.assert_allclose(x, kin.position(link), atol=1e-12)
        for f in frames:
            site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f)
            np.testing.assert_allclose(data.site_xpos[site], kin.position(f), atol=1e-12)
        # the figure's chain (joint origins, then the tool frame) is the chain of link bodies in MuJoCo
        np.testing.assert_allclose(arm_points(robot, q), xpos, atol=1e-12)


def test_default_configuration_pose(runtime):
    """[π/2, −π/2, −π/2]: link 1 up, link 2 right, link 3 down; the tool at (0.4, 0.2)."""
    p = arm_points(runtime.system.robot, [np.pi / 2, -np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(p[:, :2], [[0, 0], [0, 0.5], [0.4, 0.5], [0.4, 0.2]], atol=1e-12)


@pytest.fixture(scope="module")
def problem1_runs(runtime):
    problem = runtime.problem("near_obstacle")
    return {
        kind: [runtime.run_problem(load_behavior(path).config, problem)]
        for kind, path in (("lagrangian", LAGRANGIAN), ("geometric", GEOMETRIC))
    }


def test_geometric_reaches_and_lagrangian_stalls_near_the_obstacle(runtime, problem1_runs):
    tol = runtime.settings.tolerance
    assert tol == 0.01
    (geo,), (lag,) = problem1_runs["geometric"], problem1_runs["lagrangian"]
    assert geo.success, geo.reason
    assert geo.reason == "reached" and geo.final_error < 0.1 * tol
    assert np.linalg.norm(geo.trajectory["qd"][-1]) < runtime.settings.rest_speed
    assert not lag.success
    assert lag.reason.startswith("timeout: stalled") and lag.final_error > 2 * tol, lag.reason
    # stalled means at rest: the Lagrangian fabric sits at the minimum of its summed potentials
    assert np.linalg.norm(lag.trajectory["qd"][-1]) < runtime.settings.rest_speed
    # the recorded MuJoCo tool positions are Pinocchio's tool frame at the recorded joint angles (the runner
    # records ``site_xpos`` of a step's forward pass, i.e. at the joint angles before that step's integration)
    robot = runtime.system.robot
    for r in (geo, lag):
        q, point = r.trajectory["q"], r.trajectory["point"]
        for k in (1, len(q) // 2, len(q) - 1):
            gap = min(np.linalg.norm(arm_points(robot, q[j])[-1] - point[k]) for j in (k - 1, k))
            assert gap < 1e-9


def test_arm_figure(runtime, problem1_runs, tmp_path):
    out = arm_figure(problem1_runs, runtime, tmp_path / "arm.png")
    assert out.is_file() and out.stat().st_size > 10_000
