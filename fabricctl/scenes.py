"""A scene file's problems in a user's own loop: what ``fabricctl run`` and ``fabricctl sweep`` run, through the
sweep's own worker, so a library run is the CLI's record bit for bit (``trajectory_sha1``).

    import fabricctl

    scene = fabricctl.load_scene("scenes/franka_cubbies.yaml")
    for problem in scene.problems("validation"):
        ctl = scene.controller(problem)               # the problem's goal and world, compiled once
        stream = ctl.stream(scene.start(problem))     # … stepped in the user's loop, or:
        record = fabricctl.run_problem(scene, problem)  # the CLI's result record (same judge, same digest)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fabricctl.config.scene import SceneConfig
from fabricctl.controller import BehaviorLike, Controller, behavior_config
from fabricctl.experiments.checks import load_scene_runtime
from fabricctl.experiments.runs import default_behavior_path
from fabricctl.experiments.splits import ZERO, SplitProblem, resolve_split, split_names
from fabricctl.experiments.sweep import SweepJob, Worker

Problem = SplitProblem
"""One problem of a scene: its ``id`` (as the CLI names it) and how the scene makes it (cubby pair, listed
problem, base offset, family draw)."""


@dataclass
class Scene:
    """A scene file checked and built (errors: :class:`~fabricctl.config.ConfigError` at ``FILE:LINE:COL``), with
    the behaviour its problems run."""

    path: Path
    config: SceneConfig
    _worker: Worker
    _cubbies: list[str]
    _source: Any

    @property
    def splits(self) -> list[str]:
        """The scene's split names (``default`` included)."""
        return split_names(self.config)

    def problems(self, split: str = "default") -> list[Problem]:
        """The problems of ``split``, in the order ``fabricctl sweep --split`` runs them."""
        return resolve_split(self.config, split, self._cubbies, self._source, str(self.path))

    def problem(self, problem_id: str, split: str = "default") -> Problem:
        """The problem ``problem_id`` of ``split`` (a cubby pair ``A->B`` of a cubby scene in any case)."""
        for p in self.problems(split):
            if p.id == problem_id:
                return p
        if "->" in problem_id and self._cubbies:
            start, goal = problem_id.split("->", 1)
            return SplitProblem(problem_id, start_cubby=start, goal_cubby=goal)
        raise KeyError(f"no problem {problem_id!r} in split {split!r} of {self.path}")

    def start(self, problem: Problem) -> np.ndarray:
        """The configuration ``problem`` starts from at rest (a cubby start: the scene's IK)."""
        _, config, _ = self._worker.setup(problem)
        return np.array(config.start, dtype=float)

    def controller(self, problem: Problem) -> Controller:
        """The behaviour compiled for ``problem``'s goal, world and joint limits, integrated as the scene says
        (the object the CLI's runner tracks). A moving world's motion is the runner's: a user's loop moves the
        obstacles with :meth:`Controller.set_obstacle_pose`."""
        runtime, config, _ = self._worker.setup(problem)
        return runtime.controller(self._worker.job.behavior, config)


def load_scene(path: str | Path, behavior: BehaviorLike | None = None, *, sets: Sequence[str] = ()) -> Scene:
    """Check and build the scene file ``path``; its problems run ``behavior`` (default: the scene's
    ``behavior:``) with the ``--set`` overrides ``sets``, as ``fabricctl sweep SCENE [-b BEHAVIOR] [--set …]``."""
    path = Path(path)
    config, source, runtime = load_scene_runtime(path)
    behaviour = behavior_config(default_behavior_path(config, path) if behavior is None else behavior, sets)
    worker = Worker(SweepJob(config, str(path.resolve().parent), behaviour))
    worker.keep(ZERO, runtime)
    return Scene(path, config, worker, list(runtime.cubbies), source)


def run_problem(scene: Scene, problem: Problem) -> dict[str, Any]:
    """Run ``problem`` in the scene's MuJoCo model, judged as the CLI judges it: the record ``fabricctl sweep``
    writes to ``results.jsonl`` (``success``, ``reason``, ``trajectory_sha1``, …; a problem that cannot be set up or
    raises is a failure record, as in a sweep)."""
    return scene._worker.run(problem)
