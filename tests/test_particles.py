"""The particle experiments of App. A through the real pipeline (YAML → tree → MuJoCo) and the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.metrics import arc_length_integral
from fabricctl.experiments.runs import speed_profile
from fabricctl.experiments.scene_runtime import SceneRuntime

ROOT = Path(__file__).resolve().parents[1]
BEHAVIORS = ROOT / "behaviors/particles"


@pytest.fixture(scope="module")
def runtime():
    cfg, _ = load_scene(ROOT / "scenes/particles.yaml")
    return SceneRuntime.build(cfg, ROOT / "scenes")


def run(runtime, name, pid, sets=()):
    b = load_behavior(BEHAVIORS / f"{name}.yaml", list(sets))
    return runtime.run_problem(b.config, runtime.problem(pid))


@pytest.mark.parametrize("metric", ["gated", "plain"])
@pytest.mark.parametrize("v_d", [2, 4])
def test_geometric_fabric_reaches_target_at_rest_without_entering_the_circle(runtime, metric, v_d):
    for pid in ("p00", "p06"):  # an outer particle and one starting right behind the obstacle
        r = run(runtime, f"geometric_{metric}_vd{v_d}", pid)
        assert r.success, r.reason
        assert r.final_error < 0.05
        assert r.min_clearance > 0.0
        assert np.linalg.norm(r.trajectory["qd"][-1]) < 0.05


def test_particle_clearance_is_mujocos_sphere_to_cylinder_distance_on_every_step(runtime):
    """The point scene uses the robot scenes' clearance: MuJoCo's distance between the particle's sphere geom
    (radius ρ) and the circle's cylinder geom, ``‖p − c‖ − r − ρ`` at the particle's height, minimal over every
    1 ms state."""
    r = run(runtime, "geometric_gated_vd2", "p06")
    (center, radius), rho = runtime.circles[0], runtime.config.system.radius
    gap = np.linalg.norm(r.trajectory["point"] - center, axis=1) - radius - rho
    assert r.min_clearance == pytest.approx(gap.min(), abs=1e-9)
    assert r.min_clearance_t == pytest.approx(r.trajectory["t"][np.argmin(gap)], abs=1e-9)


@pytest.mark.parametrize("metric", ["gated", "plain"])
def test_geometric_paths_are_more_consistent_across_speeds_than_lagrangian(runtime, metric):
    """Across v_d = 2 and 4, for both barrier metrics (the scene is mirror-symmetric: p_k ≡ p_(13−k), so the
    seven even particles are all distinct problems)."""

    def spread(form):
        return np.mean([
            arc_length_integral(run(runtime, f"{form}_{metric}_vd2", pid).trajectory["q"],
                                run(runtime, f"{form}_{metric}_vd4", pid).trajectory["q"])
            for pid in ("p00", "p02", "p04", "p06", "p08", "p10", "p12")
        ])

    geometric, lagrangian = spread("geometric"), spread("lagrangian")
    assert geometric < 0.6 * lagrangian


def test_speed_control_holds_desired_speed_better_than_basic_damping(runtime):
    r = run(runtime, "speed_vd2_5", "p02")
    t, v = speed_profile(r)
    reached = t[np.argmax(v >= 0.9 * 2.5)]
    assert reached < 1.5
    brake = 1.0 + 1.1 / 5.0  # where the damping switch s_β (r = 1, α_β = 5) reaches 0.1
    d = np.linalg.norm(r.trajectory["point"] - r.trajectory["point"][-1], axis=1)
    cruise = (t > reached) & (d > brake)
    assert np.all(np.abs(v[cruise] - 2.5) < 0.25)
    r2 = run(runtime, "damping_beta4", "p02")
    t2, v2 = speed_profile(r2)
    d2 = np.linalg.norm(r2.trajectory["point"] - r2.trajectory["point"][-1], axis=1)
    assert np.std(v2[(t2 > 1.0) & (d2 > brake)]) > 3 * np.std(v[cruise])


def test_cli_run_prints_one_json_document():
    out = subprocess.run(
        [sys.executable, "-m", "fabricctl", "run", str(ROOT / "scenes/particles.yaml"), "--json", "-p", "p00"],
        capture_output=True, text=True, timeout=300, check=True,
    )
    doc = json.loads(out.stdout)
    assert set(doc) >= {"scene", "behavior", "problems", "success_rate", "n"}
    assert doc["n"] == 1 and doc["success_rate"] == 1.0
    assert set(doc["problems"][0]) >= {"id", "success", "reason", "final_error", "duration_s", "path_length"}
