"""``rockfrag convergence --quick`` on two settings, in real YADE, and the absorbing bed walls.

One point (limestone D = 0.5 m, h = 50 m) on the quick study's small D/4 bed, one seed, the
bed boundary (rigid or absorbing walls) and the time step (safety 0.6 or 0.3): three runs of
the impact tier. Checks the paired errors against the finest value, the verdicts against the
tolerances, the outputs, and what the absorbing walls did in their run (they took energy, never
gave it, and moved a small fraction of a grain).
"""
import json
import subprocess
import sys

import pandas as pd
import pytest

from workflows.run.rundir import read_run_json
from workflows.studies.convergence import BR_TOLERANCE, E1_TOLERANCE

pytestmark = pytest.mark.slow  # a module fixture runs the study (about a minute here)

ARGS = ["--quick", "--setting", "bed_far_field", "--setting", "timestep_safety", "--seeds", "1",
        "--workers", "2", "--no-progress"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("convergence")
    proc = subprocess.run([sys.executable, "-m", "workflows.cli", "convergence", "--out", str(d)] + ARGS,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "bed_far_field = omitted (default)" in proc.stdout
    return d


def test_paired_errors_and_verdicts(out):
    df = pd.read_csv(out / "convergence.csv")
    assert (df["status"] == "completed").all() and df["run_dir"].nunique() == 3   # the default run is shared
    assert (df["e_event_j_per_kg"] > 0).all()
    fin = df[df["is_finest"]]
    assert (fin["e_event_paired_rel_error"] == 0).all()
    doc = json.loads((out / "convergence.json").read_text())
    for kb, vals in doc["settings"].items():
        sub = df[df["knob"] == kb].set_index("value")
        finest = sub[sub["is_finest"]]["e_event_j_per_kg"].iloc[0]
        for val, x in vals.items():
            p = x["points"]["limestone_D0.5_h50"]
            err = sub.loc[str(val), "e_event_j_per_kg"] / finest - 1.0
            assert p["e1_paired_median_rel_error"] == pytest.approx(err)
            assert x["converged"] == (abs(err) <= E1_TOLERANCE
                                      and abs(p["Br_resolved_paired_mean_error"]) <= BR_TOLERANCE)
            assert p["full_range_Br_converged"] == (abs(err) <= E1_TOLERANCE
                                                    and abs(p["Br_paired_mean_error"]) <= BR_TOLERANCE)
    assert vals  # both settings reported
    for name in ("convergence.md", "convergence_e1.png", "convergence_br.png"):
        assert (out / name).stat().st_size > 0


def test_absorbing_walls_take_energy_and_stay_in_place(out):
    df = pd.read_csv(out / "convergence.csv")
    run = df[(df["knob"] == "bed_far_field") & (df["value"] == "absorbing")]["run_dir"].iloc[0]
    info = read_run_json(run)
    ff = info["summary"]["far_field"]
    ke0 = info["summary"]["energy_budget"]["initial_kinetic_j"] if "energy_budget" in info["summary"] else None
    assert ff["absorbed_j"] > 0
    if ke0:
        assert ff["absorbed_j"] < ke0
    d_grain = 0.5 / 4
    assert len(ff["walls"]) == 5
    for w in ff["walls"]:
        assert w["reaction_n"] > 0                       # the settled bed pushes on every wall
        assert abs(w["displacement_m"]) < 0.05 * d_grain
    assert 2.0 < ff["coordination"] < 7.0 and 0.3 < ff["solid_fraction"] < 0.7
