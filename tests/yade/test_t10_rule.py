"""t10_rule "beyond_strength": the same breakage decision, a t10 from the energy beyond the body's strength.

The tiny rockfall of test_within_impact (limestone D = 0.3 m, h = 20 m, seed 1: the block
breaks; d0 pinned at 0.024 m so that a refit of data/materials.toml does not move it) run with t10_rule "pb" and "beyond_strength" (the rockfall's default): the criterion does not
depend on the rule, so the block breaks at the same step on the same energy with the same
strength; its t10 is A Pb under "pb" and A (Pb - u)/(1 - u) under "beyond_strength"
(breakage_plugin.breakage_t10).
"""
import json

import numpy as np
import pandas as pd
import pytest

from breakage_plugin import as_material
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("t10rule")
    out = {}
    for rule, u in (("pb", None), ("beyond_strength", None), ("given_0.05", 0.05), ("given_0.0501", 0.0501),
                    ("given_0.25", 0.25), ("record", 0.25)):
        spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_enabled=True, min_fragment_size_m=0.06,
                            bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, size_law_d0_m=0.024,
                            t10_rule="pb" if rule == "pb" else "beyond_strength", initial_strength=u,
                            breakage_record_only=rule == "record", event_rule="impact", end_criterion="impact_over")
        res = run_scene(spec, tmp / rule, timeout_s=600)
        # the impact_over end's guard (2 D / v) can stop a block still ploughing: the run is then "cut",
        # with every table written; these tests compare the t10 rules, not how the run ended
        assert res.status in ("completed", "cut"), (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
        out[rule] = res.run_dir
    return out


def test_a_given_initial_strength_is_the_blocks_and_decides_as_the_criterion_says(runs):
    """initial_strength (the stratified ensembles of rockfrag validate): the block's u is the given one;
    the drawn block (u = 0.015) breaks at Pb = 0.10, so u = 0.05 breaks it and u = 0.25 does not."""
    drawn = pd.read_csv(runs["beyond_strength"] / "events.csv")
    assert not drawn.strength.isin([0.05, 0.25]).any()
    broke = {}
    for u in (0.05, 0.25):
        d = runs[f"given_{u}"]
        assert json.loads((d / "params.json").read_text())["breakage"]["initial_strength"] == u
        ev = pd.read_csv(d / "events.csv")
        ev = ev[ev.generation == 0]
        assert len(ev) >= 1 and (ev.strength == u).all()
        led = pd.read_csv(d / "ledger.csv")
        broke[u] = len(led) > 0
        if broke[u]:
            assert led.iloc[0]["strength"] == u and led.iloc[0]["pb"] >= u
            assert (ev[ev.step < led.iloc[0]["step"]].pb < u).all()
        else:
            assert (ev.pb < u).all()
    assert broke == {0.05: True, 0.25: False}


def test_a_record_run_records_until_no_event_can_count_whatever_its_strength(runs):
    """A record-only run (rockfrag calibrate-field) must not end where its own strength could not break the
    block: the offline criterion needs every event that counts for some strength. Its strength 0.25 stops
    the full run at the end of the impact's first part (the block cannot break); the record run goes on and
    records the event on which the drawn block (u = 0.015) breaks, with the same energy."""
    rec = pd.read_csv(runs["record"] / "events.csv")
    brk = pd.read_csv(runs["beyond_strength"] / "ledger.csv").iloc[0]
    assert pd.read_csv(runs["record"] / "ledger.csv").empty            # nothing broke
    hit = rec[(rec.step == brk["step"]) & (rec.generation == 0)]
    assert len(hit) == 1
    assert hit.iloc[0]["specific_energy_j_per_kg"] == pytest.approx(brk["specific_energy_j_per_kg"], rel=1e-12)
    full = pd.read_csv(runs["given_0.25"] / "events.csv")
    assert full.step.max() < brk["step"]                               # the full run of u = 0.25 ended before


def test_same_decision_and_the_t10_of_each_rule(runs):
    first = {}
    for rule in ("pb", "beyond_strength"):
        d = runs[rule]
        assert json.loads((d / "params.json").read_text())["breakage"]["t10_rule"] == rule
        assert json.loads((d / "breakage.json").read_text())["t10_rule"] == rule
        first[rule] = pd.read_csv(d / "ledger.csv").iloc[0]
    a, b = first["pb"], first["beyond_strength"]
    for col in ("step", "specific_energy_j_per_kg", "pb", "strength"):
        assert a[col] == b[col], col
    A = as_material(json.loads((runs["pb"] / "params.json").read_text())["material"]).t10_max
    assert a["t10"] == pytest.approx(A * a["pb"], rel=1e-12)
    assert b["t10"] == pytest.approx(A * (b["pb"] - b["strength"]) / (1 - b["strength"]), rel=1e-12)
    assert b["t10"] < a["t10"]
    # the coarser curve, drawn from the same stream, gives no more pieces and no more fines (this
    # block's strength is low, u = 0.015: the two t10 are 0.047 and 0.054, the same fragments)
    assert b["n_fragments"] <= a["n_fragments"] and b["fines_mass_kg"] <= a["fines_mass_kg"]


def test_a_bad_t10_rule_is_refused_before_yade_starts():
    with pytest.raises(ValueError, match="t10_rule"):
        RockfallSpec("limestone", 0.3, 20.0, 1, t10_rule="tavares").validate()


def test_replicates_share_the_motion_to_the_breakage_but_not_the_progeny(runs):
    """Two given strengths that break the block on the same event (u = 0.05 and 0.0501, t10 0.2 % apart):
    the same events up to the breakage (the shape stream is the block's), but each its own breakage
    stream (yade_scripts/draws.py), so the progeny is a draw of its own; with one shared stream the two
    progenies were nearly the same cells (common random numbers at nearly the same t10)."""
    a, b = (pd.read_csv(runs[k] / "ledger.csv").iloc[0] for k in ("given_0.05", "given_0.0501"))
    assert a["step"] == b["step"] and a["specific_energy_j_per_kg"] == b["specific_energy_j_per_kg"]
    assert a["t10"] == pytest.approx(b["t10"], rel=5e-3)
    va, vb = (pd.read_csv(runs[k] / "fragments.csv").query("generation == 1").volume_m3.sort_values().to_numpy()
              for k in ("given_0.05", "given_0.0501"))
    assert va.size != vb.size or not np.allclose(va, vb, rtol=0.05)
