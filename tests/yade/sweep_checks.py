"""Shared checks of the sweep tests (not a test module)."""
from __future__ import annotations

import pandas as pd

EXACT = ["id", "parent_id", "generation", "volume_m3", "mass_kg", "d_eq_m"]


def assert_same_run(a, b):
    """Two run directories of the same point hold the same run (see the module docstring)."""
    for f in ("params.json", "scene.py"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    fa, fb = pd.read_csv(a / "fragments.csv"), pd.read_csv(b / "fragments.csv")
    assert list(fa.columns) == list(fb.columns)
    pd.testing.assert_frame_equal(fa[EXACT], fb[EXACT])
    rest = [c for c in fa.columns if c not in EXACT]
    pd.testing.assert_frame_equal(fa[rest], fb[rest], check_exact=False, rtol=5e-2, atol=1e-3)
    ea, eb = pd.read_csv(a / "energy.csv"), pd.read_csv(b / "energy.csv")
    assert ea.shape == eb.shape
    pd.testing.assert_series_equal(ea.iloc[0], eb.iloc[0], check_exact=False, rtol=1e-9)
