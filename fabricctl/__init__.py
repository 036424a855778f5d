"""fabricctl: declarative geometric fabrics (Xie, Van Wyk, Li et al.) compiled to transform trees and run in MuJoCo.

The library (README § Use it in your own loop)::

    import fabricctl

    ctl = fabricctl.Controller.from_files("behaviors/franka/generic.yaml", "behaviors/robots/panda.yaml",
                                          goal=[0.5, 0.1, 0.4])
    ctl.begin(q0)                                # a run starts at q0
    qdd = ctl.accel(q, qd)                       # one control tick

    scene = fabricctl.load_scene("scenes/franka_cubbies.yaml")   # a scene file's problems, as the CLI runs them
    record = fabricctl.run_problem(scene, scene.problems("validation")[0])

The names below are imported on first use (``import fabricctl`` stays light for the command line).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from fabricctl._version import __version__

if TYPE_CHECKING:
    from fabricctl.config.errors import ConfigError
    from fabricctl.config.load import LoadedBehavior, load_behavior, load_robot_file
    from fabricctl.controller import Controller, Goal, ReferenceStream
    from fabricctl.fabric import Fabric
    from fabricctl.robots import Robot
    from fabricctl.scenes import Problem, Scene, load_scene, run_problem
    from fabricctl.sim.reference import Diverged, Integration, Reference

_PUBLIC = {
    "ConfigError": "fabricctl.config.errors",
    "Controller": "fabricctl.controller",
    "Diverged": "fabricctl.sim.reference",
    "Fabric": "fabricctl.fabric",
    "Goal": "fabricctl.controller",
    "Integration": "fabricctl.sim.reference",
    "LoadedBehavior": "fabricctl.config.load",
    "Problem": "fabricctl.scenes",
    "Reference": "fabricctl.sim.reference",
    "ReferenceStream": "fabricctl.controller",
    "Robot": "fabricctl.robots",
    "Scene": "fabricctl.scenes",
    "load_behavior": "fabricctl.config.load",
    "load_robot_file": "fabricctl.config.load",
    "load_scene": "fabricctl.scenes",
    "run_problem": "fabricctl.scenes",
}

__all__ = [
    "ConfigError",
    "Controller",
    "Diverged",
    "Fabric",
    "Goal",
    "Integration",
    "LoadedBehavior",
    "Problem",
    "Reference",
    "ReferenceStream",
    "Robot",
    "Scene",
    "__version__",
    "load_behavior",
    "load_robot_file",
    "load_scene",
    "run_problem",
]


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'fabricctl' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
