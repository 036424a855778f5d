"""Matplotlib figures (PNG): paths among the obstacles in one or more orthographic views (Fig. 5, 6, 7), and
speed over time with the desired speed and the damping region (Fig. 6, 8)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from fabricctl.geometry import Box  # noqa: E402

COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]
STYLES = ["-", "--", "-.", ":"]

View = tuple[int, int, str]
"""Two coordinate indices of the points and a view title, e.g. ``(0, 1, "top view")``."""
TOP: View = (0, 1, "top view")
FRONT: View = (1, 2, "front view, from the robot (looking along +x)")
_AXES = "xyz"


@dataclass
class PathGroup:
    """Paths drawn in one colour and style under one legend entry; ``failures`` the kind of each path's
    failure (``""`` for a success), written in red at its end."""

    label: str
    paths: list[np.ndarray]
    failures: list[str] = field(default_factory=list)


@dataclass
class Panel:
    """One column of a paths figure: groups of paths, circles, boxes (walls) and targets ``(name, point)``."""

    title: str
    groups: list[PathGroup] = field(default_factory=list)
    circles: list[tuple[np.ndarray, float]] = field(default_factory=list)
    boxes: list[Box] = field(default_factory=list)
    targets: list[tuple[str, np.ndarray]] = field(default_factory=list)
    tracks: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    """Moving obstacles: each one's centre ``(T, 3)`` over a run, with the tool point ``(T, 3)`` at the same times."""


def _box_outline(b: Box, i: int, j: int) -> np.ndarray:
    """The box's outline projected on coordinates ``(i, j)``: its rotated footprint seen from above, else the
    bounding rectangle of its projected corners (exact for boxes rotated about z)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    corners = (signs * 0.5 * b.size) @ b.rotation().T + b.center
    if (i, j) == (0, 1):
        return corners[[0, 2, 6, 4]][:, :2]  # the bottom face, in order
    lo, hi = corners[:, [i, j]].min(axis=0), corners[:, [i, j]].max(axis=0)
    return np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])


def paths_figure(panels: Sequence[Panel], out: Path, *, views: Sequence[View] = (TOP,), unit: str = "m") -> Path:
    """Rows are views, columns panels. Walls light grey under the paths; ``o`` marks a path's start, ``x`` its
    end (a red ``X`` and the kind of failure if it failed), a green star each target; a moving obstacle's centre
    as a dotted purple track, joined every 0.5 s by a thin line to where the tool was at that moment."""
    rows, cols = len(views), len(panels)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 4.4 * rows), squeeze=False)
    for c, panel in enumerate(panels):
        for r, (i, j, view) in enumerate(views):
            ax = axes[r, c]
            for b in panel.boxes:
                ax.add_patch(plt.Polygon(_box_outline(b, i, j), facecolor="0.55", edgecolor="0.35", lw=0.4,
                                         alpha=0.25, zorder=1))
            for centre, radius in panel.circles:
                ax.add_patch(plt.Circle((centre[i], centre[j]), radius, color="0.6", alpha=0.6, zorder=1))
            for k, g in enumerate(panel.groups):
                color, style = COLORS[k % len(COLORS)], STYLES[(k // len(COLORS)) % len(STYLES)]
                for n, p in enumerate(g.paths):
                    ax.plot(p[:, i], p[:, j], style, color=color, lw=1.2, zorder=3, label=g.label if n == 0 else None)
                    ax.plot(p[0, i], p[0, j], "o", color=color, ms=5, mfc="white", zorder=4)
                    ax.plot(p[-1, i], p[-1, j], "x", color=color, ms=6, zorder=4)
                    if n < len(g.failures) and g.failures[n]:
                        ax.plot(p[-1, i], p[-1, j], "X", color="red", mec="darkred", ms=9, zorder=5)
                        ax.annotate(g.failures[n], (p[-1, i], p[-1, j]), xytext=(5, -10), textcoords="offset points",
                                    fontsize=7, color="darkred", zorder=6)
            for track, tool in panel.tracks:
                ax.plot(track[:, i], track[:, j], ":", color="purple", lw=1.4, zorder=2)
                ax.plot(track[0, i], track[0, j], "s", color="purple", ms=4, zorder=2)
                for k in range(0, len(track), 500):  # MuJoCo steps of 1 ms
                    ax.plot([track[k, i], tool[k, i]], [track[k, j], tool[k, j]], "-", color="purple", lw=0.4,
                            alpha=0.5, zorder=2)
            for name, t in panel.targets:
                ax.plot(t[i], t[j], "*", color="green", mec="darkgreen", ms=13, zorder=5)
                if name:
                    ax.annotate(name, (t[i], t[j]), xytext=(4, 4), textcoords="offset points", fontsize=7,
                                color="darkgreen", zorder=6)
            ax.set_title(f"{panel.title}\n{view}" if rows > 1 or view != TOP[2] else panel.title, fontsize=9)
            ax.set_aspect("equal", adjustable="datalim")
            if (i, j) == (1, 2):
                ax.invert_xaxis()  # seen from the robot, +y (its left) is on the left
            ax.set_xlabel(f"{_AXES[i]} ({unit})")
            ax.set_ylabel(f"{_AXES[j]} ({unit})")
            ax.grid(alpha=0.25)
            handles, _ = ax.get_legend_handles_labels()
            handles += [
                Line2D([], [], ls="", marker="o", mfc="white", mec="0.2", label="start"),
                Line2D([], [], ls="", marker="x", color="0.2", label="end"),
                Line2D([], [], ls="", marker="*", color="green", ms=10, label="target"),
            ]
            if any(any(g.failures) for g in panel.groups):
                handles.append(Line2D([], [], ls="", marker="X", color="red", mec="darkred", label="failed"))
            if panel.boxes:
                handles.append(Patch(facecolor="0.55", alpha=0.25, label="walls"))
            ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3,
                      frameon=False)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


@dataclass
class SpeedSeries:
    """One run's speed ``v(t)``; ``v_d`` its desired speed, ``t_damp`` when it entered the damping region."""

    label: str
    t: np.ndarray
    v: np.ndarray
    v_d: float | None = None
    t_damp: float | None = None


def speed_figure(panels: Sequence[tuple[str, Sequence[SpeedSeries]]], out: Path, *,
                 ylabel: str = "speed (m/s)") -> Path:
    """One axes per ``(title, series)``: one colour and legend entry per series label, its ``v_d`` dashed in
    that colour, the damping region shaded from the label's first ``t_damp`` to the end of its runs."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5.6 * len(panels), 3.8), squeeze=False)
    for ax, (title, series) in zip(axes.flat, panels, strict=True):
        labels = list(dict.fromkeys(s.label for s in series))
        for k, label in enumerate(labels):
            color = COLORS[k % len(COLORS)]
            mine = [s for s in series if s.label == label]
            for n, s in enumerate(mine):
                ax.plot(s.t, s.v, color=color, lw=1.0, alpha=1.0 if len(mine) == 1 else 0.6,
                        label=label if n == 0 else None)
            if mine[0].v_d is not None:
                ax.axhline(mine[0].v_d, ls="--", color=color, lw=0.9)
            starts = [s.t_damp for s in mine if s.t_damp is not None]
            if starts:
                ax.axvspan(min(starts), max(s.t[-1] for s in mine), color=color, alpha=0.08, lw=0)
        extra = []
        if any(s.v_d is not None for s in series):
            extra.append(Line2D([], [], ls="--", color="0.3", lw=0.9, label="desired speed v_d"))
        if any(s.t_damp is not None for s in series):
            extra.append(Patch(facecolor="0.3", alpha=0.15, label="damping region (s_β > 0.1)"))
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + extra, fontsize=7, loc="best", framealpha=0.85)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        top = max([float(np.max(s.v)) for s in series] + [s.v_d for s in series if s.v_d is not None])
        ax.set_ylim(0.0, 1.12 * top)
        ax.grid(alpha=0.25)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
