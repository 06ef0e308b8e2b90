"""The breakage draws of a run (yade_scripts/draws.py BreakageDraws): "stream" draws what the runs made
before the option drew; "lineage" gives the k-th largest piece of a parent the same strength and the same
breakage draws whatever else the run broke, which is what pairs two runs of a fidelity ladder beyond
their first breakage (docs/convergence.md). The pairing checks are shown to fail under "stream"."""
from __future__ import annotations

import numpy as np
import pytest

from yade_scripts.draws import BREAKAGE_STREAM, BreakageDraws, run_generator
from yade_scripts.registry import RockInfo, RockRegistry

PARAMS = {"seed": 7, "draws": {"mode": "independent", "key": [11, 12]}}


def _draws(mode):
    p = {**PARAMS, "draws": {**PARAMS["draws"], "breakage": mode}}
    return BreakageDraws(p, run_generator(p, BREAKAGE_STREAM))


def _registry(masses, first_id=0):
    reg = RockRegistry()
    for k, m in enumerate(masses):
        reg.add(RockInfo(body_id=first_id + k, lithology="limestone", volume_m3=m / 2700.0, density_kg_per_m3=2700.0))
    return reg


def _first_breakage(mode, sibling_masses, noise_draws=0):
    """Strengths of a block's fragments (by mass, largest first) after the run drew ``noise_draws``
    numbers elsewhere (another body's breakage, a different cut-off's extra fines)."""
    d = _draws(mode)
    reg = _registry([100.0])
    d.name_initial(reg)
    d.for_replacement((0,)).random(noise_draws)          # the block's own breakage: more or fewer draws
    frag = _registry(sibling_masses, first_id=1)
    d.name_fragments(frag, reg[0].extra["draw_key"], frag.ids())
    return {m: frag[i].strength for i, m in zip(frag.ids(), sibling_masses)}


def test_stream_draws_what_the_runs_before_the_option_drew():
    d = _draws("stream")
    reg = _registry([1.0, 2.0, 3.0])
    d.name_initial(reg)
    expect = run_generator(PARAMS, BREAKAGE_STREAM).random(3)
    assert [reg[i].strength for i in reg.ids()] == list(expect)
    assert d.for_replacement((0,)) is d.rng


@pytest.mark.parametrize("mode, paired", [("lineage", True), ("stream", False)])
def test_the_kth_largest_piece_keeps_its_strength_when_the_run_draws_differently(mode, paired):
    # the same four largest pieces, with none or three smaller ones beside them and a different number of draws before
    a = _first_breakage(mode, [61.2, 32.7, 3.0, 2.0], noise_draws=12)
    b = _first_breakage(mode, [1.0, 32.7, 0.5, 61.2, 3.0, 0.9, 2.0], noise_draws=152)
    same = all(a[m] == b[m] for m in (61.2, 32.7, 3.0, 2.0))
    assert same is paired, (a, b)


def test_lineage_keys_follow_the_family_and_tell_generations_apart():
    d = _draws("lineage")
    assert d.child_keys((0,), [3.0, 9.0, 1.0]) == [(0, 1), (0, 0), (0, 2)]
    # a grandchild (0, 0, 0) and the parent's sibling (0, 0) draw differently, and so do a strength and a breakage
    assert d.strength((0, 0)) != d.strength((0, 0, 0))
    assert d.strength((0, 0)) != float(d.for_replacement((0, 0)).random())
    u = [d.strength((0, k)) for k in range(2000)]
    assert 0.0 <= min(u) and max(u) < 1.0 and abs(np.mean(u) - 0.5) < 0.03   # still uniform


def test_a_bad_mode_is_refused_naming_it():
    with pytest.raises(ValueError, match="params\\['draws'\\]\\['breakage'\\] must be one of .*'shuffled'"):
        _draws("shuffled")
