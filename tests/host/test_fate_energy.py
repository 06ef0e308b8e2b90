"""The study's report counts the replacements whose energy check failed (issue 24: the check must hold
in every ledger row of the quick study, and the report is where a reader sees it)."""
from __future__ import annotations

import json

import pandas as pd

from workflows.analysis.fate import fate_lines, fate_row, fate_summary


def _run(tmp_path, name, ok, change_rel):
    d = tmp_path / name
    d.mkdir()
    (d / "completed.json").write_text(json.dumps({"end_reason": "rest", "cut": False, "summary": {
        "energy_budget": {"residual_j": -2.0, "initial_kinetic_j": 100.0}}}))
    pd.DataFrame({"mass_kg": [1.0, 2.0], "travel_m": [0.5, 1.5], "x_m": [0.5, 1.5], "y_m": [0.0, 0.0],
                  "state": ["rest", "rest"]}).to_csv(d / "fragments.csv", index=False)
    pd.DataFrame({"checked_after_step": [1] * len(ok), "cause": ["impact"] * len(ok), "energy_ok": ok,
                  "energy_change_rel": change_rel}).to_csv(d / "ledger.csv", index=False)
    return d


def test_a_replacement_that_gains_energy_is_counted_and_printed(tmp_path):
    good = fate_row(_run(tmp_path, "good", [1, 1], [-0.2, -1e-9]), 1.0)
    bad = fate_row(_run(tmp_path, "bad", [1, 0], [-0.1, 0.03]), 1.0)
    assert (good["n_energy_check_failed"], bad["n_energy_check_failed"]) == (0, 1)
    s = fate_summary(pd.DataFrame([good, bad]))
    assert s["n_energy_check_failed"] == 1 and s["max_energy_change_rel"] == 0.03
    assert s["budget_residual_rel_range"] == [-0.02, -0.02]
    line = next(x for x in fate_lines(s) if x.startswith("energy"))
    assert "1 of 4 replacements fail the check" in line and "+0.03" in line
    assert "0 of 2 replacements fail" in next(x for x in fate_lines(fate_summary(pd.DataFrame([good])))
                                             if x.startswith("energy"))
