"""Reproduce the README's "Measured results" table from the shipped files.

    python benchmarks/reproduce.py --workers 2            # every experiment; rewrites README.md and results.json
    python benchmarks/reproduce.py --quick --workers 2    # a subset; prints the table, writes only where told

Every experiment runs through the ``fabricctl`` command line (``--json`` documents on stdout, progress on
stderr; results under ``runs/reproduce/``). The table between ``<!-- results:begin -->`` and
``<!-- results:end -->`` in the README is rewritten from what was measured, with the date, the commit and the
wall time, and the measurements are written to ``benchmarks/results.json``. ``--readme`` / ``--json`` choose
other files (a ``--quick`` run writes them only when given).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
PARTICLES, ARM, FRANKA = "scenes/particles.yaml", "scenes/planar_arm.yaml", "scenes/franka_cubbies.yaml"
P = "behaviors/particles"
FRANKA_TUNED = "train + validation (validation looked at in both hand-tuning rounds)"


@dataclass
class Row:
    experiment: str
    result: str
    tuned_on: str


@dataclass
class Context:
    workers: int
    runs: Path
    measured: dict
    docs: dict = field(default_factory=dict)
    """The sweeps' documents by name, for rows that read several."""


def _exe() -> str:
    return shutil.which("fabricctl") or sys.exit("fabricctl is not on PATH: pip install -e .")


def fabricctl(*args: str) -> dict:
    """Run ``fabricctl ARGS --json`` in the repository; its JSON document (stderr passes through)."""
    exe = _exe()
    print(f"$ fabricctl {' '.join(args)}", file=sys.stderr, flush=True)
    out = subprocess.run([exe, *args, "--json"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    if out.returncode != 0:
        sys.exit(f"fabricctl {' '.join(args)} exited {out.returncode}")
    return json.loads(out.stdout)


def _consistency(ctx: Context, scene: str, behaviors: list[str], speeds: str, *extra: str) -> dict[str, dict]:
    doc = fabricctl("consistency", scene, "--speeds", speeds, "--workers", str(ctx.workers),
                    *(a for b in behaviors for a in ("-b", b)), *extra)
    return {Path(b["behavior"]).stem: b for b in doc["behaviors"]}


def _successes(entry: dict) -> str:
    return " / ".join(f"{sum(ok)}/{len(ok)}" for ok in entry["success"].values())


def particles_paths(ctx: Context) -> list[Row]:
    names = ["geometric_plain_vd2", "geometric_gated_vd2", "lagrangian_plain_vd2", "lagrangian_gated_vd2"]
    s = _consistency(ctx, PARTICLES, [f"{P}/{n}.yaml" for n in names], "2,4")
    ctx.measured["particles"] = s
    geo = [s["geometric_plain_vd2"], s["geometric_gated_vd2"]]
    gap = min(b["min_clearance"] for b in geo)
    L = {n: s[n]["mean_offdiagonal"] for n in names}
    return [
        Row("particles, geometric fabric, plain / gated barrier metric, successes at v_d = 2 / 4",
            f"plain {_successes(geo[0])}, gated {_successes(geo[1])}; closest approach to the circle {gap:.3f}",
            "the 14 particles (their only scene)"),
        Row("particles, consistency v_d 2 vs 4 (mean L, configuration space), k_b = 5",
            f"gated: geometric {L['geometric_gated_vd2']:.3f}, Lagrangian {L['lagrangian_gated_vd2']:.3f}; "
            f"plain: {L['geometric_plain_vd2']:.3f} vs {L['lagrangian_plain_vd2']:.3f}",
            "the 14 particles (their only scene)"),
    ]


def particles_paper_gain(ctx: Context) -> list[Row]:
    names = ["geometric_plain_vd2", "lagrangian_plain_vd2"]
    s = _consistency(ctx, PARTICLES, [f"{P}/{n}.yaml" for n in names], "2,4", "--set", "overrides.circle.k_b=20")
    ctx.measured["particles_k_b_20"] = s
    g, lag = (s[n]["mean_offdiagonal"] for n in names)
    return [Row("particles, plain metric at the paper's k_b = 20, consistency v_d 2 vs 4",
                f"geometric {g:.3f} vs Lagrangian {lag:.3f}" + (" (inverted)" if g > lag else ""),
                "the paper's constant, for comparison")]


def particles_speed(ctx: Context) -> list[Row]:
    doc = fabricctl("compare", PARTICLES, "-b", f"{P}/speed_vd2_5.yaml", "-b", f"{P}/damping_beta4.yaml")
    ctx.measured["particles_speed"] = doc
    speed, damping = (e["runs"][0]["speed"] for e in doc["behaviors"])
    return [Row("particles, speed control v_d = 2.5 vs basic damping β = 4",
                f"90 % of v_d at {speed['rise_time_90']:.2f} s, cruise std {speed['cruise_std']:.3f} vs "
                f"{damping['cruise_std']:.3f}", "the 14 particles (their only scene)")]


def planar_arm(ctx: Context) -> list[Row]:
    doc = fabricctl("compare", ARM, "-b", "behaviors/planar_arm/geometric.yaml", "-b",
                    "behaviors/planar_arm/lagrangian.yaml")
    ctx.measured["planar_arm"] = doc
    parts = []
    for e in doc["behaviors"]:
        run = e["runs"][0]
        short = [m.group(1) for m in (re.search(r"stalled ([\d.]+) m", r) for r in run["failures"].values()) if m]
        ok = round(run["success_rate"] * run["n"])
        parts.append(f"{ok}/{run['n']}" + (f" (stalled {', '.join(short)} m short)" if short else ""))
    return [Row("planar arm, geometric / Lagrangian", " / ".join(parts), "its 3 problems (its only scene)")]


def _sweep(ctx: Context, name: str, split: str, *extra: str) -> dict:
    doc = fabricctl("sweep", FRANKA, "--split", split, "--workers", str(ctx.workers), "--overwrite",
                    "--out", str(ctx.runs / name), *extra)
    ctx.docs[name] = doc
    ctx.measured[f"sweep_{name}"] = {k: doc[k] for k in ("split", "success_rate", "n", "wall_s")} | {
        "failures": {p["id"]: p["reason"] for p in doc["problems"] if not p["success"]}
    }
    return doc


def _count(doc: dict) -> str:
    return f"{sum(p['success'] for p in doc['problems'])}/{len(doc['problems'])}"


def _kinds(docs: list[dict]) -> str:
    from fabricctl.experiments.sweep import reason_kind

    kinds = Counter(reason_kind(p["reason"]) for d in docs for p in d["problems"] if not p["success"])
    return ", ".join(f"{n} {k}" for k, n in kinds.most_common()) or "none"


def franka_layers(ctx: Context) -> list[Row]:
    docs = [_sweep(ctx, "validation-l1", "validation", "--layers", "1"),
            _sweep(ctx, "validation-l12", "validation", "--layers", "1,2"),
            _sweep(ctx, "validation", "validation")]
    return [Row("Franka validation (90 pairs), layers 1 / 1–2 / 1–3",
                " / ".join(_count(d) for d in docs) + f" succeed (failures: {_kinds(docs)})", FRANKA_TUNED)]


def franka_splits(ctx: Context) -> list[Row]:
    docs = [_sweep(ctx, split, split) for split in ("test", "perturbed")]
    return [Row("Franka test (90 pairs, base +30°) / perturbed (6 pairs × 6 base offsets)",
                " / ".join(_count(d) for d in docs) + f" (failures: {_kinds(docs)})", FRANKA_TUNED),
            _rated_peaks(ctx, ["validation", "test", "perturbed"])]


def franka_stress(ctx: Context) -> list[Row]:
    doc = _sweep(ctx, "stress", "stress")
    return [Row("Franka stress family (100 drawn shelves × 5 pairs, tight starts)",
                f"{_count(doc)} succeed, {doc['divergences']} divergences (failures: {_kinds([doc])})",
                FRANKA_TUNED + "; the stress family never looked at while tuning"), _rated_peaks(ctx, ["stress"])]


def franka_robust(ctx: Context) -> list[Row]:
    doc = _sweep(ctx, "robust", "robust")
    problems = doc["problems"]
    feasible = [p for p in problems if not p["reason"].startswith("setup")]
    ok = sum(p["success"] for p in feasible)
    return [Row("Franka robustness family (every pair on 16 drawn shelves: 2×3 / 3×3 / 2×4, posts; starts across the "
                "barriers' margins)",
                f"{ok}/{len(feasible)} of the problems whose cubbies the robot reaches without contact "
                f"({100 * ok / max(len(feasible), 1):.1f} %; {len(problems) - len(feasible)} of {len(problems)} drawn "
                f"have none), {doc['divergences']} divergences (failures: {_kinds([doc])})",
                FRANKA_TUNED + "; the robustness family never tuned on"), _rated_peaks(ctx, ["robust"])]


def public_worlds(ctx: Context) -> list[Row]:
    """Every set of ``mb_train.yaml`` (public MotionBenchMaker and MπNets worlds, read where the data lies) imported
    with ``fabricctl import robometrics`` and swept with the importer's default, ``behaviors/franka/generic.yaml``;
    one row per part of ``benchmarks/public_worlds.py``'s fixed split (tuning, held out), both rules."""
    import yaml
    from public_worlds import MB_TRAIN, score, split, sweep_sets, timing

    if not MB_TRAIN.is_file():
        print(f"skipping the public worlds: no {MB_TRAIN}", file=sys.stderr)
        return []
    sets = {name: len(problems) for name, problems in yaml.safe_load(MB_TRAIN.read_text()).items()}
    docs = sweep_sets(_exe(), ctx.runs / "mb_train", ctx.workers, None, list(sets))
    scored = score(docs, split(sets))
    timed = timing(docs)
    ctx.measured["public_worlds"] = {"parts": scored, "timing": timed}
    rest = "the rest: the cubby behaviour's (train + validation)"
    mine = "the approach and arc constants (README § The robometrics benchmark) and the walls' hold"
    tuned = {"tune": f"this part: {mine}; {rest}",
             "holdout": f"never tuned on ({mine}: the tuning part; {rest})"}  # fmt: skip
    rows = []
    for part, s in scored.items():
        ids = set(s["problems"])
        fails = [{"problems": [p for p in d["problems"] if p["id"] in ids]} for d in docs.values()]
        per_set = "; ".join(f"{n} {a}/{m} ({b}/{m})" for n, (m, a, b) in s["sets"].items())
        rows.append(Row(f"public worlds, {part} part: `mb_train.yaml` ({len(s['sets'])} MotionBenchMaker / MπNets "
                        f"sets, {s['n']} problems; `benchmarks/public_worlds.py`), generic behaviour, robometrics rule "
                        "(MπNets rule: also < 15°)",
                        f"{s['robometrics']}/{s['n']} ({s['mpinets']}/{s['n']}); {s['divergences']} divergences, "
                        f"{s['joint_limit_crossings']} joint limits crossed (failures: {_kinds(fails)}); "
                        f"{timed['wall_per_sim_s']:.2f} s of wall time per simulated second per worker (both "
                        f"parts), besides {timed['startup_per_sweep_s']:.1f} s of start-up per sweep "
                        f"({timed['sweeps']} sweeps); "
                        f"per set: {per_set}", tuned[part]))  # fmt: skip
    return rows + [demo_set(ctx)]


def public_worlds_planned(ctx: Context) -> list[Row]:
    """The same worlds with the planner-guided way-point layer (``behaviors/franka/generic_planned.yaml``, issue 24;
    off by default), both parts, with the planning time the runs note."""
    import math
    import re

    import numpy as np
    import yaml
    from public_worlds import MB_TRAIN, score, split, sweep_sets, timing

    if not MB_TRAIN.is_file():
        return []
    sets = {name: len(problems) for name, problems in yaml.safe_load(MB_TRAIN.read_text()).items()}
    docs = sweep_sets(_exe(), ctx.runs / "mb_train_planned", ctx.workers, "behaviors/franka/generic_planned.yaml",
                      list(sets))  # fmt: skip
    scored, timed = score(docs, split(sets)), timing(docs)
    notes = [n for d in docs.values() for p in d["problems"] for n in p.get("notes") or [] if n.startswith("path:")]
    took = [float(m.group(1)) for n in notes if (m := re.search(r"in ([0-9.]+) s", n))]
    planned = sum("planned a path" in n for n in notes)
    ctx.measured["public_worlds_planned"] = {"parts": scored, "timing": timed, "planning_s": took}
    rows = []
    for part, s in scored.items():
        ids = set(s["problems"])
        fails = [{"problems": [p for p in d["problems"] if p["id"] in ids]} for d in docs.values()]
        rows.append(Row(f"public worlds, {part} part, planner-guided layer (`generic_planned.yaml`, off by default)",
                        f"{s['robometrics']}/{s['n']} ({s['mpinets']}/{s['n']}); {s['divergences']} divergences, "
                        f"{s['joint_limit_crossings']} joint limits crossed (failures: {_kinds(fails)}); a path "
                        f"planned for {planned} of {len(notes)} problems (both parts), planning "
                        f"{np.median(took) if took else math.nan:.2f} s median, {max(took, default=math.nan):.2f} s "
                        f"max; {timed['wall_per_sim_s']:.2f} s of wall time per simulated second per worker",
                        "the layer's gain and metric: the tuning part (dresser_task_oriented_0000); the rest as "
                        "the generic behaviour's rows"))  # fmt: skip
    return rows


def demo_set(ctx: Context) -> Row:
    """The 5 sample problems shipped with the tests (``tests/data/robometrics/demo_set.yaml``), generic behaviour:
    both rules and every orientation error."""
    scene = ctx.runs / "demo" / "demo.yaml"
    scene.parent.mkdir(parents=True, exist_ok=True)
    demo = ROOT / "tests/data/robometrics/demo_set.yaml"
    subprocess.run([_exe(), "import", "robometrics", str(demo), "--set", "bookshelf_small_panda", "--out", str(scene)],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL)  # fmt: skip
    doc = fabricctl("sweep", str(scene), "--split", "bookshelf_small_panda", "--workers", str(ctx.workers),
                    "--overwrite", "--out", str(ctx.runs / "demo" / "sweep"))  # fmt: skip
    ctx.measured["demo_set"] = {p["id"]: {k: p.get(k) for k in ("success", "reason", "orientation_error_deg")}
                                for p in doc["problems"]}  # fmt: skip
    o = doc["orientation"]
    errors = ", ".join(f"{p['orientation_error_deg']:.0f}" for p in doc["problems"])
    return Row("the 5 sample robometrics problems (`tests/data/robometrics/demo_set.yaml`, `bookshelf_small_panda`; "
               "the first two are `mb_train.yaml`'s), generic behaviour",
               f"{o['successes']}/{o['n']} by robometrics' rule, {o['within']['15']}/{o['n']} by MπNets' rule; "
               f"orientation errors {errors}° (problems in order)",
               "the first is in the public worlds' tuning part, the second in their hold-out, the rest never tuned on")


def _rated_peaks(ctx: Context, names: list[str]) -> Row:
    """The largest share of each rated limit over the sweeps' problems, how many exceed the rated jerk, and in how
    many the rated-limit filter changed the command (the clock missed a rating: none on a static world)."""
    problems = [p for name in names for p in ctx.docs[name]["problems"] if p.get("peaks")]
    peak = {q: max(max(p["peaks"][q]) for p in problems) for q in ("speed", "acceleration", "jerk", "torque")}
    jerky = sum(max(p["peaks"]["jerk"]) > 1.02 for p in problems)
    limited = sum(bool(p.get("limited")) for p in problems)  # the clock's misses the filter caught (sim/rate_limit.py)
    ctx.measured[f"rated_peaks_{'+'.join(names)}"] = peak | {"problems": len(problems), "over_jerk": jerky,
                                                              "limited": limited}
    return Row(f"Franka {' + '.join(names)}: peak share of the rated joint speed (MuJoCo) / "
               "reference acceleration / reference jerk / commanded torque, every 1 ms",
               f"{peak['speed']:.2f} / {peak['acceleration']:.2f} / {peak['jerk']:.2f} / {peak['torque']:.2f}; "
               f"reference jerk over its rating in {jerky} of {len(problems)} problems (judged); the rated-limit "
               f"filter changed the command in {limited}", FRANKA_TUNED)


def franka_train(ctx: Context) -> list[Row]:
    doc = _sweep(ctx, "train", "train")
    return [Row("Franka train (6 pairs)", f"{_count(doc)} (failures: {_kinds([doc])})", FRANKA_TUNED)]


def table_one(ctx: Context) -> list[Row]:
    speeds = "0.5,0.75,1.0,1.5,2.0"
    s = _consistency(ctx, FRANKA, ["behaviors/franka/cubbies.yaml", "behaviors/franka/cubbies_lagrangian.yaml"],
                     speeds)
    ctx.measured["table_one"] = s
    geo, lag = s["cubbies"], s["cubbies_lagrangian"]
    vs = speeds.split(",")
    T = geo["table"]
    off = [T[i][j] for i in range(len(vs)) for j in range(len(vs)) if i != j]
    runs = sum(sum(v) for v in geo["success"].values())
    n = sum(len(v) for v in geo["success"].values())
    peaks = " / ".join(f"{sum(p) / len(p):.2f}" for p in geo["achieved_speed"].values())
    top = max(list(geo["achieved_speed"].values())[-1])
    tuned = FRANKA_TUNED + "; Table I's runs seen while setting the goal and cubby gains (c12da35)"
    return [
        Row(f"Franka Table I ({len(geo['per_target'])} targets, {runs}/{n} runs succeed), entries / mean "
            "off-diagonal L (rad)",
            f"geometric {min(off):.3f}–{max(off):.3f} / {geo['mean_offdiagonal']:.3f} (1.5 vs 2.0: {T[3][4]:.3f}; "
            f"0.5 vs 2.0: {T[0][4]:.3f}), Lagrangian mean {lag['mean_offdiagonal']:.3f}", tuned),
        Row(f"Franka Table I, peak tool speed at v_d {' / '.join(vs)} m/s (mean over targets)",
            f"{peaks} m/s (highest at v_d {vs[-1]}: {top:.2f} m/s)", tuned),
    ]


def evaluation_cost(ctx: Context) -> list[Row]:
    print("$ python benchmarks/bench_fabric.py --quick --json", file=sys.stderr, flush=True)
    out = subprocess.run([sys.executable, "benchmarks/bench_fabric.py", "--quick", "--json"], cwd=ROOT,
                         stdout=subprocess.PIPE, text=True, check=True)
    bench = json.loads(out.stdout)
    ctx.measured["bench"] = {k: bench[k] for k in ("eval_us", "generic_eval_us", "problem_s") if k in bench}
    full, one = bench["eval_us"]["layers123"]["median"], bench["eval_us"]["layer1"]["median"]
    sweep = ctx.measured.get("sweep_validation")
    wall = f"; validation sweep {sweep['wall_s']:.0f} s with {ctx.workers} workers" if sweep else ""
    rows = [Row("evaluation of the cubby fabric, layers 1–3 / layer 1 (median)", f"{full:.0f} µs / {one:.0f} µs{wall}",
                "-")]
    generic = bench.get("generic_eval_us")
    if generic:
        rows.append(Row("evaluation of the generic fabric (`generic.yaml`, pose goal) among 8 boxes / 20 boxes + 20 "
                        "cylinders (median)", f"{generic['boxes8']['median']:.0f} µs / "
                        f"{generic['boxes20_cylinders20']['median']:.0f} µs", "-"))  # fmt: skip
    return rows


def franka_dynamic(ctx: Context) -> list[Row]:
    doc = _sweep(ctx, "dynamic", "dynamic")
    g = doc["dynamic"]
    ev, ot = g["evadable"], g["others"]
    pct = lambda v: "-" if v is None else f"{100 * v:.1f} %"  # noqa: E731
    return [Row("Franka reactive worlds (validation pairs × 4 draws: obstacles at 0.1–0.5 m/s, goals moved)",
                f"evadable by construction: {pct(ev['success_rate'])} of {ev['n']} succeed; others ({ot['n']}): "
                f"{pct(ot['contact_rate'])} contacts, {pct(ot['success_rate'])} succeed; {doc['divergences']} "
                f"divergences; the rated-limit filter changed the command in {doc.get('limited', 0)} runs "
                f"(failures: {_kinds([doc])})", FRANKA_TUNED + "; never tuned on moving worlds")]


EXPERIMENTS: list[tuple[Callable[[Context], list[Row]], bool]] = [  # (experiment, in --quick)
    (particles_paths, False),
    (particles_paper_gain, False),
    (particles_speed, True),
    (planar_arm, True),
    (franka_layers, False),
    (franka_splits, False),
    (franka_stress, False),
    (franka_robust, False),
    (franka_dynamic, False),
    (public_worlds, False),
    (public_worlds_planned, False),
    (franka_train, True),
    (table_one, False),
    (evaluation_cost, True),
]


def markdown(rows: list[Row], stamp: str) -> str:
    lines = ["| experiment | result | constants tuned on |", "|---|---|---|"]
    lines += [f"| {r.experiment} | {r.result} | {r.tuned_on} |" for r in rows]
    return "\n".join([*lines, "", stamp])


def rewrite(readme: Path, block: str) -> None:
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        sys.exit(f"{readme}: no {BEGIN} … {END} markers")
    head, rest = text.split(BEGIN, 1)
    readme.write_text(f"{head}{BEGIN}\n{block}\n{END}{rest.split(END, 1)[1]}", encoding="utf-8")


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, stdout=subprocess.PIPE, text=True).stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes of sweeps and consistency studies")
    ap.add_argument("--quick", action="store_true", help="a subset: particle speed, planar arm, train, timing")
    ap.add_argument("--readme", type=Path, help="README to rewrite (default README.md unless --quick)")
    ap.add_argument("--json", type=Path, help="measurements file (default benchmarks/results.json unless --quick)")
    args = ap.parse_args()
    readme = args.readme or (None if args.quick else ROOT / "README.md")
    results = args.json or (None if args.quick else ROOT / "benchmarks/results.json")
    ctx = Context(args.workers, ROOT / "runs/reproduce", {})
    start = time.perf_counter()
    rows = [row for fn, quick in EXPERIMENTS if quick or not args.quick for row in fn(ctx)]
    wall = time.perf_counter() - start
    commit = git("rev-parse", "--short", "HEAD") + (" (uncommitted changes)" if git("status", "--porcelain",
                                                                                    "--untracked-files=no") else "")
    date = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    command = "python benchmarks/reproduce.py" + (" --quick" if args.quick else "") + f" --workers {args.workers}"
    stamp = f"Measured by `{command}` on {date} at commit {commit} in {wall / 60:.1f} min"
    if results is not None:
        where = results.resolve().relative_to(ROOT) if results.resolve().is_relative_to(ROOT) else results
        stamp += f"; every measurement is in `{where}`"
    stamp += "."
    block = markdown(rows, stamp)
    print(block)
    if readme is not None:
        rewrite(readme, block)
    if results is not None:
        results.write_text(json.dumps({"date": date, "commit": commit, "command": command, "wall_s": round(wall, 1),
                                       "rows": [asdict(r) for r in rows], "measured": ctx.measured}, indent=1) + "\n")


if __name__ == "__main__":
    main()
