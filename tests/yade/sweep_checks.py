"""Shared checks of the sweep tests (not a test module)."""
from __future__ import annotations

OUTPUTS = ("fragments.csv", "energy.csv", "ledger.csv", "events.csv", "fines.csv")


def assert_same_run(a, b):
    """Two run directories of the same point hold the same run: the same inputs and the same
    bytes in every result table either has (runs repeat bit for bit: docs/scenes.md, "Repeatability")."""
    for f in ("params.json", "scene.py"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    for f in OUTPUTS:
        assert (a / f).exists() == (b / f).exists(), f
        if (a / f).exists():
            assert (a / f).read_bytes() == (b / f).read_bytes(), f
