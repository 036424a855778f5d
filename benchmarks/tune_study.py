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

3. Families of worlds (issue 27; ``--only cubby-families`` and ``--only generic-families``, each its own README
   block): the
   shipped behaviours re-tuned where a user's worlds come from, over the 8 constants of ``cubbies_untuned.yaml``'s
   ``tune:`` block (for the generic behaviour 8 of its own, ``GENERIC_PARAMS``). Cubby: ``cubbies.yaml`` tuned on
   ``robust_tune_sample`` (10 pairs on each of the 8 shelves of ``robust_tune``, the robustness family's tuning
   part) and swept with its overlay on the hold-out families ``held_3x4`` and ``held_far`` (other layouts, farther
   shelves: ranges apart, so ``tune`` accepts them) and on ``validation`` and ``test``; the hand-tuned file swept on
   the same. Generic: ``generic.yaml`` tuned on the tuning part of ``mb_train.yaml`` (``public_worlds.split``:
   the file imported with ``--set all`` into one scene with splits ``tune`` and ``holdout``) and swept on its
   hold-out part, both rules. An overlay is kept (``behaviors/franka/*_families_tuned.yaml``) only if it beats the
   hand-tuned file on the held-out worlds; otherwise the table says so and the file is removed.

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

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from public_worlds import PARTS, strict  # noqa: E402  (benchmarks/ is a directory of scripts)
from public_worlds import split as public_split  # noqa: E402

BEGIN, END = "<!-- tune:begin -->", "<!-- tune:end -->"
CUBBY_BLOCK = ("<!-- cubby-families:begin -->", "<!-- cubby-families:end -->")
GENERIC_BLOCK = ("<!-- generic-families:begin -->", "<!-- generic-families:end -->")
CUBBY, GENERIC = "behaviors/franka/cubbies.yaml", "behaviors/franka/generic.yaml"
CUBBY_OVERLAY = "behaviors/franka/cubbies_families_tuned.yaml"
GENERIC_OVERLAY = "behaviors/franka/generic_families_tuned.yaml"
CUBBY_SPLIT, CUBBY_HELD = "robust_tune_sample", ("held_3x4", "held_far", "validation", "test")
MB_TRAIN = ROOT.parent / "shared" / "data" / "robometrics" / "mb_train.yaml"
GENERIC_PARAMS = [  # a priori ranges around generic.yaml's constants (objective, pose and approach terms, the law)
    "overrides.goal.k=5:80:log",
    "overrides.goal.m_high=1:10:log",
    "overrides.orientation.k=2:40:log",
    "overrides.orientation.m_high=0.5:8:log",
    "overrides.approach.k=3:80:log",
    "overrides.approach.distance=0.05:0.3",
    "overrides.approach.r=0.02:0.15",
    "execution.boost_max=1:10:log",
]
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


def block_params(behavior: str) -> list[str]:
    """The ``--param`` texts of ``behavior``'s ``tune:`` block (``tune.block_params``, checked as `tune` does)."""
    from fabricctl.config.load import load_behavior
    from fabricctl.experiments import tune

    return [p.spec() for p in tune.block_params(load_behavior(ROOT / behavior))]


def outcome(recs: list[dict]) -> dict:
    """Successes, fragile failures (divergences, rated limits: ``tune.fragile``) and other failures of ``recs``."""
    from fabricctl.experiments.tune import fragile

    ok = sum(bool(r["success"]) for r in recs)
    frail = sum(not r["success"] and fragile(r["reason"]) for r in recs)
    return {"n": len(recs), "successes": ok, "fragile": frail, "other": len(recs) - ok - frail,
            "divergences": sum("diverge" in r["reason"] for r in recs)}  # fmt: skip


def cell(o: dict) -> str:
    return (f"{o['successes']}/{o['n']} ({100 * o['successes'] / max(o['n'], 1):.1f} %); {o['fragile']} fragile "
            f"({o['divergences']} diverged), {o['other']} other")


def records(path: str | Path) -> list[dict]:
    return json.loads((ROOT / path).read_text())["problems"]


def family_study(ctx: dict, key: str, workers: str, runs: Path, resume: bool, trials: int, *, scene: str,
                 behavior: str, split: str, params: list[str], held: tuple[str, ...], overlay: str,
                 strict_rule: bool = False) -> tuple[list[str], bool]:  # fmt: skip
    """Tune ``behavior`` on ``split`` of ``scene``, sweep the hand-tuned file on the ``held`` splits; the table rows
    (hand-tuned, tuned) and whether the overlay beats the hand-tuned file on the held-out worlds (more successes,
    no more fragile failures, summed over ``held``)."""
    args = [a for p in params for a in ("--param", p)]
    doc, wall = study(key, runs, resume, scene, "-b", behavior, "--split", split, *args, "--trials", str(trials),
                      "--workers", workers, "--holdout", ",".join(held), "--overlay", overlay)  # fmt: skip
    hand = {h: fabricctl("sweep", scene, "--split", h, "-b", behavior, "--workers", workers, "--overwrite", "--out",
                         str((runs / f"{key}-hand-{h}").relative_to(ROOT)))[0]["problems"] for h in held}  # fmt: skip
    tuned = {x["split"]: records(x["results"]) for x in doc["holdout"]}
    rows = {"hand": {h: outcome(r) for h, r in hand.items()}, "tuned": {h: outcome(r) for h, r in tuned.items()}}
    if strict_rule:
        for who, recs in (("hand", hand), ("tuned", tuned)):
            for h, r in recs.items():
                rows[who][h]["mpinets"] = sum(map(strict, r))
    total = {w: (sum(o["successes"] for o in rows[w].values()), -sum(o["fragile"] for o in rows[w].values()))
             for w in rows}  # fmt: skip
    wins = total["tuned"][0] > total["hand"][0] and total["tuned"][1] >= total["hand"][1]
    b, start = doc["best"], next(r for r in doc["best_trials"] if r["start"])
    ctx[key] = {"tune": doc, "tune_wall_s": round(wall, 1), "held": rows, "tuned_wins": wins}
    name = Path(behavior).name

    def line(who: str, label: str, chosen: str, tuning: dict) -> str:
        cells = " | ".join(cell(rows[who][h]) + (f"; MπNets rule {rows[who][h]['mpinets']}" if strict_rule else "")
                           for h in held)  # fmt: skip
        return f"| {label} | {chosen} | {tuning['successes']}/{tuning['n']} | {cells} |"

    params_text = ", ".join(f"{k.split('.', 1)[1]} {v:.3g}" for k, v in b["params"].items())
    return [
        f"| behaviour | chosen on | {split} ({doc['n_problems']}, tuning) | "
        + " | ".join(f"{h} (held out)" for h in held) + " |",
        "|---|---|---|" + "---|" * len(held),
        line("hand", f"`{name}` (hand-tuned)", "as shipped (README § Measured results: where)", start),
        line("tuned", f"re-tuned (trial {b['trial']} of {doc['complete_trials']})", f"{split} only, no human", b),
        "",
        f"{doc['complete_trials']} trials × {doc['n_problems']} problems = {doc['problem_runs_study']} problem runs "
        f"in {doc['search_wall_s'] / 60:.1f} min of search ({workers} workers); the whole command "
        f"{wall / 60:.1f} min. Best constants: {params_text}. "
        + (f"Over the held-out worlds the re-tuned overlay beats `{name}`: shipped as `{overlay}`." if wins else
           f"Over the held-out worlds the re-tuned overlay does not beat `{name}`: not shipped (the hand-tuned file "
           "stays the default)."),
    ], wins


def cubby_families(ctx: dict, workers: str, runs: Path, resume: bool, trials: int) -> list[str]:
    """The cubby behaviour re-tuned on the robustness family's tuning part (module docstring, 3)."""
    rows, wins = family_study(ctx, "families-cubby", workers, runs, resume, trials, scene=FRANKA, behavior=CUBBY,
                              split=CUBBY_SPLIT, params=block_params(UNTUNED), held=CUBBY_HELD,
                              overlay=CUBBY_OVERLAY)  # fmt: skip
    if not wins:
        (ROOT / CUBBY_OVERLAY).unlink(missing_ok=True)
    return rows


def generic_families(ctx: dict, workers: str, runs: Path, resume: bool, trials: int) -> list[str]:
    """The generic behaviour re-tuned on the tuning part of ``mb_train.yaml`` (module docstring, 3)."""

    scene = runs / "mb_train.yaml"
    subprocess.run([sys.executable, "-m", "fabricctl", "import", "robometrics", str(MB_TRAIN), "--set", "all", "--out",
                    str(scene)], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)  # fmt: skip
    text = scene.read_text()
    data = yaml.safe_load(text)
    parts = public_split({name: len(sp["problems"]) for name, sp in data["splits"].items()})
    data["splits"] = {p: {"description": f"the {p} part of mb_train.yaml (public_worlds.split)", "problems": parts[p]}
                      for p in PARTS}  # fmt: skip
    head = "".join(line for line in text.splitlines(keepends=True) if line.startswith("#"))
    scene.write_text(head + yaml.safe_dump(data, sort_keys=False, width=120))
    rows, wins = family_study(ctx, "families-generic", workers, runs, resume, trials,
                              scene=str(scene.relative_to(ROOT)), behavior=GENERIC, split="tune",
                              params=GENERIC_PARAMS, held=("holdout",), overlay=GENERIC_OVERLAY,
                              strict_rule=True)  # fmt: skip
    if not wins:
        (ROOT / GENERIC_OVERLAY).unlink(missing_ok=True)
    return rows


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, stdout=subprocess.PIPE, text=True).stdout.strip()


def rewrite(readme: Path, markers: tuple[str, str], block: str) -> None:
    """Replace the text between ``markers`` in ``readme`` by ``block``."""
    begin, end = markers
    text = readme.read_text()
    if begin not in text or end not in text:
        sys.exit(f"{readme}: no {begin} … {end} markers")
    readme.write_text(re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: f"{begin}\n{block}\n{end}", text,
                             flags=re.S))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="2")
    ap.add_argument("--franka-trials", type=int, default=20)
    ap.add_argument("--particle-trials", type=int, default=24)
    ap.add_argument("--family-trials", type=int, default=20)
    ap.add_argument("--only", choices=("franka", "particles", "cubby-families", "generic-families"))
    ap.add_argument("--resume", action="store_true", help="continue the studies under runs/tune_study/")
    ap.add_argument("--readme", default=str(ROOT / "README.md"), help="README to rewrite, or none")
    args = ap.parse_args()
    runs = ROOT / "runs" / "tune_study"
    runs.mkdir(parents=True, exist_ok=True)
    commit = git("rev-parse", "--short", "HEAD") + (" (uncommitted changes)" if git("status", "--porcelain") else "")
    results = ROOT / "benchmarks" / "tune_results.json"
    ctx: dict = json.loads(results.read_text()) if results.is_file() else {}
    blocks = []
    blocks_of = (((BEGIN, END), ("franka", "particles")), (CUBBY_BLOCK, ("cubby-families",)),
                 (GENERIC_BLOCK, ("generic-families",)))  # fmt: skip
    for markers, studies in blocks_of:
        todo = [name for name in studies if args.only in (None, name)]
        if not todo:
            continue
        t0 = time.perf_counter()
        date = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        lines: list[str] = []
        for name in todo:
            run = {"franka": (franka, args.franka_trials), "particles": (particles, args.particle_trials),
                   "cubby-families": (cubby_families, args.family_trials),
                   "generic-families": (generic_families, args.family_trials)}[name]  # fmt: skip
            lines += run[0](ctx, args.workers, runs, args.resume, run[1]) + [""]
        wall = time.perf_counter() - t0
        ctx[f"{'+'.join(todo)}_run"] = {"commit": commit, "date": date, "wall_s": round(wall, 1)}
        only = f" --only {todo[0]}" if len(todo) == 1 else ""
        lines.append(f"Measured by `python benchmarks/tune_study.py --workers {args.workers}{only}` on {date} at "
                     f"commit {commit} in {wall / 60:.1f} min; every number is in `benchmarks/tune_results.json`.")
        blocks.append((markers, "\n".join(lines)))
    for markers, block in blocks:
        print(block)
        if args.readme != "none":
            rewrite(Path(args.readme), markers, block)
    if args.readme != "none":
        results.write_text(json.dumps(ctx, indent=2) + "\n")


if __name__ == "__main__":
    main()
