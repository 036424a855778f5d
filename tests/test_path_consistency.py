"""DESIGN: an unforced geometry traces the same path at every speed. The particle's circle repulsion with no
objective, under basic damping with ``β = 10⁻⁶`` (``q̈ = π_f + (α_Le − β) q̇``: the energized geometry plus the
forcing channel), started at the same point in the same direction at speeds 1 and 2. In a geometric fabric the
term is a geometry (HD2) and nothing forces: the paths coincide. In a Lagrangian fabric the same term's potential
is a force, whose effect on the path depends on the speed: the paths differ."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabricctl.config.load import load_behavior, load_scene
from fabricctl.experiments.metrics import arc_length_integral
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.fabric.integrators import rk4

ROOT = Path(__file__).resolve().parents[1]
LAYER = ROOT / "behaviors/particles/obstacle_gated.yaml"
LENGTH = 5.0  # m of path, past the circle


@pytest.fixture(scope="module")
def runtime() -> SceneRuntime:
    cfg, _ = load_scene(ROOT / "scenes/particles.yaml")
    return SceneRuntime.build(cfg, ROOT / "scenes")


def unforced_path(runtime: SceneRuntime, tmp: Path, fabric: str, speed: float) -> np.ndarray:
    """The circle term alone from ``(3, 0.4)`` heading ``−x`` at ``speed``, for ``LENGTH`` metres; the time step
    is ``2 mm / speed`` so every speed takes the same steps in space."""
    path = tmp / f"{fabric}.yaml"
    path.write_text(
        f"fabric: {fabric}\nlayers: ['{LAYER}']\n"
        "objective: {name: goal, type: attraction, params: {k: 1.0e-9}}\n"
        "execution: {law: damping, beta: 1.0e-6}\n"
    )
    b = load_behavior(path)
    f = runtime.compile(b.config, runtime.problem("p00"))
    q, qd = np.array([3.0, 0.4]), np.array([-speed, 0.0])
    dt = 0.002 / speed
    points = [q]
    while len(points) * 0.002 < LENGTH:
        q, qd = rk4(f.accel, q, qd, dt)
        points.append(q)
    return np.array(points)


def test_unforced_geometric_paths_coincide_across_speeds_and_lagrangian_ones_do_not(runtime, tmp_path):
    L = {}
    for fabric in ("geometric", "lagrangian"):
        slow, fast = (unforced_path(runtime, tmp_path, fabric, v) for v in (1.0, 2.0))
        assert np.min(np.linalg.norm(slow, axis=1)) > 1.0  # the circle (radius 1) is passed, not entered
        assert abs(slow[-1, 0] - slow[0, 0]) > 1.0  # the paths bend around the circle and go on
        L[fabric] = arc_length_integral(fast, slow)
    assert L["geometric"] < 1e-3, L
    assert L["lagrangian"] > 1e-2, L
