"""Reactive-world problems of a ``dynamic`` family: a cubby problem with an obstacle that moves and a goal that moves.

Per problem (a seeded generator, ``SplitProblem.dynamic``): with ``obstacle_probability`` a box, sphere or cylinder
of radius/half extent ``size`` moves at constant velocity, ``speed`` along a random direction, through its aim
point at time ``cross`` — a point of the tool's way between the two cubbies' openings, or (``aim_arm``) a
collision sphere of the arm at its start (outside the shelves); its direction is redrawn until its path never meets
a shelf (the obstacles do not collide with each other) and its start is set back until it is 15 cm clear of the
arm. With
``goal_probability`` (always, if there is no obstacle) the goal moves at ``goal_time`` by ``goal_shift`` in a random
direction, clipped to stay 9 cm inside the goal cubby's walls (the tool's reach in a cubby), over ``goal_over``
seconds (a switch, ``0``, steps the attractor's force: the clock, fixed one step ahead, cannot brake for it within
the rated accelerations).

**Whether an evasion exists, by construction** (``evadable``): the robot may wait at rest at its start until the
obstacle has left the workspace, then solve the static problem. Waiting is collision-free if the obstacle's whole
path keeps 3 cm between its bounding sphere and the arm's collision spheres at the start; it has left at
``T_gone``, when it is 1.3 m from the robot base (beyond the Panda's reach plus its size) and receding; the static
problem is solved within the scene's ``duration`` (this family's pairs are the scene's own validation pairs,
90/90 within it). So the run's time limit is ``T_gone + duration`` and a problem is ``evadable`` if waiting is safe
and the obstacle leaves within 20 s. The others (``evadable: false``) may or may not have an evasion: for them
the contacts are reported. A moved goal is assumed reachable (it stays inside its cubby).
"""

from __future__ import annotations

import json
import math

import numpy as np
from pydantic import TypeAdapter

from fabricctl.config.scene import DynamicConfig, Obstacle, ProblemConfig
from fabricctl.experiments.scene_runtime import SceneRuntime
from fabricctl.geometry import rpy_quat

MARGIN, AWAY, REACH, LEAVE_BY, ROOM = 0.03, 0.15, 1.3, 20.0, 0.09


def moving_problem(rt, problem: ProblemConfig, start_cubby: str, spec: str):
    """The runtime (``rt``'s scene with the moving obstacle added, the time limit extended) and ``problem`` (from
    cubby ``start_cubby``) with its goal changes and ``evadable`` label; and a description of the draw."""
    d = json.loads(spec)
    cfg, rng = DynamicConfig.model_validate(d["config"]), np.random.default_rng(d["seed"])
    robot = rt.system.robot
    q0 = np.array(problem.start, dtype=float)
    spheres, radii = _spheres(robot, q0)
    start_cubby = rt.cubbies[start_cubby]
    goal_cubby = rt.cubbies[problem.goal_cubby]
    has_obstacle = bool(rng.random() < cfg.obstacle_probability)
    has_goal = bool(rng.random() < cfg.goal_probability) or not has_obstacle
    info: dict = {}
    obstacles, evadable, t_gone = list(rt.config.obstacles), True, 0.0
    if has_obstacle:
        ob, info, evadable, t_gone = _obstacle(cfg, rng, rt, start_cubby, goal_cubby, spheres, radii)
        obstacles.append(TypeAdapter(Obstacle).validate_python(ob))
    changes = []
    if has_goal:
        goal, shift = _moved_goal(cfg, rng, goal_cubby, np.array(problem.position()))
        at, over = float(rng.uniform(*cfg.goal_time)), float(rng.uniform(*cfg.goal_over))
        changes = [{"at": at, "position": goal.tolist(), "over": over}]
        info |= {"goal_shift": round(shift, 4), "goal_at": round(at, 3)}
    duration = rt.config.duration + t_gone
    integrator = rt.config.integrator.model_copy(update={"min_dt": cfg.min_dt})
    config = rt.config.model_copy(update={"obstacles": obstacles, "duration": duration, "integrator": integrator})
    runtime = SceneRuntime.build(config, rt.base_dir, robot)
    moved = ProblemConfig.model_validate(
        {**problem.model_dump(), "goal_changes": changes, "evadable": evadable}
    )
    return runtime, moved, info


def _spheres(robot, q):
    kin = robot.kinematics()
    kin.update(q, np.zeros_like(q))
    pts = robot.collision_points
    return np.array([kin.point(p.name)[0] for p in pts]), np.array([p.radius for p in pts])


def _obstacle(cfg, rng, rt, a, b, spheres, radii):
    kind = str(cfg.kinds[int(rng.integers(len(cfg.kinds)))])
    r, speed, t_c = (float(rng.uniform(*x)) for x in (cfg.size, cfg.speed, cfg.cross))
    bound = {"box": math.sqrt(3), "sphere": 1.0, "cylinder": math.sqrt(5)}[kind] * r
    walls = _WallDistance(rt.boxes)
    aim_arm = bool(rng.random() < cfg.aim_arm)
    if aim_arm:  # a sphere of the arm outside the shelves
        outside = [k for k in range(len(spheres)) if walls(spheres[k]) > radii[k] + bound + 0.02]
        aim = spheres[outside[int(rng.integers(len(outside)))]] if outside else spheres[0]
    else:
        wa, wb = a.waypoint(0.15), b.waypoint(0.15)
        aim = wa + float(rng.uniform(0.2, 0.8)) * (wb - wa)
    base = np.array([*rt.system.robot.base_pose[:2], 0.33])
    for _ in range(200):  # a path that never meets a shelf, starting clear of the arm
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        back = speed * t_c
        while float(np.min(np.linalg.norm(spheres - (aim - u * back), axis=1) - radii)) - bound < AWAY:
            back += 0.02
        c0 = aim - u * back
        t_gone = _leaves(c0, speed * u, base)
        path = c0 + np.outer(np.linspace(0.0, min(t_gone, LEAVE_BY), 60), speed * u)
        if min(walls(x) for x in path) > bound:
            break
    quat = list(rpy_quat(*rng.uniform(-math.pi, math.pi, 3)))
    ob = {"type": kind, "name": "mover", "center": c0.tolist(), "motion": {"velocity": (speed * u).tolist()}}
    if kind == "box":
        ob |= {"size": [2 * r] * 3, "orientation": quat}
    elif kind == "sphere":
        ob |= {"radius": r}
    else:
        ob |= {"radius": r, "height": 4 * r, "orientation": quat}
    horizon = min(t_gone, LEAVE_BY)
    clear = _segment_clearance(c0, c0 + speed * u * horizon, spheres, radii) - bound
    evadable = t_gone <= LEAVE_BY and clear >= MARGIN
    info = {"kind": kind, "speed": round(speed, 4), "size": round(r, 4), "aim": "arm" if aim_arm else "way",
            "waiting_clearance": round(float(clear), 4), "leaves_at": round(float(t_gone), 3)}  # fmt: skip
    return ob, info, bool(evadable), float(horizon)


class _WallDistance:
    """``x ↦`` distance from ``x`` to the nearest of ``boxes`` (0 inside one)."""

    def __init__(self, boxes):
        self.c = np.array([b.center for b in boxes]).reshape(-1, 3)
        self.R = np.array([b.rotation() for b in boxes]).reshape(-1, 3, 3)
        self.h = np.array([0.5 * b.size for b in boxes]).reshape(-1, 3)

    def __call__(self, x) -> float:
        if not len(self.c):
            return math.inf
        u = np.einsum("bij,bi->bj", self.R, x - self.c)
        return float(np.min(np.linalg.norm(np.maximum(np.abs(u) - self.h, 0.0), axis=1)))


def _leaves(c0, v, base):
    """The time after which ``c0 + v t`` stays at least ``REACH`` from ``base``."""
    d = c0 - base
    A, B, C = float(v @ v), 2.0 * float(d @ v), float(d @ d) - REACH * REACH
    disc = B * B - 4 * A * C
    if disc <= 0:
        return 0.0
    return max(0.0, (-B + math.sqrt(disc)) / (2 * A))


def _segment_clearance(p, q, centers, radii):
    """Smallest distance of the segment ``pq`` to the spheres' surfaces."""
    d = q - p
    t = np.clip(((centers - p) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
    return float(np.min(np.linalg.norm(p + t[:, None] * d - centers, axis=1) - radii))


def _moved_goal(cfg, rng, cubby, goal):
    """``goal`` moved by a drawn shift in a random direction, clipped to ``ROOM`` inside the cubby's walls."""
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    new = goal + float(rng.uniform(*cfg.goal_shift)) * u
    n = cubby.normal
    half = 0.5 * cubby.size - ROOM
    rel = new - cubby.center
    depth = float(np.clip(rel @ n, -half, half))
    lateral = rel - (rel @ n) * n
    lateral = np.clip(lateral, -half, half)  # per world axis: the cubby's walls are axis-aligned with its frame
    new = cubby.center + depth * n + lateral - (lateral @ n) * n
    return new, float(np.linalg.norm(new - goal))
