"""``rockfrag accuracy --quick`` on a reduced ladder, in real YADE.

One reference scene (limestone D = 1 m, h = 10 m), two knobs (time-step safety, far-field
bed fixed or omitted), two seeds at the reference: 4 runs through the sweep driver (2
workers). Checks the table, the noise floor, the errors against the finest setting, the
recommendation, the figure, and that running again runs nothing (resume).
"""
import json
import subprocess
import sys

import pandas as pd
import pytest

from workflows.studies.accuracy import CSV_COLUMNS, quick_study, restrict, run_accuracy
from workflows.run.rundir import read_run_json

pytestmark = pytest.mark.slow  # a module fixture runs the study (about 20 s here)


ARGS = ["--quick", "--scene", "limestone_D1_h10", "--knob", "timestep_safety", "--knob", "bed_far_field",
        "--seeds-reference", "2", "--workers", "2", "--no-progress"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("accuracy")
    proc = subprocess.run([sys.executable, "-m", "workflows.cli", "accuracy", "--out", str(d)] + ARGS,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "noise floor limestone_D1_h10" in proc.stdout
    return d


def test_table_has_one_row_per_scene_knob_value_replicate(out):
    df = pd.read_csv(out / "accuracy.csv")
    assert list(df.columns) == CSV_COLUMNS
    assert len(df) == 6 and set(df["knob"]) == {"timestep_safety", "bed_far_field"}
    assert (df["status"] == "completed").all()
    ref = df[df["is_reference"]]
    # the reference setting is shared by both ladders: run once
    assert ref.groupby("seed")["run_dir"].nunique().eq(1).all() and df["run_dir"].nunique() == 4
    assert (df["Br"] >= 0).all() and (df["steps"] > 0).all() and (df["wall_s"] > 0).all()
    assert (df["mass_closure_rel"].abs() < 1e-9).all()
    fin = df[df["is_finest"]]
    assert (fin["Br_error"] == 0).all()                       # error against itself
    assert (fin["Br_paired_error"] == 0).all()                # paired with itself (same seed)
    # the first block's event energy is measured in every run (the block always touches the bed)
    assert (df["e_event_j_per_kg"] > 0).all() and (df["e_min_j_per_kg"] > 0).all()
    s1 = df[(df["knob"] == "bed_far_field") & (df["seed"] == 1)].set_index("value")
    assert s1.loc["omitted", "e_event_paired_rel_error"] == pytest.approx(
        s1.loc["omitted", "e_event_j_per_kg"] / s1.loc["fixed", "e_event_j_per_kg"] - 1.0)
    r = df[(df["knob"] == "timestep_safety") & (df["seed"] == 1)].set_index("value")
    assert r.loc["0.3", "Br_error"] == pytest.approx(r.loc["0.3", "Br"] - r.loc["0.15", "Br"])
    dt = {v: read_run_json(r.loc[v, "run_dir"])["timestep"]["dt_s"] for v in ("0.3", "0.15")}
    assert dt["0.15"] == pytest.approx(0.5 * dt["0.3"], rel=1e-6)   # the knob did set the time step


def test_noise_floor_and_recommendation(out):
    doc = json.loads((out / "accuracy.json").read_text())
    nf = doc["noise_floor"]["limestone_D1_h10"]
    assert nf["n"] == 2 and nf["Br_std"] is not None and nf["Br_std"] >= 0
    rec = doc["recommended"]
    assert rec["timestep_safety"]["value"] in ("0.3", "0.15")
    assert rec["bed_far_field"]["value"] in ("omitted", "fixed")
    assert any(line.startswith("bed_far_field = omitted") for line in doc["bed_parts"])
    for kb, vals in doc["knobs"].items():
        for val, v in vals.items():
            if v["is_finest"]:
                assert v["worst_abs_Br_error"] == 0.0 and v["mean_cost_vs_finest"] == pytest.approx(1.0)


def test_figure_is_written(out):
    png = (out / "accuracy.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    md = (out / "accuracy.md").read_text()
    assert "| limestone_D1_h10 | 2 |" in md and "## Every run" in md and md.count("| completed |") == 4


def test_running_again_runs_nothing(out):
    study = restrict(quick_study(), ["limestone_D1_h10"], ["timestep_safety", "bed_far_field"], 2)
    before = (out / "accuracy.csv").read_text()
    res = run_accuracy(out, study, progress=False)
    sr = res.sweep_result
    # nothing is re-run; a run whose whole block went to fines is "invalid" for the sweep's
    # state rules (fragments.csv without a body) but completed for the runner, and measured here
    assert sr.ran == [] and len(sr.already_completed) + len(sr.skipped_failed) == 4
    assert all("no body" in msg or "invalid" in msg for _, msg in sr.skipped_failed)
    assert (out / "accuracy.csv").read_text() == before
