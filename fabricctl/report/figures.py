"""Matplotlib figures (PNG): paths side by side (Fig. 7, 5, 6), speed over time (Fig. 8, 6), arm poses (Fig. 3)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


@dataclass
class Panel:
    """One axes: named groups of 2-D paths (each group one colour/style), circles and target markers."""

    title: str
    groups: dict[str, list[np.ndarray]] = field(default_factory=dict)
    circles: list[tuple[np.ndarray, float]] = field(default_factory=list)
    targets: list[np.ndarray] = field(default_factory=list)
    boxes: list = field(default_factory=list)  # scene boxes (``fabricctl.geometry.Box``), drawn from above


def paths_figure(panels: Sequence[Panel], out: Path, *, xlabel: str = "x", ylabel: str = "y") -> Path:
    n = len(panels)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    styles = ["-", "--", ":", "-."]
    for ax, panel in zip(axes.flat, panels, strict=False):
        for k, (label, paths) in enumerate(panel.groups.items()):
            for i, p in enumerate(paths):
                ax.plot(
                    p[:, 0],
                    p[:, 1],
                    styles[k % 4],
                    color=COLORS[k % len(COLORS)],
                    lw=1.0,
                    label=label if i == 0 else None,
                )
        for c, r in panel.circles:
            ax.add_patch(plt.Circle(c[:2], r, color="0.6", alpha=0.6))
        for b in panel.boxes:
            corners = np.array([[sx, sy, 0.0] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]) * 0.5 * b.size
            ax.add_patch(plt.Polygon((corners @ b.rotation().T + b.center)[:, :2], color="0.45", alpha=0.35))
        for t in panel.targets:
            ax.plot(t[0], t[1], "*", color="green", ms=12)
        ax.set_title(panel.title, fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if panel.groups:
            ax.legend(fontsize=8, loc="best")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def speed_figure(
    panels: Sequence[tuple[str, list[tuple[np.ndarray, np.ndarray]]]],
    out: Path,
    *,
    desired: Sequence[float | None] = (),
    ylabel: str = "speed",
) -> Path:
    """One axes per (title, [(t, speed), ...]); a dashed line at each panel's desired speed."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 3.4), squeeze=False)
    for k, (ax, (title, series)) in enumerate(zip(axes.flat, panels, strict=True)):
        for i, (t, v) in enumerate(series):
            ax.plot(t, v, color=COLORS[i % len(COLORS)], lw=0.8)
        if k < len(desired) and desired[k] is not None:
            ax.axhline(desired[k], ls="--", color="k", lw=0.8)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
