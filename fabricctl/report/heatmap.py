"""The start × target success matrix of a cubby sweep, as a heat-map PNG (matplotlib, headless).

Cell ``(i, j)``: the fraction of problems from cubby ``i`` to cubby ``j`` that succeeded — over every base offset
of the split (a perturbed split has several problems a cell). Cells without a problem are grey.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def success_matrix(records: Sequence[dict], cubbies: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """``(successes, counts)``, both ``len(cubbies) × len(cubbies)``, rows = start cubby, columns = target."""
    index = {c: i for i, c in enumerate(cubbies)}
    ok = np.zeros((len(cubbies), len(cubbies)), dtype=int)
    n = np.zeros_like(ok)
    for r in records:
        a, b = r.get("start_cubby"), r.get("goal_cubby")
        if a in index and b in index:
            n[index[a], index[b]] += 1
            ok[index[a], index[b]] += bool(r["success"])
    return ok, n


def success_matrix_figure(records: Sequence[dict], cubbies: Sequence[str], path: Path, title: str = "") -> Path:
    ok, n = success_matrix(records, cubbies)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, ok / np.maximum(n, 1), np.nan)
    size = 1.6 + 0.55 * len(cubbies)
    fig, ax = plt.subplots(figsize=(size + 1.2, size), dpi=110)
    cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="#d9d9d9")
    im = ax.imshow(np.ma.masked_invalid(rate), cmap=cmap, vmin=0.0, vmax=1.0)
    many = n.max(initial=0) > 1
    for i in range(len(cubbies)):
        for j in range(len(cubbies)):
            if n[i, j]:
                text = f"{ok[i, j]}/{n[i, j]}" if many else ("✓" if ok[i, j] else "✗")
                ax.text(j, i, text, ha="center", va="center", fontsize=7 if many else 9, color="black")
    ax.set_xticks(range(len(cubbies)), cubbies, rotation=55, ha="right", fontsize=8)
    ax.set_yticks(range(len(cubbies)), cubbies, fontsize=8)
    ax.set_xlabel("target cubby")
    ax.set_ylabel("start cubby")
    total, succ = int(n.sum()), int(ok.sum())
    pct = 100.0 * succ / total if total else 0.0
    ax.set_title(f"{title}\n{succ}/{total} succeeded ({pct:.1f} %)" if title else f"{succ}/{total} ({pct:.1f} %)")
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="success rate")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
