"""The public worlds of ``mb_train.yaml``, split into a tuning part and a held-out part, scored by both rules.

    python benchmarks/public_worlds.py [-b behaviors/franka/generic.yaml] [--part tune|holdout|all] [--workers 1]

The split is fixed: number the file's problems 0, 1, 2, … in file order (set by set, each set's problems in their
order); an even number tunes, an odd one is held out. Each set of two problems gives its first to tuning and its
second to the hold-out; the one-problem sets alternate, the first of them tuning. Constants may be chosen on the
tuning part only; ``--part tune`` imports and runs the tuning part's problems alone (never a held-out one).
A run succeeds by robometrics' rule (hand within 1 cm, no collision, self-collision or
joint-limit crossing: the importer's scene) and by MπNets' rule when, besides, its hand is within 15° of the goal
orientation. Prints a per-set table of both rules on each part and one JSON document with ``--json``.

Timing (``timing`` in the JSON, one line on stderr), two costs kept apart: **per problem**, wall time per
simulated second of all a worker spends on a problem (compile, start checks, simulation; the records'
``problem_s``; ``cpu_per_sim_s`` the same in CPU time, which a busy machine inflates less); **per sweep**, the
one-off start-up of each ``fabricctl sweep`` process (imports, the preflight, spawning workers, building the
world, numba loading its kernels, writing the report): the process's wall time less its problems' ``problem_s``.
``startup_in_workers_s`` is the part of it the workers paid (the records' ``startup_s``: world builds and numba).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MB_TRAIN = ROOT.parent / "shared" / "data" / "robometrics" / "mb_train.yaml"
MPINETS_DEG = 15.0
PARTS = ("tune", "holdout")


def split(sets: dict[str, int]) -> dict[str, list[str]]:
    """``{part: [problem id]}`` for ``{set: number of problems}`` in file order (the rule of the module doc)."""
    out: dict[str, list[str]] = {p: [] for p in PARTS}
    k = 0
    for name, n in sets.items():
        for i in range(n):
            out[PARTS[k % 2]].append(f"{name}_{i:04d}")  # the importer's problem ids
            k += 1
    return out


def strict(p: dict) -> bool:
    """MπNets' rule: robometrics' success and the hand within 15° of the goal orientation."""
    error = p.get("orientation_error_deg")
    return bool(p["success"]) and error is not None and error < MPINETS_DEG


def sweep_sets(exe: str, runs: Path, workers: int, behavior: str | None, names: list[str],
               only: set[str] | None = None) -> dict[str, dict]:
    """Import and sweep every set in ``names``; the sweeps' JSON documents by scene. With ``only`` (problem ids),
    just those problems are imported and run (a part of the split: ``--part tune`` never runs a held-out problem),
    each contiguous run of a set's problems as one scene (``import --skip/--limit``)."""
    (runs / "scenes").mkdir(parents=True, exist_ok=True)
    docs = {}
    for name, skip, limit in _imports(names, only):
        stem = name if skip is None else f"{name}_{skip:04d}"
        scene = runs / "scenes" / f"{stem}.yaml"
        part = [] if skip is None else ["--skip", str(skip), "--limit", str(limit)]
        subprocess.run([exe, "import", "robometrics", str(MB_TRAIN), "--set", name, *part, "--out", str(scene)],
                       cwd=ROOT, check=True, stdout=subprocess.DEVNULL)  # fmt: skip
        cmd = [exe, "sweep", str(scene), "--split", name, "--workers", str(workers), "--overwrite", "--json",
               "--out", str(runs / stem), *(["-b", behavior] if behavior else [])]  # fmt: skip
        print(f"$ fabricctl {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        docs[stem] = json.loads(subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout)
        docs[stem]["process_s"] = round(time.perf_counter() - t0, 3)  # the whole `fabricctl sweep` process
    return docs


def _imports(names: list[str], only: set[str] | None) -> list[tuple[str, int | None, int]]:
    """``(set, skip, limit)`` per import: the whole set (``skip`` None) without ``only``, else each contiguous run
    of the set's problems in ``only`` (:func:`_index`)."""
    out: list[tuple[str, int | None, int]] = []
    for name in names:
        if only is None:
            out.append((name, None, 0))
            continue
        index = sorted(k for i in only if (k := _index(name, i)) is not None)
        for k in index:
            if out and out[-1][0] == name and out[-1][1] is not None and out[-1][1] + out[-1][2] == k:
                out[-1] = (name, out[-1][1], out[-1][2] + 1)
            else:
                out.append((name, k, 1))
    return out


def _index(name: str, problem: str) -> int | None:
    """The index of ``problem`` in set ``name`` (the importer's ids are ``{set}_{index:04d}``), else ``None``."""
    tail = problem[len(name) + 1:]
    return int(tail) if problem.startswith(f"{name}_") and tail.isdigit() else None


def timing(docs: dict[str, dict]) -> dict:
    """Per-problem and per-sweep costs of the sweeps ``docs`` (module docstring), totals over them."""
    problems = [p for d in docs.values() for p in d["problems"]]
    sim = sum(p["duration_s"] or 0.0 for p in problems)
    per_problem = sum(p.get("problem_s", p["wall_s"]) for p in problems)
    process = sum(d["process_s"] for d in docs.values())
    n = max(len(docs), 1)
    return {
        "problems": len(problems),
        "simulated_s": round(sim, 3),
        "problem_s": round(per_problem, 3),
        "wall_per_sim_s": round(per_problem / max(sim, 1e-9), 4),
        "cpu_per_sim_s": round(sum(p.get("problem_cpu_s", math.nan) for p in problems) / max(sim, 1e-9), 4),
        "simulation_wall_per_sim_s": round(sum(p["wall_s"] for p in problems) / max(sim, 1e-9), 4),
        "sweeps": len(docs),
        "startup_per_sweep_s": round((process - per_problem) / n, 3),
        "startup_in_workers_per_sweep_s": round(sum(p.get("startup_s", 0.0) for p in problems) / n, 3),
        "end_to_end_wall_per_sim_s": round(process / max(sim, 1e-9), 4),
    }


def timing_line(t: dict) -> str:
    return (f"per problem: {t['wall_per_sim_s']:.3f} s of wall time per simulated second per worker "
            f"({t['cpu_per_sim_s']:.3f} s of CPU time; {t['problems']} problems, {t['simulated_s']:.0f} simulated s); "
            "per sweep: "
            f"{t['startup_per_sweep_s']:.2f} s of start-up ({t['startup_in_workers_per_sweep_s']:.2f} s of it in "
            f"the workers: world build, numba), {t['sweeps']} sweeps; end to end {t['end_to_end_wall_per_sim_s']:.3f}")


def score(docs: dict[str, dict], parts: dict[str, list[str]]) -> dict:
    """Per part and set: problems, robometrics successes, MπNets successes, and the part's totals."""
    records = {p["id"]: (name, p) for name, d in docs.items() for p in d["problems"]}
    out = {}
    for part, ids in parts.items():
        rows: dict[str, list[int]] = {}
        for i in ids:
            if i not in records:
                continue
            name, p = records[i]
            row = rows.setdefault(name, [0, 0, 0])
            row[0] += 1
            row[1] += bool(p["success"])
            row[2] += strict(p)
        mine = [records[i][1] for i in ids if i in records]
        out[part] = {
            "sets": rows,
            "n": len(mine),
            "robometrics": sum(bool(p["success"]) for p in mine),
            "mpinets": sum(strict(p) for p in mine),
            "divergences": sum("diverge" in p["reason"] for p in mine),
            "joint_limit_crossings": sum("joint limit crossed" in p["reason"] for p in mine),
            "problems": {p["id"]: {k: p.get(k) for k in ("success", "reason", "orientation_error_deg")} for p in mine},
        }
    return out


def table(scored: dict) -> str:
    lines = ["| part | set | problems | robometrics | MπNets (< 15°) |", "|---|---|---|---|---|"]
    for part, s in scored.items():
        lines += [f"| {part} | {name} | {n} | {a} | {b} |" for name, (n, a, b) in s["sets"].items()]
        lines.append(f"| {part} | **all** | {s['n']} | **{s['robometrics']}** | **{s['mpinets']}** |")
    return "\n".join(lines)


def main() -> None:
    import shutil

    import yaml

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-b", "--behavior", help="behaviour file (default: the importer's, generic.yaml)")
    ap.add_argument("--part", choices=[*PARTS, "all"], default="all")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--runs", type=Path, default=ROOT / "runs/public_worlds")
    ap.add_argument("--json", action="store_true", help="print the scores as one JSON document")
    args = ap.parse_args()
    sets = {name: len(problems) for name, problems in yaml.safe_load(MB_TRAIN.read_text()).items()}
    parts = {p: ids for p, ids in split(sets).items() if args.part in (p, "all")}
    names = [n for n in sets if any(_index(n, i) is not None for ids in parts.values() for i in ids)]
    exe = shutil.which("fabricctl") or sys.exit("fabricctl is not on PATH: pip install -e .")
    only = None if args.part == "all" else {i for ids in parts.values() for i in ids}
    docs = sweep_sets(exe, args.runs, args.workers, args.behavior, names, only)
    scored = score(docs, parts)
    timed = timing(docs)
    print(json.dumps({**scored, "timing": timed}, indent=1) if args.json else table(scored))
    print(timing_line(timed), file=sys.stderr)
    for part, s in scored.items():
        print(f"{part}: {s['divergences']} divergences, {s['joint_limit_crossings']} joint-limit crossings",
              file=sys.stderr)


if __name__ == "__main__":
    main()
