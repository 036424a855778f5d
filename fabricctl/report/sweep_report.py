"""The summary tables of a sweep: success rate, failures grouped by the kind of their reason, slowest problems."""

from __future__ import annotations

from rich.table import Table

from fabricctl.experiments.sweep import reason_kind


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
    if "divergences" in doc:
        d = doc["divergences"]
        head.add_row("divergences", "0" if not d else f"[red]{d}[/] (each a bug: README § Divergences)")
    if doc.get("limited"):
        head.add_row("rated-limit filter", f"changed the command in {doc['limited']} runs (a world that changed "
                     "under the plan; README § Reactive worlds)")
    if o := doc.get("orientation"):
        within = ", ".join(f"{v} within {k}°" for k, v in o["within"].items())
        q = o["success_error_deg_q"]
        head.add_row("pose goals", f"{o['successes']}/{o['n']} succeeded: {within} (15°: MπNets' rule)"
                     + (f"; their error {q[0]}° median, {q[1]}° at 90 %, {q[2]}° max" if q else ""))  # fmt: skip
    tables = [head]
    if "dynamic" in doc:
        t = Table(title="reactive worlds (evadable: an evasion exists by construction)", title_justify="left")
        for col in ("problems", "n", "success", "contacts", "how they ended", "min clearance 0/5/50 % (m)"):
            t.add_column(col)
        for name, g in doc["dynamic"].items():
            pct = lambda v: "-" if v is None else f"{100 * v:.1f} %"  # noqa: E731
            ends = ", ".join(f"{k} {v}" for k, v in g["ends"].items())
            t.add_row(name, str(g["n"]), pct(g["success_rate"]), pct(g["contact_rate"]), ends,
                      " / ".join(map(str, g["min_clearance_q"] or [])))  # fmt: skip
        tables.append(t)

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
