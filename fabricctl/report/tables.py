"""Terminal tables (rich): results on stdout (``console``), progress and logs on stderr (``log_console``)."""

from __future__ import annotations

import sys

from rich.console import Console
from rich.table import Table

from fabricctl.sim.runner import RunResult

console = Console(width=None if sys.stdout.isatty() else 150)
log_console = Console(stderr=True, width=None if sys.stderr.isatty() else 150)


def results_table(title: str, results: list[RunResult]) -> Table:
    table = Table(title=title, title_justify="left")
    table.add_column("problem")
    table.add_column("result")
    table.add_column("time (s)", justify="right")
    table.add_column("final error (m)", justify="right")
    table.add_column("min clearance (m)", justify="right")
    table.add_column("path length (m)", justify="right")
    table.add_column("reason")
    for r in results:
        table.add_row(
            r.id,
            "[green]success[/]" if r.success else "[red]failure[/]",
            f"{r.duration_s:.2f}",
            f"{r.final_error:.4f}",
            "-" if r.min_clearance is None else f"{r.min_clearance:.4f}",
            f"{r.path_length:.3f}",
            r.reason,
        )
    ok = sum(r.success for r in results)
    table.caption = f"{ok}/{len(results)} succeeded ({100.0 * ok / max(1, len(results)):.1f} %)"
    return table


def _num(x: float | None, fmt: str = ".3f") -> str:
    return "-" if x is None else format(x, fmt)


def compare_table(doc: dict) -> Table:
    """``fabricctl compare``: per behaviour and execution setting, success and cruise-phase speed; the mean
    off-diagonal path consistency across the behaviour's settings (in configuration space)."""
    t = Table(title=f"compare · {doc['scene']}", title_justify="left",
              caption=f"cruise phase: from 1 s until {doc['cruise_until_distance']:.2f} from the end")
    for col in ("behaviour", "execution", "success", "cruise speed", "cruise std", "90 % of v_d at (s)",
                "consistency"):
        t.add_column(col, justify="left" if col in ("behaviour", "execution") else "right")
    for e in doc["behaviors"]:
        for k, r in enumerate(e["runs"]):
            s = r["speed"]
            t.add_row(
                e["name"] if k == 0 else "",
                r["execution"],
                f"{round(r['success_rate'] * r['n'])}/{r['n']}",
                _num(s["cruise_mean"]),
                _num(s["cruise_std"]),
                _num(s.get("rise_time_90"), ".2f"),
                f"{e['consistency']['mean_offdiagonal']:.4f}" if "consistency" in e and k == 0 else "",
            )
    return t


def consistency_tables(doc: dict) -> list[Table]:
    """``fabricctl consistency``: per behaviour, the table of arc-length integrals and the peak speeds."""
    out = []
    n = len(doc["targets"])
    for b in doc["behaviors"]:
        ok = sum(sum(v) for v in b["success"].values())
        t = Table(title=f"{b['name']}: L(path = row, reference = column), mean over {n} targets", title_justify="left",
                  caption=f"arc-length integrals in configuration space (not symmetrised); mean off-diagonal "
                  f"{b['mean_offdiagonal']:.4f}; {ok}/{n * len(doc['speeds'])} runs succeeded")
        t.add_column("v_d (m/s)")
        for v in doc["speeds"]:
            t.add_column(f"{v:g}", justify="right")
        t.add_column("peak speed mean (min–max)", justify="right")
        for v, row in zip(doc["speeds"], b["table"], strict=True):
            peaks = b["achieved_speed"][f"{v:g}"]
            t.add_row(f"{v:g}", *(f"{x:.4f}" for x in row),
                      f"{sum(peaks) / len(peaks):.3f} ({min(peaks):.3f}–{max(peaks):.3f})")
        out.append(t)
    return out
