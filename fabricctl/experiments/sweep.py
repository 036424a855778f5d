"""Sweeps: every problem of a split run in parallel workers, each result appended to ``results.jsonl`` as it ends.

Backends
    ``ProcessBackend`` (default): ``N`` worker processes (``spawn``), one problem in flight per worker. A worker
    that dies (segfault, OOM kill) costs only the problem it held — recorded as a failure — and is replaced.
    ``RayBackend``: the same workers as Ray actors, on a local Ray or a cluster (``address``).
    With ``keep=True`` a backend keeps its workers between runs (``close()`` ends them): a later run with another
    behaviour on the same scene sends the workers the new job and they keep their built runtimes (``tune``).

Workers
    A :class:`Worker` builds one :class:`SceneRuntime` per base pose it meets and reuses it. Anything a problem
    raises (bad start, IK, numerics) ends that problem as a failure with its reason, never the sweep.

Determinism
    Problems are independent and the simulation is deterministic, so a result depends only on the scene, the
    behaviour and the problem — not on the backend, the worker count or the order (``tests/test_sweep.py``).
    Only ``wall_s`` differs between runs; ``trajectory_sha1`` (of every MuJoCo joint state) shows it bit-exactly.

Resuming
    ``results.jsonl`` holds one JSON object a line, written with a single ``write`` and ``fsync`` the moment a
    problem ends; a line cut short by a kill is dropped (and rerun) on resume. ``effective_config.json`` records
    everything a result depends on — the configuration, the ``fabricctl`` version and the SHA-256 of every file the
    run reads (scene, behaviour, layers, robot file, URDF, meshes); a resume with a different one is refused.

One sweep per directory
    ``DIR/sweep.lock`` is held (``flock``, with the owner's pid in it) while a sweep runs: a second sweep on the
    same ``--out`` is refused. The lock dies with its process, so a killed sweep leaves no stale lock behind.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import math
import multiprocessing as mp
import os
import re
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from numba.core import event

from fabricctl._version import __version__
from fabricctl.config.behavior import BehaviorConfig
from fabricctl.config.scene import CubbiesConfig, SceneConfig
from fabricctl.experiments.dynamic import moving_problem
from fabricctl.experiments.scene_runtime import NoStart, build_with_base_offset
from fabricctl.experiments.splits import Offset, SplitProblem

Record = dict[str, Any]
OnResult = Callable[[Record], None]
DETERMINISTIC_EXCLUDE = ("wall_s", "problem_s", "problem_cpu_s", "startup_s")
"""Fields of a result that measure the machine, not the problem: left out when comparing runs (``wall_s``: the
simulation, ``problem_s``: all the worker spent on the problem but one-off costs, ``startup_s``: those one-off
costs, ``problem_cpu_s``: ``problem_s`` in CPU time; :meth:`Worker.run`)."""


# --------------------------------------------------------------------------------------------- workers


@dataclass(frozen=True)
class SweepJob:
    """Everything a worker needs, picklable: the validated scene, its directory, and the resolved behaviour."""

    scene: SceneConfig
    base_dir: str
    behavior: BehaviorConfig


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _record(sp: SplitProblem, summary: dict) -> Record:
    rec = {k: _finite(v) for k, v in summary.items()}
    rec["id"] = sp.id
    if sp.start_cubby is not None:
        rec["start_cubby"], rec["goal_cubby"] = sp.start_cubby, sp.goal_cubby
    if sp.problem is not None:
        rec["problem"] = sp.problem
    rec["base_offset"] = list(sp.base_offset)
    return rec


def failure_record(sp: SplitProblem, reason: str, wall_s: float = 0.0) -> Record:
    """A problem that ended without a simulation result (bad setup, exception, dead worker)."""
    summary = {
        "id": sp.id,
        "success": False,
        "reason": reason,
        "final_error": None,
        "duration_s": None,
        "path_length": None,
        "wall_s": round(wall_s, 3),
    }
    return _record(sp, summary)


class _Clock(event.Listener):
    """Wall and CPU seconds spent between starts and ends (a numba event's, or marked by hand); nested spans
    count once."""

    def __init__(self):
        self.wall = self.cpu = 0.0
        self._depth, self._since = 0, (0.0, 0.0)

    def on_start(self, event=None):
        if self._depth == 0:
            self._since = (time.perf_counter(), time.process_time())
        self._depth += 1

    def on_end(self, event=None):
        self._depth -= 1
        if self._depth == 0:
            self.wall += time.perf_counter() - self._since[0]
            self.cpu += time.process_time() - self._since[1]


class Worker:
    """Runs split problems; keeps the runtimes of the last few worlds (base offset, family variant) it met."""

    KEEP = 8

    def __init__(self, job: SweepJob):
        self.job = job
        self._runtimes: dict[tuple[Offset, str | None], Any] = {}
        self._once = _Clock()  # one-off costs of the problem running: world builds, numba loading or compiling
        self._once.on_start()  # and the modules a compile imports on first use (the flat plan: numba, LAPACK)
        import fabricctl.fabric.plan  # noqa: F401
        self._once.on_end()

    def use(self, job: SweepJob) -> None:
        """Run ``job`` from now on; the built runtimes are kept if its scene is the same (they do not depend on
        the behaviour)."""
        if (job.scene, job.base_dir) != (self.job.scene, self.job.base_dir):
            self._runtimes.clear()
        self.job = job

    def runtime(self, offset: Offset, world: str | None = None):
        key = (offset, world)
        if key not in self._runtimes:
            self._once.on_start()
            scene = self.job.scene
            if world is not None:
                scene = scene.model_copy(update={"cubbies": CubbiesConfig.model_validate_json(world)})
            try:
                self._runtimes[key] = build_with_base_offset(scene, Path(self.job.base_dir), offset)
            except Exception as exc:  # a world the scene cannot be built in: every problem in it fails
                self._runtimes[key] = exc
            while len(self._runtimes) > self.KEEP:
                self._runtimes.pop(next(iter(self._runtimes)))
            self._once.on_end()
        rt = self._runtimes[key]
        if isinstance(rt, Exception):
            raise rt
        return rt

    def keep(self, offset: Offset, runtime: Any) -> None:
        """Use ``runtime`` (already built) for the scene's own cubbies at base ``offset``."""
        self._runtimes[(offset, None)] = runtime

    def setup(self, sp: SplitProblem) -> tuple[Any, Any, dict | None]:
        """``sp``'s runtime, problem and (a moving world) the description of its draw."""
        rt = self.runtime(sp.base_offset, sp.world)
        problem = self.problem(rt, sp)
        if sp.dynamic is not None:
            return moving_problem(rt, problem, sp.start_cubby, sp.dynamic)
        return rt, problem, None

    def problem(self, rt, sp: SplitProblem):
        if sp.problem is not None:
            by_id = {p.id: p for p in self.job.scene.problems}
            return by_id[sp.problem].model_copy(update={"id": sp.id})
        problem = rt.cubby_problem(sp.start_cubby, sp.goal_cubby).model_copy(update={"id": sp.id})
        if sp.world is not None:  # a drawn shelf whose goal lies beyond the robot's reach has no solution
            try:
                rt.start_configuration(sp.goal_cubby)
            except NoStart as exc:
                if exc.ik_error > rt.settings.tolerance:
                    raise
        if sp.start is not None:
            problem = problem.model_copy(update={"start": list(rt.banded_start(problem.start, *sp.start))})
        return problem

    def run(self, sp: SplitProblem) -> Record:
        """Run one problem. Besides the simulation's ``wall_s`` the record has ``startup_s``, what this problem
        paid once for the worker (building its world's runtime, numba loading or compiling kernels: the first
        problems of a worker pay them), and ``problem_s``, the rest of the worker's time on it (setup, compile,
        simulation, digest): the per-problem cost a longer sweep pays for every problem; ``problem_cpu_s`` is
        the same in the process's CPU time (what a busy machine does not inflate)."""
        t0, c0 = time.perf_counter(), time.process_time()
        with event.install_listener("numba:compiler_lock", self._once):
            rec = self._run(sp)
        rec["startup_s"] = round(self._once.wall, 3)
        rec["problem_s"] = round(time.perf_counter() - t0 - self._once.wall, 3)
        rec["problem_cpu_s"] = round(time.process_time() - c0 - self._once.cpu, 3)
        self._once = _Clock()
        return rec

    def _run(self, sp: SplitProblem) -> Record:
        t0 = time.perf_counter()
        try:
            rt, problem, dynamic = self.setup(sp)
        except Exception as exc:
            return failure_record(sp, f"setup: {_describe(exc)}", time.perf_counter() - t0)
        try:
            result = rt.run_problem(self.job.behavior, problem)
        except Exception as exc:
            return failure_record(sp, f"error: {type(exc).__name__}: {_describe(exc)}", time.perf_counter() - t0)
        summary = result.summary()
        summary["trajectory_sha1"] = trajectory_digest(result.trajectory)
        if dynamic is not None:
            summary["evadable"], summary["dynamic"] = problem.evadable, dynamic
        return _record(sp, summary)


def trajectory_digest(trajectory: dict) -> str | None:
    """SHA-1 of the MuJoCo joint positions at every step (bit-exact): equal digests, equal runs."""
    import hashlib

    import numpy as np

    q = trajectory.get("q")
    return None if q is None else hashlib.sha1(np.ascontiguousarray(q, dtype=np.float64).tobytes()).hexdigest()


def _describe(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return " ".join(text.split())


# --------------------------------------------------------------------------------------------- backends


def available_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


_SINGLE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _single_threaded_children():
    """Workers are the parallelism: their BLAS runs one thread (inherited through the environment)."""
    saved = {k: os.environ.get(k) for k in _SINGLE_THREAD}
    for k in _SINGLE_THREAD:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _worker_main(conn, job: SweepJob) -> None:  # pragma: no cover - runs in a child process
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when the sweep ends
    worker = Worker(job)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return  # the parent is gone
        if msg is None:
            return
        if isinstance(msg, SweepJob):  # a kept worker's next run
            worker.use(msg)
            continue
        index, sp = msg
        rec = worker.run(sp)
        try:
            conn.send((index, rec))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Slot:
    proc: Any
    conn: Any
    task: tuple[int, SplitProblem] | None = None


@dataclass
class ProcessBackend:
    """Worker processes on this machine (kept between runs with ``keep``, until :meth:`close`)."""

    workers: int | None = None
    name: str = "process"
    used_workers: int | None = None
    keep: bool = False
    _kept: list[_Slot] = field(default_factory=list, repr=False)

    def close(self) -> None:
        for s in self._kept:
            _stop(s)
        self._kept = []

    def run(self, job: SweepJob, problems: Sequence[SplitProblem], on_result: OnResult) -> None:
        queue = deque(enumerate(problems))
        if not queue:
            return
        n = max(1, min(self.workers or available_workers(), len(queue)))
        self.used_workers = n
        ctx = mp.get_context("spawn")
        slots: list[_Slot] = []
        idle, self._kept = self._kept, []  # kept workers beyond n stay idle in the pool
        refused = 0  # workers in a row that died before taking a problem

        def start() -> _Slot:
            parent, child = ctx.Pipe()
            with _single_threaded_children():
                proc = ctx.Process(target=_worker_main, args=(child, job), daemon=True, name="fabricctl-sweep")
                proc.start()
            child.close()
            return _Slot(proc, parent)

        def dispatch(i: int) -> None:
            """Give worker ``i`` the next problem (replacing it if it died before taking one)."""
            nonlocal refused
            slot = slots[i]
            slot.task = None
            while queue:
                task = queue.popleft()
                try:
                    slot.conn.send(task)
                    slot.task = task
                    return
                except (BrokenPipeError, OSError):
                    slot.proc.join(1.0)
                    refused += 1
                    if refused > 3:  # workers cannot start: fail the problems rather than loop
                        on_result(failure_record(task[1], f"worker crashed: exit code {slot.proc.exitcode} at start"))
                    else:
                        queue.appendleft(task)
                    _stop(slot)
                    slot = slots[i] = start()

        def collect(i: int) -> None:
            nonlocal refused
            slot = slots[i]
            got = None
            try:
                if slot.conn.poll():
                    got = slot.conn.recv()
            except (EOFError, OSError):
                got = None
            if got is not None:
                refused = 0
                on_result(got[1])
                dispatch(i)
                return
            if slot.proc.is_alive():  # woken without an answer: nothing to do yet
                return
            on_result(
                failure_record(
                    slot.task[1], f"worker crashed: exit code {slot.proc.exitcode} while running this problem"
                )
            )
            _stop(slot)
            slots[i] = start()
            dispatch(i)

        def reuse() -> _Slot:
            """A kept worker told the new job, else a new worker."""
            while idle:
                slot = idle.pop(0)
                try:
                    if slot.proc.is_alive():
                        slot.conn.send(job)
                        return slot
                except (BrokenPipeError, OSError):
                    pass
                _stop(slot)
            return start()

        finished = False
        try:
            for i in range(n):
                slots.append(reuse())
                dispatch(i)
            while any(s.task is not None for s in slots):
                busy = [i for i, s in enumerate(slots) if s.task is not None]
                ready = set(wait([slots[i].conn for i in busy] + [slots[i].proc.sentinel for i in busy]))
                for i in busy:
                    if slots[i].conn in ready or slots[i].proc.sentinel in ready:
                        collect(i)
            finished = True
        finally:
            if self.keep and finished:
                self._kept = slots + idle
            else:
                for s in slots + idle:
                    _stop(s)


def _stop(slot: _Slot) -> None:
    try:
        if slot.proc.is_alive() and slot.task is None:
            slot.conn.send(None)
            slot.proc.join(2.0)
    except (BrokenPipeError, OSError):
        pass
    if slot.proc.is_alive():
        slot.proc.terminate()
        slot.proc.join(2.0)
    if slot.proc.is_alive():  # pragma: no cover
        slot.proc.kill()
        slot.proc.join()
    slot.conn.close()


@dataclass
class RayBackend:
    """The same workers as Ray actors (one CPU each). ``address=None`` starts a local Ray for this sweep;
    otherwise it connects (``auto``, ``ray://host:10001``, ``host:6379``). Cluster nodes need ``fabricctl``
    installed and the scene's robot files at the same paths as here."""

    workers: int | None = None
    address: str | None = None
    name: str = "ray"
    used_workers: int | None = None
    keep: bool = False
    _kept: list[Any] = field(default_factory=list, repr=False)
    _started: bool = field(default=False, repr=False)

    def close(self) -> None:
        import ray

        for a in self._kept:
            try:
                ray.kill(a)
            except Exception:  # pragma: no cover - best effort on shutdown
                pass
        self._kept = []
        if self._started:
            ray.shutdown()
            self._started = False

    def run(self, job: SweepJob, problems: Sequence[SplitProblem], on_result: OnResult) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ValueError(
                "the ray backend needs Ray: pip install 'fabricctl[ray]' (or pip install 'ray[default]')"
            ) from exc
        from ray.exceptions import RayActorError, RayError

        if not problems:
            return
        started_here = not ray.is_initialized()
        if started_here:
            kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning"}
            if self.address is None:
                kwargs["num_cpus"] = self.workers or available_workers()
            ray.init(address=self.address, **kwargs)
            self._started = self._started or self.keep
        actor_cls = ray.remote(num_cpus=1, max_restarts=0)(_RayWorker)
        actors: list[Any] = []
        idle, self._kept = self._kept, []
        finished = False
        try:
            n = self.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
            n = max(1, min(n, len(problems)))
            self.used_workers = n
            job_ref = ray.put(job)
            queue = deque(problems)
            inflight: dict[Any, tuple[Any, SplitProblem]] = {}

            def feed(actor) -> None:
                if queue:
                    sp = queue.popleft()
                    inflight[actor.run.remote(sp)] = (actor, sp)

            for _ in range(n):
                if idle:
                    actors.append(idle.pop(0))
                    ray.get(actors[-1].use.remote(job_ref))
                else:
                    actors.append(actor_cls.remote(job_ref))
                feed(actors[-1])
            while inflight:
                done, _ = ray.wait(list(inflight), num_returns=1)
                ref = done[0]
                actor, sp = inflight.pop(ref)
                try:
                    rec = ray.get(ref)
                except RayActorError as exc:
                    rec = failure_record(sp, f"worker crashed: {_describe(exc).splitlines()[0][:200]}")
                    ray.kill(actor)
                    actors[actors.index(actor)] = actor = actor_cls.remote(job_ref)
                except RayError as exc:
                    rec = failure_record(sp, f"error: {type(exc).__name__}: {_describe(exc)[:300]}")
                on_result(rec)
                feed(actor)
            finished = True
        finally:
            if self.keep and finished:
                self._kept = actors + idle
            else:
                for a in actors + idle:
                    try:
                        ray.kill(a)
                    except Exception:  # pragma: no cover - best effort on shutdown
                        pass
                if started_here or self._started:
                    ray.shutdown()
                    self._started = False


class _RayWorker:
    """Ray actor body: a :class:`Worker` kept alive between problems (its runtimes are reused)."""

    def __init__(self, job: SweepJob):
        self.worker = Worker(job)

    def use(self, job: SweepJob) -> None:
        self.worker.use(job)

    def run(self, sp: SplitProblem) -> Record:
        return self.worker.run(sp)


def make_backend(name: str, workers: int | None = None, address: str | None = None, keep: bool = False):
    """``process`` or ``ray``; ``keep``: the workers live until the backend's ``close()`` (several runs)."""
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if name == "process":
        if address is not None:
            raise ValueError("--address goes with --backend ray")
        return ProcessBackend(workers, keep=keep)
    if name == "ray":
        return RayBackend(workers, address, keep=keep)
    raise ValueError(f"unknown backend {name!r}; choose process or ray")


# --------------------------------------------------------------------------------------------- results files


class ResultsLog:
    """``results.jsonl``: one result a line, appended atomically (one ``write``) and synced as it ends."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def load(self, repair: bool = True) -> dict[str, Record]:
        """Results by id (first occurrence wins). A last line cut short by a kill is dropped — and removed from
        the file if ``repair`` — so that problem runs again; a bad line before the end is an error."""
        if not self.path.exists():
            return {}
        data = self.path.read_bytes()
        lines = data.split(b"\n")  # the last piece is what follows the final newline
        out: dict[str, Record] = {}
        pos = good_end = 0
        for k, raw in enumerate(lines):
            tail = k == len(lines) - 1
            if raw.strip():
                try:
                    rec = json.loads(raw)
                    if not isinstance(rec, dict) or not isinstance(rec.get("id"), str):
                        raise ValueError("not a result object")
                except ValueError as exc:
                    if tail or not any(x.strip() for x in lines[k + 1 :]):
                        break  # cut short by a kill: drop it, the problem runs again
                    raise ValueError(f"{self.path}:{k + 1}: not a JSON result line ({exc}); fix or remove it") from None
                out.setdefault(rec["id"], rec)
            good_end = pos + len(raw) + (0 if tail else 1)
            pos += len(raw) + 1
        if repair and good_end != len(data):
            with open(self.path, "r+b") as f:
                f.truncate(good_end)
        if repair and good_end and not data[:good_end].endswith(b"\n"):
            with open(self.path, "ab") as f:  # a complete last result without its newline
                f.write(b"\n")
        return out

    def append(self, rec: Record) -> None:
        line = (json.dumps(rec, allow_nan=False) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)
            os.fsync(fd)
        finally:
            os.close(fd)


_SCENE_NOT_COMPARED = ("splits", "behavior", "description", "problems")
COMPARED_KEYS = ("fabricctl", "scene", "behavior", "split", "problems", "inputs")
"""What a result depends on; a resume needs them equal. The rest of ``effective_config.json`` is for people."""


def effective_config(
    *,
    scene_path: Path,
    scene: SceneConfig,
    behavior_path: Path,
    behavior: BehaviorConfig,
    sets: Sequence[str],
    layers: Sequence[int] | None,
    split: str,
    problems: Sequence[SplitProblem],
    inputs: Sequence[Path],
) -> dict:
    """Everything the sweep's results depend on (and how it was asked for), as plain JSON; ``inputs`` holds the
    SHA-256 of every file the run reads (:func:`~fabricctl.config.load.input_files`)."""
    scene_d = scene.model_dump(mode="json", exclude=set(_SCENE_NOT_COMPARED))
    if scene_d.get("cubbies"):
        scene_d["cubbies"].pop("default", None)
    listed = {p.id: p for p in scene.problems}
    probs = []
    for sp in problems:
        d = sp.as_dict()
        if sp.problem is not None:
            d["definition"] = listed[sp.problem].model_dump(mode="json")
        probs.append(d)
    doc = {
        "fabricctl": __version__,
        "scene_file": str(scene_path),
        "behavior_file": str(behavior_path),
        "set": list(sets),
        "layers": None if layers is None else list(layers),
        "split": split,
        "scene": scene_d,
        "behavior": behavior.model_dump(mode="json"),
        "problems": probs,
        "inputs": {str(p): _sha256(p) for p in inputs},
    }
    return json.loads(json.dumps(doc))


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def config_differences(old: Any, new: Any, path: str = "", limit: int = 6) -> list[str]:
    """Key paths where two JSON values differ, ``path: old → new`` (at most ``limit``)."""
    out: list[str] = []

    def short(v: Any) -> str:
        s = json.dumps(v)
        return s if len(s) <= 60 else s[:57] + "..."

    def walk(a: Any, b: Any, p: str) -> None:
        if len(out) >= limit or a == b:
            return
        if isinstance(a, dict) and isinstance(b, dict):
            for k in list(a) + [k for k in b if k not in a]:
                q = f"{p}.{k}" if p else str(k)
                if k not in a:
                    out.append(f"{q}: added {short(b[k])}")
                elif k not in b:
                    out.append(f"{q}: removed (was {short(a[k])})")
                else:
                    walk(a[k], b[k], q)
        elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                walk(x, y, f"{p}[{i}]")
        else:
            out.append(f"{p}: {short(a)} → {short(b)}")

    walk(old, new, path)
    return out


# --------------------------------------------------------------------------------------------- the sweep


@dataclass
class SweepOutcome:
    problems: list[SplitProblem]
    records: list[Record]
    """Finished results, in split order."""
    wall_s: float
    interrupted: bool = False
    resumed: int = 0
    """Results taken from an earlier run's ``results.jsonl``."""
    ran: int = 0
    extra: dict = field(default_factory=dict)


_stopping = threading.Event()


def _on_interrupt(signum, frame):
    if _stopping.is_set():
        print("stopping: the finished results are being written", file=sys.stderr, flush=True)
        return
    _stopping.set()
    raise KeyboardInterrupt


@contextmanager
def interrupt_once(ending: bool = False) -> Iterator[None]:
    """Inside, the first Ctrl-C (or SIGTERM) raises ``KeyboardInterrupt`` and later ones are ignored, so that an
    interrupted sweep still writes ``results.json`` and its summary. The handlers are restored on the way out,
    unless ``ending`` (a command whose process ends with it) and an interrupt came: then both signals stay
    ignored (``SIG_IGN``, which interpreter shutdown keeps) until it exits. Outside the main thread it does
    nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _stopping.clear()
    old = {s: signal.signal(s, _on_interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, signal.SIG_IGN if ending and _stopping.is_set() else handler)


@contextmanager
def sweep_lock(out: Path) -> Iterator[None]:
    """Hold ``out/sweep.lock`` (an advisory ``flock``, the owner's pid written in it); a ``ValueError`` naming the
    owner if another process holds it. A lock left by a killed sweep is not held by anyone: it is taken over."""
    path = Path(out) / "sweep.lock"
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ValueError(
                f"{out} is in use by another sweep (pid {owner}, {path.name}); "
                "wait for it to end or choose another --out"
            ) from None
        try:  # the file we locked may have been removed by its previous owner meanwhile: lock the one in place
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        path.unlink(missing_ok=True)
        os.close(fd)


def run_sweep(
    job: SweepJob,
    problems: Sequence[SplitProblem],
    out: Path,
    *,
    backend,
    effective: dict,
    resume: bool = False,
    overwrite: bool = False,
    on_result: OnResult | None = None,
    on_plan: Callable[[int, list[Record]], None] | None = None,
) -> SweepOutcome:
    """Run the problems not yet in ``out/results.jsonl`` (all of them unless ``resume``), appending each result
    as it ends. Ctrl-C (or SIGTERM) stops the workers and returns with ``interrupted=True``; finished results are
    kept. ``on_plan(n_to_run, earlier_results)`` is called once before the first problem starts. ``out`` is locked
    for the run (:func:`sweep_lock`); a resume is refused if ``effective`` differs in :data:`COMPARED_KEYS`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with sweep_lock(out):
        log = ResultsLog(out / "results.jsonl")
        eff_path = out / "effective_config.json"
        if resume:
            if eff_path.exists():
                old = json.loads(eff_path.read_text())
                diffs = config_differences(
                    {k: old.get(k) for k in COMPARED_KEYS}, {k: effective[k] for k in COMPARED_KEYS}
                )
                if diffs:
                    raise ValueError(
                        f"cannot resume {out}: the configuration differs from {eff_path.name}:\n  "
                        + "\n  ".join(diffs)
                        + "\nrun with the same files, --set, --layers, --split and fabricctl version, "
                        "or choose another --out"
                    )
            elif log.load(repair=False):
                raise ValueError(
                    f"cannot resume {out}: results.jsonl without effective_config.json to check it against"
                )
            done = log.load()
        else:
            if log.load(repair=False) and not overwrite:
                raise ValueError(
                    f"{out} already holds results of a sweep; --resume to continue it, --overwrite to start again, "
                    "or choose another --out"
                )
            for name in ("results.jsonl", "results.json", "success_matrix.png"):
                (out / name).unlink(missing_ok=True)
            done = {}
        eff_path.write_text(json.dumps(effective, indent=2) + "\n")
        wanted = {p.id for p in problems}
        done = {k: v for k, v in done.items() if k in wanted}
        earlier = [done[p.id] for p in problems if p.id in done]
        todo = [p for p in problems if p.id not in done]
        if on_plan is not None:
            on_plan(len(todo), earlier)

        ran = 0

        def finished(rec: Record) -> None:
            nonlocal ran
            if rec["id"] in done:  # never twice (a crashed worker's late answer, say)
                return
            log.append(rec)
            done[rec["id"]] = rec
            ran += 1
            if on_result is not None:
                on_result(rec)

        interrupted = False
        nested = signal.getsignal(signal.SIGINT) is _on_interrupt  # the caller shields more than the run
        t0 = time.perf_counter()
        with nullcontext() if nested else interrupt_once():
            try:
                backend.run(job, todo, finished)
            except KeyboardInterrupt:
                interrupted = True
                for rec in log.load(repair=False).values():  # one appended just as the interrupt came
                    if rec["id"] in wanted and rec["id"] not in done:
                        done[rec["id"]] = rec
                        ran += 1
        wall = time.perf_counter() - t0
        records = [done[p.id] for p in problems if p.id in done]
        return SweepOutcome(list(problems), records, wall, interrupted, len(earlier), ran)


# --------------------------------------------------------------------------------------------- reading results


NUMERICAL = ("diverged", "stiff")
"""Failure kinds that are numerical, not physical: the fabric or its integration is wrong for that state."""

_FRAGILE = re.compile(r"(diverged|stiff|joint limit crossed|joint \d+ (speed|torque|reference))")


def fragile(reason: str | None) -> bool:
    """Whether a failure is worse than a stall or a contact: numerical (the fabric or its integration is wrong for
    that state) or over a rated limit (a real robot would refuse the command or fault)."""
    return bool(reason) and _FRAGILE.match(reason.strip()) is not None


def reason_kind(reason: str) -> str:
    """The kind of a failure reason, for grouping: ``contact``, ``joint limit``, ``diverged``, ``timeout
    (stalled)``, ``timeout (not at rest)``, ``setup``, ``error (ExcType)``, ``worker crashed`` …"""
    r = reason.strip()
    if r == "reached":
        return "reached"
    if r.startswith("contact"):
        return "contact"
    if r.startswith("joint limit"):
        return "joint limit"
    if r.startswith("diverged"):
        return "diverged"
    if r.startswith("stiff"):
        return "stiff"
    if r.startswith("timeout: stalled"):
        return "timeout (stalled)"
    if r.startswith("timeout: at the target"):
        return "timeout (not at rest)"
    if r.startswith("error:"):
        return f"error ({r.split(':', 2)[1].strip()})"
    return r.split(":", 1)[0].strip() or "unknown"


def dynamic_summary(records: Sequence[Record]) -> dict:
    """A reactive-world sweep (``experiments/dynamic.py``): success where an evasion exists by construction, and
    where it may not (``evadable`` false) how the runs ended — contacts, numerical failures, rated limits, other —
    and in how many the rated-limit filter changed the command (``sim/rate_limit.py``), each group with its
    minimum-clearance quantiles (m; 0 %, 5 %, 50 %)."""
    out = {}
    for name, want in (("evadable", True), ("others", False)):
        rs = [r for r in records if r.get("evadable") is want]
        ends: dict[str, int] = {}
        for r in rs:
            k = "success" if r["success"] else reason_kind(r["reason"])
            k = "contact" if k.startswith("contact") else "rated acceleration" if "reference acceleration" in k else k
            ends[k] = ends.get(k, 0) + 1
        c = sorted(r["min_clearance"] for r in rs if r.get("min_clearance") is not None)
        out[name] = {
            "n": len(rs),
            "success_rate": round(sum(bool(r["success"]) for r in rs) / len(rs), 4) if rs else None,
            "contact_rate": round(ends.get("contact", 0) / len(rs), 4) if rs else None,
            "limited": sum(bool(r.get("limited")) for r in rs),
            "ends": dict(sorted(ends.items(), key=lambda kv: -kv[1])),
            "min_clearance_q": [round(float(c[int(q * (len(c) - 1))]), 4) for q in (0.0, 0.05, 0.5)] if c else None,
        }
    return out


ORIENTATION_BANDS = (5.0, 15.0, 30.0)
"""Orientation errors (deg) a pose-goal sweep counts its successes within (15°: MπNets' rule)."""


def orientation_summary(records: Sequence[Record]) -> dict | None:
    """Pose goals (records with ``orientation_error_deg``): how many there are, how many succeeded, how many of
    those ended within each of ``ORIENTATION_BANDS`` of the goal orientation, and the successes' error quantiles
    (deg; 50 %, 90 %, max); ``None`` without pose goals. Reported whatever the scene's own rule is, so a sweep
    judged by robometrics' rule also says what MπNets' rule would give (``within["15"]``)."""
    pose = [r for r in records if r.get("orientation_error_deg") is not None]
    if not pose:
        return None
    ok = sorted(float(r["orientation_error_deg"]) for r in pose if r["success"])
    return {
        "n": len(pose),
        "successes": len(ok),
        "within": {f"{b:g}": sum(e < b for e in ok) for b in ORIENTATION_BANDS},
        "success_error_deg_q": [round(ok[int(q * (len(ok) - 1))], 1) for q in (0.5, 0.9, 1.0)] if ok else None,
    }


def comparable(records: Sequence[Record]) -> dict[str, Record]:
    """Results by id without the machine-dependent fields: equal for equal inputs."""
    return {r["id"]: {k: v for k, v in r.items() if k not in DETERMINISTIC_EXCLUDE} for r in records}


def sweep_document(
    scene: str, behavior: str, split: str, outcome: SweepOutcome, backend: str, workers: int | None
) -> dict:
    """The run JSON contract (``scene``, ``behavior``, ``problems``, ``success_rate``, ``n``) plus ``split``,
    ``wall_s`` (this invocation) and what a sweep adds: ``n_total``, ``interrupted``, ``resumed``, ``failures``,
    ``divergences`` (numerical failures, ``diverged`` or ``stiff``: each one a bug, README § Divergences), and
    for reactive worlds ``dynamic`` (:func:`dynamic_summary`), for pose goals ``orientation``
    (:func:`orientation_summary`)."""
    recs = outcome.records
    n = len(recs)
    ok = sum(bool(r["success"]) for r in recs)
    kinds: dict[str, int] = {}
    for r in recs:
        if not r["success"]:
            k = reason_kind(r["reason"])
            kinds[k] = kinds.get(k, 0) + 1
    return {
        "scene": scene,
        "behavior": behavior,
        "problems": recs,
        "success_rate": ok / n if n else 0.0,
        "n": n,
        "split": split,
        "wall_s": round(outcome.wall_s, 3),
        "n_total": len(outcome.problems),
        "interrupted": outcome.interrupted,
        "resumed": outcome.resumed,
        "backend": backend,
        "workers": workers,
        "failures": dict(sorted(kinds.items(), key=lambda kv: -kv[1])),
        "divergences": sum(kinds.get(k, 0) for k in NUMERICAL),
        "limited": sum(bool(r.get("limited")) for r in recs),
        **({"dynamic": dynamic_summary(recs)} if any("evadable" in r for r in recs) else {}),
        **({"orientation": o} if (o := orientation_summary(recs)) is not None else {}),
    }
