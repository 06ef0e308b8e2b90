"""The multi-trial drop-weight campaign (yade_scripts/drop_weight_campaign.py) in real YADE.

Two trials share one YADE process (O.reset() between them); each must give the same
outcome as a single run of the same spec through workflows.runner (the generated
scene.py): same breakage decision, t10 and fragment count, event energy to 1e-5. This checks
that nothing leaks from one trial into the next and that the campaign builds the
scene as scene.py does.
"""
import json

import numpy as np
import pandas as pd
import pytest

from workflows import calibration as cal
from workflows.runner import run_scene

pytestmark = pytest.mark.yade


def test_campaign_trials_match_single_runs(tmp_path):
    # limestone, d = 50 mm at 1.0 and 1.46 m/s (model Pb 0.48 and 0.87): one break likely
    plan = cal.CampaignPlan(["limestone"], [0.05], np.array([1.0, 1.4636]), 1, 7).table()
    plan, results, frags, fines, outcomes = cal.run_campaign_trials(plan, tmp_path / "camp", workers=1,
                                                                   timeout_s=600)
    assert len(outcomes) == 1 and outcomes[0]["ok"], outcomes   # both trials in ONE process
    assert len(results) == 2
    specs = cal.trial_specs(plan)
    for spec, key in zip(specs, plan["key"]):
        single = run_scene(spec, tmp_path / f"single_{key}", timeout_s=600)
        assert single.status == "completed", single.message
        row = results.set_index("key").loc[key]
        brk = json.loads((single.run_dir / "breakage.json").read_text())
        ev = pd.read_csv(single.run_dir / "events.csv")
        assert bool(row["broke"]) == (brk["n_breakages"] > 0)
        assert int(row["n_fragments"]) == brk["n_rock_bodies"]
        # same physics; the largest event energy agrees to 1e-6 relative or better (seen: 8e-7 on a
        # 0.045 J/kg resting contact closed at the time limit; exact for impact events)
        assert row["event_specific_energy_j_per_kg"] == pytest.approx(
            ev.loc[ev["generation"] == 0, "specific_energy_j_per_kg"].max(), rel=1e-5)
        if brk["n_breakages"]:
            led = pd.read_csv(single.run_dir / "ledger.csv")
            assert row["t10"] == pytest.approx(led["t10"].iloc[0], rel=1e-9)
        n_keyed = int((frags["key"] == key).sum())
        assert n_keyed == int(row["n_fragments"])
    # a second call resumes: nothing is run again
    _, results2, _, _, outcomes2 = cal.run_campaign_trials(plan, tmp_path / "camp", workers=1, timeout_s=600)
    assert outcomes2 == [] and len(results2) == 2
