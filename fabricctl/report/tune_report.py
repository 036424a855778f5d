"""A tuning study's report: the table of its best trials, the hold-out table, and ``tune.png`` (the optimisation
history and the parameters' importances, Optuna's fANOVA estimate)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from rich.table import Table  # noqa: E402


def _num(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def best_trials_table(doc: dict, top: int = 5) -> Table:
    names = [p["keypath"] for p in doc["params"]]
    t = Table(title=f"tune · {doc['study']} · best trials on {doc['split']} ({doc['n_problems']} problems)",
              title_justify="left",
              caption=f"{doc['complete_trials']} complete trials; J = S + (1 − T̄/D + min(c̄/c₀, 1))/(4n)")
    for col in ("trial", "J", "success", "T̄ (s)", "c̄ (m)", *names):
        t.add_column(col, justify="left" if col == "trial" else "right")
    for r in doc["best_trials"][:top]:
        label = f"{r['trial']}" + (" (input)" if r["start"] else "")
        t.add_row(label, f"{r['objective']:.4f}", f"{r['successes']}/{r['n']}", _num(r["mean_time_s"], ".2f"),
                  _num(r["mean_clearance_m"], ".3f"), *(f"{r['params'][k]:.4g}" for k in names))
    return t


def holdout_table(doc: dict) -> Table:
    """The best trial on each tuning split beside each held-out split swept with the overlay."""
    t = Table(title=f"tuning worlds and held-out worlds · {doc['overlay']}", title_justify="left")
    for col in ("split", "success", "rate", "failures", "shared with tuning split"):
        t.add_column(col, justify="left" if col in ("split", "failures") else "right")
    for name, (ok, frail, n) in ((doc.get("best") or {}).get("by_split") or {}).items():
        t.add_row(f"{name} (tuned on)", f"{ok}/{n}", f"{100 * ok / n:.1f} %", f"{frail} fragile", "-")
    for h in doc["holdout"]:
        fails = ", ".join(f"{k} {v}" for k, v in h["failures"].items()) or "none"
        t.add_row(f"{h['split']} (held out)", f"{h['successes']}/{h['n']}", f"{100 * h['success_rate']:.1f} %",
                  fails, str(h["shared_with_tuning"]))
    return t


def study_figure(trials: Sequence, importances: dict[str, float] | None, path: Path, title: str) -> Path:
    """Left: each complete trial's J and the best so far; right: the parameters' importances (if computable)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    xs = [t.number for t in trials]
    ys = [t.value for t in trials]
    best, run = [], float("-inf")
    for y in ys:
        run = max(run, y)
        best.append(run)
    a.plot(xs, ys, "o", ms=4, color="tab:blue", label="trial J")
    a.step(xs, best, where="post", color="tab:red", label="best so far")
    a.set_xlabel("trial")
    a.xaxis.set_major_locator(MaxNLocator(integer=True))
    a.ticklabel_format(axis="y", useOffset=False)
    a.set_ylabel("J (success rate + tie-break)")
    a.set_title("optimisation history")
    a.legend(loc="lower right")
    a.grid(alpha=0.3)
    if importances:
        names = list(importances)[::-1]
        b.barh(names, [importances[k] for k in names], color="tab:green")
        b.set_xlabel("importance (fANOVA)")
    else:
        b.text(0.5, 0.5, "importances need more trials\nwith different J", ha="center", va="center")
        b.set_axis_off()
    b.set_title("parameter importances")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
