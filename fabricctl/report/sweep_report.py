"""Terminal output of a sweep (stderr): a progress bar with successes and ETA, and the summary tables —
success rate, failures grouped by the kind of their reason, slowest problems."""

from __future__ import annotations

from collections.abc import Sequence

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from fabricctl.experiments.sweep import reason_kind
from fabricctl.report.tables import console


class SweepProgress:
    """A live bar on a terminal; one line per finished problem otherwise (logs, CI)."""

    def __init__(self, title: str, total: int):
        self.title, self.total = title, total
        self.done = self.ok = 0
        self.live = console.is_terminal
        self._progress: Progress | None = None
        self._task = None

    def start(self, earlier: Sequence[dict], to_run: int) -> None:
        self.done = len(earlier)
        self.ok = sum(bool(r["success"]) for r in earlier)
        if earlier:
            console.print(f"resuming: {self.done} of {self.total} already done ({self.ok} succeeded), {to_run} to run")
        if not self.live:
            console.print(f"{self.title}: {to_run} problems to run")
            return
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("[green]{task.fields[ok]} ok[/] [red]{task.fields[failed]} failed[/]"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            transient=False,
        )
        self._progress.start()
        self._task = self._progress.add_task(
            self.title, total=self.total, completed=self.done, ok=self.ok, failed=self.done - self.ok
        )

    def update(self, rec: dict) -> None:
        self.done += 1
        self.ok += bool(rec["success"])
        mark = "ok" if rec["success"] else f"failed: {rec['reason']}"
        if self._progress is not None:
            self._progress.update(self._task, advance=1, ok=self.ok, failed=self.done - self.ok)
            if not rec["success"]:
                self._progress.console.print(f"  [red]✗[/] {rec['id']}: {rec['reason']}")
        else:
            console.print(
                f"  [{self.done}/{self.total}] {rec['id']}: {mark} ({rec['wall_s']:.1f} s) · {self.ok} ok so far",
                highlight=False,
            )

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def summary_tables(doc: dict, title: str | None = None, slowest: int = 5) -> list[Table]:
    recs = doc["problems"]
    n, ok = len(recs), sum(bool(r["success"]) for r in recs)
    head = Table(title=f"sweep · {title or doc['split']}", title_justify="left", show_header=False)
    head.add_column("")
    head.add_column("")
    head.add_row("scene", doc["scene"])
    head.add_row("behaviour", doc["behavior"])
    head.add_row("success", f"{ok}/{n} ({100.0 * ok / max(1, n):.1f} %)")
    if doc.get("n_total", n) != n:
        head.add_row("finished", f"{n} of {doc['n_total']}" + (" (interrupted)" if doc.get("interrupted") else ""))
    if doc.get("resumed"):
        head.add_row("from earlier run", str(doc["resumed"]))
    w = doc.get("workers")
    how = doc.get("backend", "") + ("" if not w else f", {w} worker" + ("s" if w > 1 else ""))
    head.add_row("wall time", f"{doc['wall_s']:.1f} s ({how})")
    tables = [head]

    groups: dict[str, list[dict]] = {}
    for r in recs:
        if not r["success"]:
            groups.setdefault(reason_kind(r["reason"]), []).append(r)
    if groups:
        t = Table(title="failures by reason", title_justify="left")
        t.add_column("kind")
        t.add_column("n", justify="right")
        t.add_column("problems")
        t.add_column("first reason")
        for kind, rs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
            ids = ", ".join(r["id"] for r in rs[:4]) + (f", … (+{len(rs) - 4})" if len(rs) > 4 else "")
            t.add_row(kind, str(len(rs)), ids, rs[0]["reason"])
        tables.append(t)

    if recs:
        t = Table(title="slowest problems (wall time)", title_justify="left")
        for col, just in (("problem", "left"), ("wall (s)", "right"), ("sim time (s)", "right"), ("result", "left")):
            t.add_column(col, justify=just)
        for r in sorted(recs, key=lambda r: -(r.get("wall_s") or 0.0))[:slowest]:
            sim = "-" if r.get("duration_s") is None else f"{r['duration_s']:.2f}"
            res = "[green]success[/]" if r["success"] else f"[red]{reason_kind(r['reason'])}[/]"
            t.add_row(r["id"], f"{r['wall_s']:.2f}", sim, res)
        tables.append(t)
    return tables
