"""The README's "Tuning a behaviour" numbers: two `fabricctl tune` studies and their hold-out sweeps.

    python benchmarks/tune_study.py --workers 2            # both studies (≈ 15 min on 2 cores); rewrites README.md
    python benchmarks/tune_study.py --workers 2 --only particles --readme none   # one study, printed only

1. Franka: ``behaviors/franka/cubbies_untuned.yaml`` (the deliberately detuned cubby behaviour; its ``tune:`` block
   names the 8 constants and their ranges) tuned on ``train,perturbed,train_shelves`` (the 6 training pairs,
   the same pairs under 6 base offsets and on 8 drawn shelves); the overlay is written to
   ``behaviors/franka/cubbies_tuned.yaml`` and swept on ``validation`` and ``test`` afterwards (held out). The
   untuned behaviour is swept on both for contrast.
2. Particles: ``behaviors/particles/geometric_gated_vd2.yaml`` tuned on ``train`` (8 particles, 4 mirror pairs) over
   the goal's ``k`` and ``alpha_psi`` and the speed-control constants; the overlay is written to
   ``behaviors/particles/geometric_gated_vd2_tuned.yaml`` and swept on ``holdout`` (the other 6 particles), as
   is the input behaviour.

Every run goes through the command line (``python -m fabricctl ... --json``) from this checkout; each study starts
afresh under ``runs/tune_study/`` (``--resume`` continues one instead). The block between ``<!-- tune:begin -->``
and ``<!-- tune:end -->`` of the README is rewritten with the date and the commit, and every measured number is
written to ``benchmarks/tune_results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- tune:begin -->", "<!-- tune:end -->"
FRANKA, PARTICLES = "scenes/franka_cubbies.yaml", "scenes/particles.yaml"
FRANKA_SPLIT, FRANKA_LABEL = "train,perturbed,train_shelves", "train + perturbed + train_shelves"
UNTUNED, FRANKA_OVERLAY = "behaviors/franka/cubbies_untuned.yaml", "behaviors/franka/cubbies_tuned.yaml"
PBEHAVIOR = "behaviors/particles/geometric_gated_vd2.yaml"
P_OVERLAY = "behaviors/particles/geometric_gated_vd2_tuned.yaml"
PARTICLE_PARAMS = [
    "overrides.goal.k=2:40:log",
    "overrides.goal.alpha_psi=1:30:log",
    "execution.alpha_eta=0.5:20:log",
    "execution.alpha_beta=1:20:log",
    "execution.r=0.2:2",
    "execution.B=1:20:log",
    "execution.k_boost=0:5",
]


def fabricctl(*args: str) -> tuple[dict, float]:
    """``python -m fabricctl ARGS --json`` in this checkout: its JSON document and its wall time (s)."""
    print(f"$ fabricctl {' '.join(args)}", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "fabricctl", *args, "--json"], cwd=ROOT, stdout=subprocess.PIPE,
                         text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
    if out.returncode != 0:
        sys.exit(f"fabricctl {' '.join(args)} exited {out.returncode}")
    return json.loads(out.stdout), time.perf_counter() - t0


def brief(doc: dict) -> dict:
    """A sweep document without its per-problem records (those stay in its results directory)."""
    return {k: v for k, v in doc.items() if k != "problems"}


def kinds_text(failures: dict) -> str:
    """``7 contact, 1 joint 2 torque``: failure kinds, a long reason cut to its first three words."""
    return ", ".join(f"{v} {k if len(k) < 25 else ' '.join(k.split()[:3])}" for k, v in failures.items())


def rate(doc: dict) -> str:
    ok = sum(bool(r["success"]) for r in doc["problems"])
    kinds = kinds_text(doc["failures"])
    return f"{ok}/{doc['n']} ({100 * ok / doc['n']:.1f} %)" + (f"; failures: {kinds}" if kinds else "")


def held(h: dict) -> str:
    kinds = kinds_text(h["failures"])
    return f"{h['successes']}/{h['n']} ({100 * h['success_rate']:.1f} %)" + (f"; failures: {kinds}" if kinds else "")


def study(name: str, runs: Path, resume: bool, *args: str) -> tuple[dict, float]:
    out = runs / name
    if out.exists() and not resume:
        shutil.rmtree(out)
    return fabricctl("tune", *args, "--out", str(out.relative_to(ROOT)), *(["--resume"] if resume else []))


def franka(ctx: dict, workers: str, runs: Path, resume: bool, trials: int) -> list[str]:
    doc, wall = study("franka", runs, resume, FRANKA, "-b", UNTUNED, "--split", FRANKA_SPLIT, "--trials",
                      str(trials), "--workers", workers, "--holdout", "validation,test", "--overlay", FRANKA_OVERLAY)
    base = {s: fabricctl("sweep", FRANKA, "--split", s, "-b", UNTUNED, "--workers", workers, "--overwrite", "--out",
                         str((runs / f"franka-untuned-{s}").relative_to(ROOT)))[0] for s in ("validation", "test")}
    ctx["franka"] = {"tune": doc, "tune_wall_s": round(wall, 1), "untuned": {s: brief(d) for s, d in base.items()}}
    b, start = doc["best"], next(r for r in doc["best_trials"] if r["start"])
    h = {x["split"]: x for x in doc["holdout"]}
    runs_held = sum(x["n"] for x in doc["holdout"])
    params = ", ".join(f"{k.split('.', 1)[1]} {v:.3g}" for k, v in b["params"].items())
    return [
        f"| behaviour | chosen on | {FRANKA_LABEL} ({doc['n_problems']}, tuning) | validation (90, held out) | "
        "test (90, held out) |",
        "|---|---|---|---|---|",
        f"| `cubbies_untuned.yaml` (detuned by hand) | - | {start['successes']}/{start['n']} | "
        f"{rate(base['validation'])} | {rate(base['test'])} |",
        f"| `cubbies_tuned.yaml` (trial {b['trial']} of {doc['complete_trials']}) | {FRANKA_LABEL} only, "
        f"no human | {b['successes']}/{b['n']} | {held(h['validation'])} | {held(h['test'])} |",
        "| the paper's hand tuning, round one | 6 training problems | - | 96.7 % | 92.2 % |",
        "",
        f"Franka study: {doc['complete_trials']} trials × {doc['n_problems']} problems = "
        f"{doc['problem_runs_study']} problem runs in {doc['search_wall_s'] / 60:.1f} min of search "
        f"({workers} workers, sampler {doc['sampler']}, seed {doc['seed']}); the two hold-out sweeps "
        f"{runs_held} runs more; the whole command {wall / 60:.1f} min. Tuned constants: {params}. "
        f"(validation's 90 pairs include the 6 training pairs: {h['validation']['shared_with_tuning']} shared.)",
    ]


def particles(ctx: dict, workers: str, runs: Path, resume: bool, trials: int) -> list[str]:
    args = [a for p in PARTICLE_PARAMS for a in ("--param", p)]
    doc, wall = study("particles", runs, resume, PARTICLES, "-b", PBEHAVIOR, "--split", "train", *args, "--trials",
                      str(trials), "--workers", workers, "--holdout", "holdout", "--overlay", P_OVERLAY)
    base, _ = fabricctl("sweep", PARTICLES, "--split", "holdout", "-b", PBEHAVIOR, "--workers", workers,
                        "--overwrite", "--out", str((runs / "particles-input-holdout").relative_to(ROOT)))
    ctx["particles"] = {"tune": doc, "tune_wall_s": round(wall, 1), "input_holdout": brief(base)}
    b, start = doc["best"], next(r for r in doc["best_trials"] if r["start"])
    h = doc["holdout"][0]

    def t_mean(recs: list[dict]) -> float:
        ok = [r["duration_s"] for r in recs if r["success"]]
        return sum(ok) / len(ok)

    tuned_hold = json.loads((ROOT / h["results"]).read_text())  # ROOT / an absolute path is that path
    params = ", ".join(f"{k.split('.', 1)[1]} {v:.3g}" for k, v in b["params"].items())
    return [
        f"| behaviour | chosen on | train ({doc['n_problems']} particles, tuning): success, mean time to target | "
        f"holdout ({h['n']}, held out) |",
        "|---|---|---|---|",
        f"| `geometric_gated_vd2.yaml` (input) | the 14 particles, by hand | {start['successes']}/{start['n']}, "
        f"{start['mean_time_s']:.2f} s | {rate(base)}, {t_mean(base['problems']):.2f} s |",
        f"| `geometric_gated_vd2_tuned.yaml` (trial {b['trial']} of {doc['complete_trials']}) | train only | "
        f"{b['successes']}/{b['n']}, {b['mean_time_s']:.2f} s | {held(h)}, {t_mean(tuned_hold['problems']):.2f} s |",
        "",
        f"Particle study: {doc['complete_trials']} trials × {doc['n_problems']} problems = "
        f"{doc['problem_runs_study']} problem runs in {doc['search_wall_s'] / 60:.1f} min of search; the whole "
        f"command {wall / 60:.1f} min. Tuned constants: {params}.",
    ]


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, stdout=subprocess.PIPE, text=True).stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="2")
    ap.add_argument("--franka-trials", type=int, default=20)
    ap.add_argument("--particle-trials", type=int, default=24)
    ap.add_argument("--only", choices=("franka", "particles"))
    ap.add_argument("--resume", action="store_true", help="continue the studies under runs/tune_study/")
    ap.add_argument("--readme", default=str(ROOT / "README.md"), help="README to rewrite, or none")
    args = ap.parse_args()
    runs = ROOT / "runs" / "tune_study"
    runs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    commit = git("rev-parse", "--short", "HEAD") + (" (uncommitted changes)" if git("status", "--porcelain") else "")
    ctx: dict = {"commit": commit, "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    lines: list[str] = []
    if args.only in (None, "franka"):
        lines += franka(ctx, args.workers, runs, args.resume, args.franka_trials) + [""]
    if args.only in (None, "particles"):
        lines += particles(ctx, args.workers, runs, args.resume, args.particle_trials) + [""]
    wall = time.perf_counter() - t0
    ctx["wall_s"] = round(wall, 1)
    lines.append(f"Measured by `python benchmarks/tune_study.py --workers {args.workers}` on {ctx['date']} at commit "
                 f"{commit} in {wall / 60:.1f} min; every number is in `benchmarks/tune_results.json`.")
    block = "\n".join(lines)
    print(block)
    if args.readme != "none":
        readme = Path(args.readme)
        text = readme.read_text()
        if BEGIN not in text or END not in text:
            sys.exit(f"{readme}: no {BEGIN} … {END} markers")
        readme.write_text(re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: f"{BEGIN}\n{block}\n{END}",
                                 text, flags=re.S))  # fmt: skip
        (ROOT / "benchmarks" / "tune_results.json").write_text(json.dumps(ctx, indent=2) + "\n")


if __name__ == "__main__":
    main()
