"""Progress of commands that run problems, on stderr: a live bar with successes and ETA on a terminal, one line
per finished problem otherwise (logs, CI, pipes)."""

from __future__ import annotations

from collections.abc import Sequence

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from fabricctl.report.tables import log_console


def live_bar(fields: str) -> Progress:
    """A started bar on stderr: title, bar, done/total, the task's ``fields`` text, elapsed time and ETA."""
    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(fields),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=log_console,
    )
    bar.start()
    return bar


class ProblemProgress:
    """Counts finished problems (records with ``id``, ``success``, ``reason``, ``wall_s``) against a total.

    Use as a context manager, or call :meth:`start` and :meth:`stop`; :meth:`update` takes one record."""

    def __init__(self, title: str, total: int):
        self.title, self.total = title, total
        self.done = self.ok = 0
        self._progress: Progress | None = None
        self._task = None

    def __enter__(self) -> ProblemProgress:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, earlier: Sequence[dict] = (), to_run: int | None = None) -> None:
        """Begin counting; ``earlier`` are records already finished (a resumed sweep)."""
        self.done = len(earlier)
        self.ok = sum(bool(r["success"]) for r in earlier)
        to_run = self.total - self.done if to_run is None else to_run
        if earlier:
            log_console.print(f"resuming: {self.done} of {self.total} already done ({self.ok} succeeded), "
                              f"{to_run} to run")
        if not log_console.is_terminal:
            log_console.print(f"{self.title}: {to_run} problems to run", highlight=False)
            return
        self._progress = live_bar("[green]{task.fields[ok]} ok[/] [red]{task.fields[failed]} failed[/]")
        self._task = self._progress.add_task(
            self.title, total=self.total, completed=self.done, ok=self.ok, failed=self.done - self.ok
        )

    def update(self, rec: dict) -> None:
        self.done += 1
        self.ok += bool(rec["success"])
        if self._progress is not None:
            self._progress.update(self._task, advance=1, ok=self.ok, failed=self.done - self.ok)
            if not rec["success"]:
                self._progress.console.print(f"  [red]✗[/] {rec['id']}: {rec['reason']}", highlight=False)
            return
        mark = "ok" if rec["success"] else f"failed: {rec['reason']}"
        log_console.print(
            f"  [{self.done}/{self.total}] {rec['id']}: {mark} ({rec['wall_s']:.1f} s) · {self.ok} ok so far",
            highlight=False,
        )

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


class TrialProgress:
    """Progress of a tuning study on stderr: a bar of complete trials with the best objective so far (terminal), or
    one line per trial. :meth:`problem` ticks the current trial's problems on the bar."""

    def __init__(self, title: str, total: int, problems: int):
        self.title, self.total, self.problems = title, total, problems
        self.best: float | None = None
        self.best_label = "-"
        self._progress: Progress | None = None
        self._task = self._sub = None

    def start(self, done: Sequence, to_run: int) -> None:
        """``done``: the study's complete trials so far (a resumed or shared study)."""
        for t in done:
            self._note(t)
        if done:
            log_console.print(f"resuming: {len(done)} of {self.total} trials complete, best {self.best_label}")
        if not log_console.is_terminal:
            log_console.print(f"{self.title}: {to_run} trials to run, {self.problems} problems each", highlight=False)
            return
        self._progress = live_bar("{task.fields[best]}")
        self._task = self._progress.add_task(self.title, total=self.total, completed=len(done), best=self._best())
        self._sub = self._progress.add_task("  problems of this trial", total=self.problems, best="")

    def _best(self) -> str:
        return f"best J {self.best_label}"

    def _note(self, t) -> None:
        if t.value is not None and (self.best is None or t.value > self.best):
            a = t.user_attrs
            self.best = t.value
            self.best_label = f"{t.value:.4f} ({a.get('successes')}/{a.get('n')}, trial {t.number})"

    def problem(self, rec: dict) -> None:
        if self._progress is not None:
            self._progress.update(self._sub, advance=1)

    def trial(self, t) -> None:
        self._note(t)
        a = t.user_attrs
        if self._progress is not None:
            self._progress.update(self._task, advance=1, best=self._best())
            self._progress.reset(self._sub, total=self.problems)
            return
        log_console.print(
            f"  trial {t.number}: J {t.value:.4f} ({a.get('successes')}/{a.get('n')} ok) · best {self.best_label}",
            highlight=False,
        )

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
