"""The Franka cubby scene: cubby geometry and maps, layer 2/3 term properties, and a real run in MuJoCo."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fabricctl.compile import compile_fabric
from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric import kernels
from fabricctl.fabric.execution import resolve
from fabricctl.maps.boxes import SpheresToBoxes
from fabricctl.terms.cubby import ColumnMetric, ExtractionMetric
from fabricctl.terms.shapes import RadialBasis
from tests.helpers import check_map, fd_jacobian

ROOT = Path(__file__).resolve().parents[1]
RNG = np.random.default_rng(3)


@pytest.fixture(scope="module")
def runtime():
    cfg, _ = load_scene(ROOT / "scenes/franka_cubbies.yaml")
    return SceneRuntime.build(cfg, ROOT / "scenes")


def test_scene_has_ten_named_reachable_cubbies(runtime):
    assert len(runtime.cubbies) == 10
    assert {"front_top_left", "front_bottom_middle", "left_low", "right_high"} <= set(runtime.cubbies)
    for name, c in runtime.cubbies.items():
        q = runtime.start_configuration(name)
        kin = runtime.system.kinematics
        kin.update(q, np.zeros(7))
        assert np.linalg.norm(kin.position("tcp") - c.target) < 1e-3
        runtime.sim.reset(q)
        assert runtime.sim.contact_now() is None


def test_walls_enclose_each_cubby(runtime):
    """The cubby centre is 0.15 m behind its front plane, the target on the centre line, both clear of walls."""
    for c in runtime.cubbies.values():
        assert c.front_distance(c.center)[0] == pytest.approx(-0.15)
        assert c.axis_distance(c.target)[0] == pytest.approx(0.0, abs=1e-12)
        for b in runtime.boxes:
            u = b.rotation().T @ (c.center - b.center)
            assert np.any(np.abs(u) > 0.5 * b.size), f"{c.name} centre inside wall {b.name}"


def test_spheres_to_boxes_distances_and_derivatives(runtime):
    robot = runtime.system.robot
    kin = robot.kinematics()
    boxes = runtime.boxes
    m = SpheresToBoxes(
        kin,
        [p.name for p in robot.collision_points],
        np.array([p.radius for p in robot.collision_points]),
        np.array([b.center for b in boxes]),
        np.array([b.rotation() for b in boxes]),
        np.array([0.5 * b.size for b in boxes]),
    )

    class Prepared:
        dim = m.dim

        def __call__(self, q, qd):
            kin.update(q, qd)
            return m(q, qd)

    for name in ("front_top_left", "left_low"):
        q = runtime.start_configuration(name) + RNG.normal(scale=0.05, size=7)
        check_map(Prepared(), q, RNG.normal(size=7), tol_j=1e-5, tol_c=1e-4)
    # distances agree with coal's box–sphere distance
    import coal

    q = runtime.start_configuration("front_top_middle")
    y, _, _ = Prepared()(q, np.zeros(7))
    k, b = divmod(int(np.argmin(y)), len(boxes))
    kin.update(q, np.zeros(7))
    p = kin.position(robot.collision_points[k].name)
    box = boxes[b]
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    tf_box = coal.Transform3s(box.rotation(), box.center)
    tf_sph = coal.Transform3s(np.eye(3), p)
    d = coal.distance(coal.Box(*box.size), tf_box, coal.Sphere(robot.collision_points[k].radius), tf_sph, req, res)
    assert y[k * len(boxes) + b] == pytest.approx(d, abs=1e-9)


def test_cubby_metric_gradients_match_finite_differences(runtime):
    here, target = runtime.cubbies["front_top_left"], runtime.cubbies["right_low"]
    shapes = [
        ExtractionMetric(here, target, 2.0, 0.1, 20.0, 0.15, 0.1),
        ColumnMetric(target, 20.0, 0.1, 2.0, 0.1, 0.1, origin=np.zeros(3)),
        ColumnMetric(target, 20.0, 0.1, base=RadialBasis(2.0, 0.2, 2.0), origin=target.waypoint(0.15)),
    ]
    for shape in shapes:
        for x in (here.center + [0.05, 0.02, -0.03], target.center + [0.1, 0.05, 0.02], target.front + [0.02, 0.3, 0]):
            g, dg = shape(x)
            np.testing.assert_allclose(dg, fd_jacobian(lambda z, s=shape: np.atleast_1d(s(z)[0]), x)[0], atol=1e-5)


def test_cubby_switch_ramps_are_c1_and_compiled_alike(runtime):
    """With a switch band ``b`` Eq. 13's steps are C¹ ramps: inside them (``0 < S < 1``) the gradient is the finite
    difference of the metric and the compiled kernel gives the same value and gradient; the metric falls to zero at
    the old step continuously (``O(ε²)`` at ``ε`` inside it) and equals the stepped one ``b`` inside."""
    here, target = runtime.cubbies["front_top_middle"], runtime.cubbies["right_low"]
    band = 0.02
    shapes = {
        "extraction": (ExtractionMetric(here, target, 20.0, 0.0, 20.0, 0.15, 0.1, band=band), here),
        "column": (ColumnMetric(target, 20.0, 0.1, 2.0, 0.0, 0.1, origin=target.center, band=band), target),
    }
    rng = np.random.default_rng(4)
    for name, (shape, cubby) in shapes.items():
        stepped = replace(shape, band=0.0)
        code = shape.compiled()
        pr = np.zeros(kernels.ISO_WIDTH)
        pr[: len(code.params)] = code.params
        origin = np.zeros(3) if shape.__class__ is ExtractionMetric else shape.origin
        ramped = 0
        for _ in range(400):
            # points just inside the front range and, for the extraction, near its column's edge
            y1 = 0.1 - rng.uniform(0.0, 1.5 * band)
            lateral = rng.normal(size=3)
            lateral -= (lateral @ cubby.normal) * cubby.normal
            lateral /= np.linalg.norm(lateral)
            yc = (0.75 * here.size - rng.uniform(0.0, 1.5 * band)) if name == "extraction" else rng.uniform(0, 0.1)
            x = cubby.front + y1 * cubby.normal + yc * lateral - origin  # the shape's own coordinates
            g, dg = shape(x)
            dk = np.zeros(3)
            gk, on = kernels._metric(code.kind, pr, x, dk)
            assert gk == pytest.approx(g, rel=1e-12, abs=1e-12) and (on or g == 0.0)
            np.testing.assert_allclose(dk, dg, rtol=1e-10, atol=1e-10)
            g0 = stepped(x)[0]
            if 1e-6 < g < g0 - 1e-6:  # inside a ramp
                ramped += 1
                fd = fd_jacobian(lambda z, s=shape: np.atleast_1d(s(z)[0]), x)[0]
                np.testing.assert_allclose(dg, fd, atol=1e-5 * max(1.0, float(np.abs(dg).max())))
            assert g <= g0 + 1e-12
        assert ramped > 100, name
        for eps in (1e-3, 1e-4):  # continuous at the old step: S = 3(ε/b)² − 2(ε/b)³
            x = cubby.front + (0.1 - eps) * cubby.normal - origin
            full = stepped(x)[0]
            assert shape(x)[0] == pytest.approx(full * (3 * (eps / band) ** 2 - 2 * (eps / band) ** 3), rel=1e-9)
        x = cubby.front + (0.1 - band) * cubby.normal - origin
        assert shape(x)[0] == pytest.approx(stepped(x)[0], rel=1e-12)


def test_layer2_and_3_geometry_is_hd2(runtime):
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml")
    p = runtime.cubby_problem("front_top_left", "right_low")
    f = compile_fabric(
        b.config,
        runtime.system,
        np.array(p.target),
        [],
        None,
        runtime.boxes,
        list(runtime.cubbies.values()),
        runtime.cubbies["right_low"],
    )
    q = np.array(p.start)
    for _ in range(5):
        qd = RNG.normal(size=7)
        a = resolve(f.tree.evaluate(q, qd), qd).pi0
        b2 = resolve(f.tree.evaluate(q, 2.5 * qd), 2.5 * qd).pi0
        np.testing.assert_allclose(b2, 6.25 * a, rtol=1e-7, atol=1e-8)


def test_default_problem_succeeds_with_all_layers(runtime):
    b = load_behavior(ROOT / "behaviors/franka/cubbies.yaml")
    (problem,) = runtime.problems()
    r = runtime.run_problem(b.config, problem)
    assert r.success, r.reason
    assert r.final_error < 0.02
    assert 0.0 < r.min_clearance < 0.1  # MuJoCo distance of the real geometry to the walls, measured up to 0.1 m
