"""The public worlds' fixed split (``benchmarks/public_worlds.py``): a part's run imports its own problems only, so
a tuning run never simulates a held-out problem."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import public_worlds  # noqa: E402  (benchmarks/ is a directory of scripts)


def _imported(sets: dict[str, int], only: set[str] | None) -> list[str]:
    out = []
    for name, skip, limit in public_worlds._imports(list(sets), only):
        out += [f"{name}_{k:04d}" for k in (range(sets[name]) if skip is None else range(skip, skip + limit))]
    return out


def test_a_part_imports_exactly_its_own_problems():
    sets = {"two": 2, "one_a": 1, "one_b": 1, "three": 3}  # "three" gives the tuning part its 1st and 3rd problems
    parts = public_worlds.split(sets)
    assert parts["tune"] == ["two_0000", "one_a_0000", "three_0000", "three_0002"]
    for part, ids in parts.items():
        imported = _imported(sets, set(ids))
        assert sorted(imported) == sorted(ids) and len(imported) == len(set(imported)), (part, imported)
    assert public_worlds._imports(["three"], {"three_0000", "three_0002"}) == [("three", 0, 1), ("three", 2, 1)]
    assert sorted(_imported(sets, None)) == sorted(i for ids in parts.values() for i in ids)  # --part all: every set
