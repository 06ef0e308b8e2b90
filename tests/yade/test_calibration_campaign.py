"""The multi-trial drop-weight campaign (yade_scripts/drop_weight_campaign.py) in real YADE.

Two trials share one YADE process (O.reset() between them); each must give the same
outcome as a single run of the same spec through workflows.run.runner (the generated
scene.py): same breakage decision and fragment count, event energy and t10 to 1e-3
(single runs of one spec are themselves reproducible only to ~1e-9, growing over a trial). This checks
that nothing leaks from one trial into the next and that the campaign builds the
scene as scene.py does.
"""
import json

import numpy as np
import pandas as pd
import pytest

from workflows.studies import calibration as cal
from workflows.run.runner import run_scene


def _run_single(spec, run_dir, attempts=2):
    """run_scene, retried only when YADE itself died on a signal, as seen on this machine in single
    runs too (SIGABRT after ``malloc(): unaligned fastbin chunk detected``, SIGSEGV); None if it died
    every time. Any other failure (an exception in the scene, a time-out) fails the test."""
    for _ in range(attempts):
        res = run_scene(spec, run_dir, timeout_s=600, force=True)
        if res.status == "completed":
            return res
        assert res.exit_code is not None and res.exit_code < 0, res.message
    return None


@pytest.mark.slow
def test_campaign_trials_match_single_runs(tmp_path):
    # limestone, d = 50 mm at 1.0, 1.46 and 2.0 m/s: three trials in ONE process
    plan = cal.CampaignPlan(["limestone"], [0.05], np.array([1.0, 1.4636, 2.0]), 1, 7).table()
    plan, results, frags, fines, outcomes = cal.run_campaign_trials(plan, tmp_path / "camp", workers=1,
                                                                   timeout_s=900)
    assert len(outcomes) == 1 and outcomes[0]["ok"], outcomes   # one chunk (relaunched if YADE aborted)
    assert len(results) == 3
    specs = cal.trial_specs(plan)
    compared = 0
    for spec, key in zip(specs, plan["key"]):
        single = _run_single(spec, tmp_path / f"single_{key}")
        if single is None:   # YADE itself aborted twice in the single run: nothing to compare with
            continue
        compared += 1
        row = results.set_index("key").loc[key]
        brk = json.loads((single.run_dir / "breakage.json").read_text())
        ev = pd.read_csv(single.run_dir / "events.csv")
        assert bool(row["broke"]) == (brk["n_breakages"] > 0)
        assert int(row["n_fragments"]) == brk["n_rock_bodies"]
        # same physics, not bit-identical: three single runs of one spec already differ by ~1e-9
        # relative in their event energies (seen here), and the difference grows over a trial (up to
        # 2e-4 seen on a 0.13 J/kg resting contact); 1e-3 still catches any change of set-up
        assert row["event_specific_energy_j_per_kg"] == pytest.approx(
            ev.loc[ev["generation"] == 0, "specific_energy_j_per_kg"].max(), rel=1e-3)
        if brk["n_breakages"]:
            led = pd.read_csv(single.run_dir / "ledger.csv")
            assert row["t10"] == pytest.approx(led["t10"].iloc[0], rel=1e-3)
        n_keyed = int((frags["key"] == key).sum())
        assert n_keyed == int(row["n_fragments"])
    assert compared >= 2, f"only {compared} of 3 single runs completed (YADE aborts)"
    # a second call resumes: nothing is run again
    _, results2, _, _, outcomes2 = cal.run_campaign_trials(plan, tmp_path / "camp", workers=1, timeout_s=900)
    assert outcomes2 == [] and len(results2) == 3
