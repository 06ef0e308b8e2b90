"""Lineage draws in real YADE (yade_scripts/draws.py, ``breakage_draws = "lineage"``): two runs that
differ only in the fragment cut-off (0.06 or 0.04 m: a piece breaks into 0 or 2, 6 or 11 pieces, and
every later draw of the one stream moves) give the same piece the same strength: the ledger's pieces of generation 1
and 2, matched across the runs by generation and mass, carry equal strengths. The same check on the
default "stream" draws finds one that differs (a 4.17 kg piece of generation 2: 0.14 against 0.67), so it tells the two apart.

A tiny breaking rockfall (limestone D = 0.3 m, h = 20 m, the block's strength set to 0.01 so that it
breaks at its first loading; a D/4 bed 2 D wide and 0.5 D deep); the runs stop at 0.03 s, after the block and
its pieces broke (0.003 to 0.03 s).
"""
import shutil

import pandas as pd
import pytest

from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

pytestmark = pytest.mark.yade
if shutil.which("yade") is None:  # pragma: no cover
    pytest.fail("yade is not installed: run bash .ci/setup", pytrace=False)

SCENE = dict(breakage_enabled=True, initial_strength=0.01, bed_size_ratio=4.0, bed_extent_factor=2.0,
             bed_depth_factor=0.5, bed_base_depth_factor=0.0, vtk_frames=1, max_time_s=0.03, end_criterion="max_time")


def _ledger(tmp, mode, cut_m):
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_draws=mode, min_fragment_size_m=cut_m, **SCENE)
    res = run_scene(spec, tmp / f"{mode}_{cut_m}", timeout_s=600)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return pd.read_csv(res.run_dir / "ledger.csv")


def _paired_strengths(a, b, rel=1e-3):
    """(strength in a, strength in b) of the broken pieces of generation >= 1 found in both runs."""
    pairs = []
    for _, r in a[a["generation"] >= 1].iterrows():
        same = b[(b["generation"] == r["generation"])
                 & ((b["parent_mass_kg"] - r["parent_mass_kg"]).abs() <= rel * r["parent_mass_kg"])]
        if len(same) == 1:
            pairs.append((r["strength"], float(same["strength"].iloc[0])))
    return pairs


@pytest.fixture(scope="module")
def ledgers(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lineage")
    return {(m, c): _ledger(tmp, m, c) for m in ("lineage", "stream") for c in (0.06, 0.04)}


def test_lineage_draws_give_the_same_piece_the_same_strength_at_another_cut_off(ledgers):
    a, b = ledgers[("lineage", 0.06)], ledgers[("lineage", 0.04)]
    assert list(a["n_fragments"]) != list(b["n_fragments"])        # the cut-off changed what the breakages made
    pairs = _paired_strengths(a, b)
    assert len(pairs) >= 3, (a, b)
    assert all(x == y for x, y in pairs), pairs


def test_the_stream_draws_fail_that_check(ledgers):
    a, b = ledgers[("stream", 0.06)], ledgers[("stream", 0.04)]
    pairs = _paired_strengths(a, b)
    assert pairs and not all(x == y for x, y in pairs), pairs
