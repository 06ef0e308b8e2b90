"""event_rule "impact_within": a block breaks within its open impact once the loading work so far breaks it.

The same tiny rockfall (limestone D = 0.3 m, h = 20 m, seed 1: the block breaks under both
rules) run with "impact" and with "impact_within": with the same seed the block has the same
strength and the same motion until it breaks, so under "impact_within" it breaks earlier, on
less loading work (the work only grows during an impact), at the first sample where that
work passes its strength, and its fragments are then simulated for the rest of the run.
"""
import json

import pandas as pd
import pytest

from breakage_plugin import as_material
from breakage_plugin.criterion import size_law_of, stressing_outcome
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec


def _run(tmp_path, rule):
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_enabled=True, min_fragment_size_m=0.06,
                        bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, event_rule=rule,
                        t10_rule="pb", end_criterion="impact_over")
    res = run_scene(spec, tmp_path / rule, timeout_s=600)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return res.run_dir


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("within")
    return {rule: _run(tmp, rule) for rule in ("impact", "impact_within")}


def test_the_block_breaks_earlier_on_less_work_and_its_fragments_move_on(runs):
    first = {}
    for rule, d in runs.items():
        led = pd.read_csv(d / "ledger.csv")
        assert len(led) >= 1 and led["generation"].iloc[0] == 0, rule
        first[rule] = led.iloc[0]
        assert json.loads((d / "breakage.json").read_text())["event_rule"] == rule
    late, early = first["impact"], first["impact_within"]
    assert early["strength"] == late["strength"]                     # same seed, same block
    assert early["step"] < late["step"]
    assert early["specific_energy_j_per_kg"] < late["specific_energy_j_per_kg"]
    steps = json.loads((runs["impact_within"] / "run.json").read_text())["steps"]
    assert steps - early["step"] > 50                                  # the fragments are simulated


def test_the_breaking_energy_passes_the_strength_by_the_criterion_and_is_below_the_whole_impact(runs):
    """The breaking event (events.csv) breaks the block by the criterion recomputed here, with
    less energy than the impact rule's whole impact stored."""
    d = runs["impact_within"]
    params = json.loads((d / "params.json").read_text())
    mat = as_material(params["material"])
    law = size_law_of(params["breakage"]["size_law"], mat)
    ev = pd.read_csv(d / "events.csv")
    row = ev[ev["broke"] == 1].iloc[0]
    assert row["pb"] >= row["strength"]
    out = stressing_outcome(row["e_damage_before_j_per_kg"], row["specific_energy_j_per_kg"], row["d_m"],
                            row["strength"], mat, law)
    assert out.broke
    late = pd.read_csv(runs["impact"] / "events.csv")
    assert row["specific_energy_j_per_kg"] < late[late["broke"] == 1].iloc[0]["specific_energy_j_per_kg"]
