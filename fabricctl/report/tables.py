"""Terminal tables (rich), printed to stderr so stdout stays machine-readable."""

from __future__ import annotations

import sys

from rich.console import Console
from rich.table import Table

from fabricctl.sim.runner import RunResult

console = Console(stderr=True, width=None if sys.stderr.isatty() else 150)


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
