"""Stability on stiff and extreme cases, in real YADE.

The quick subset of ``rockfrag stability``: hs_sandstone (52 GPa) D = 0.5 m from 200 m,
the time step at safety 1.0 with the overlap bound relaxed, and a deliberately unstable
time step (safety 5, beyond what the spec accepts), which the guard inside YADE must stop
and the run be recorded failed, with no result that looks valid. Plus a run that would
hang past its time limit is killed and recorded failed.
"""
import json

import pandas as pd
import pytest

from workflows.run.rundir import read_run_json
from workflows.studies.stability import CSV_COLUMNS, default_cases, run_case, run_stability

pytestmark = pytest.mark.slow  # a module fixture runs the study (about 20 s here)


STABLE_CHECKS = ("run_completed", "finite", "max_rock_speed", "energy", "mass_closure", "replacement_energy",
                 "dt_resolves_smallest_body")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("stability")
    return run_stability(out, default_cases(quick=True), workers=2, timeout_s=600, progress=None)


def _rows(result, case):
    df = pd.read_csv(result.out_dir / "stability.csv")
    return df[df["case"] == case].set_index("check")


def test_csv_has_a_row_per_case_and_check(result):
    df = pd.read_csv(result.out_dir / "stability.csv")
    assert list(df.columns) == CSV_COLUMNS
    assert set(df["case"]) == {c.name for c in default_cases(quick=True)}
    summary = json.loads((result.out_dir / "stability.json").read_text())
    assert summary["bounds"]["overlap_fraction"] == 0.05


@pytest.mark.parametrize("case", ["hs_sandstone_D0.5_h200", "dt_edge_limestone_D1_h10"])
def test_stiff_and_edge_cases_are_stable(result, case):
    r = _rows(result, case)
    for check in STABLE_CHECKS:
        assert bool(r.loc[check, "passed"]), (case, check, r.loc[check, "value"], r.loc[check, "bound"])
    assert float(r.loc["max_overlap", "value"]) < 0.25          # far from the blow-up guard, whatever the bound
    if case.startswith("hs_sandstone"):   # 52 GPa at 62.6 m/s: the overlap depth stays within its 5% bound
        assert bool(r.loc["max_overlap", "passed"]), r.loc["max_overlap", "value"]
    mon = json.loads((result.out_dir / "runs" / case / "stability_monitor.json").read_text())
    assert mon["status"] == "completed" and mon["steps_monitored"] > 100 and mon["trip"] is None
    assert mon["gravity_work_j"] > 0                            # the monitor sees gravity's work (sign right)


def test_unstable_time_step_is_stopped_by_the_guard_and_recorded_failed(result):
    case = "unstable_dt_limestone_D1_h10"
    r = _rows(result, case)
    assert bool(r.loc["guard_stopped", "passed"]) and bool(r.loc["no_valid_looking_result", "passed"])
    run_dir = result.out_dir / "runs" / case
    info = read_run_json(run_dir)
    assert info["status"] == "failed" and "SceneFailure: guard " in info["message"]
    assert not (run_dir / "completed.json").exists()
    mon = json.loads((run_dir / "stability_monitor.json").read_text())
    assert mon["status"] == "failed" and mon["safety_override"] == 5.0
    assert mon["trip"]["check"] in ("finite", "max_rock_speed", "energy", "max_overlap")
    assert mon["trip"]["message"] in info["message"]
    # the step really was beyond the spec's range: 5 x the P-wave step of the smallest body
    terms = mon["dt_terms_initial"]
    assert terms["safety"] == 5.0 and terms["dt_s"] == pytest.approx(5.0 * terms["pwave_step_s"])


def test_a_run_past_its_time_limit_is_killed_and_recorded_failed(tmp_path):
    case = next(c for c in default_cases() if c.name == "dt_edge_limestone_D1_h10")
    o = run_case(case, tmp_path, timeout_s=1.0, force=True)
    assert o["status"] == "failed" and "timed out" in o["message"]
    assert read_run_json(tmp_path / "runs" / case.name)["status"] == "failed"
    assert not (tmp_path / "runs" / case.name / "completed.json").exists()


def test_bad_input_is_refused(tmp_path):
    with pytest.raises(ValueError, match="workers"):
        run_stability(tmp_path, default_cases(quick=True), workers=0)
