"""Rockfall runs in real LIGGGHTS through the host's commands: a breaking run (mass exact, energy not
increased at a replacement, the run directory the analysis reads), a sweep with engine = "liggghts",
and the same run on two MPI processes."""
from __future__ import annotations

import csv
import json

import numpy as np
import pandas as pd
import pytest

from workflows.analysis.analyze import analyze_run
from workflows.analysis.reading import read_fragments
from workflows.cli.main import main as rockfrag
from workflows.run.rundir import check_outputs, read_run_json
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

QUICK = dict(bed_size_ratio=4.0, bed_extent_factor=4.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, min_fragment_size_m=0.1)


def test_breaking_run_keeps_mass_and_never_adds_energy(tmp_path):
    spec = RockfallSpec("limestone", 0.5, 60.0, 1, breakage_enabled=True, max_time_s=0.012, end_criterion="max_time",
                        engine="liggghts", **QUICK)
    res = run_scene(spec, tmp_path / "run")
    assert res.status == "completed", res.message
    info = read_run_json(res.run_dir)
    assert info["engine"] == "liggghts" and info["engine_version"].startswith("LIGGGHTS-PUBLIC 3.8")
    assert check_outputs(res.run_dir) is None
    done = json.loads((res.run_dir / "completed.json").read_text())
    assert abs(done["mass_balance"]["rel"]) <= 1e-9
    rows = list(csv.DictReader(open(res.run_dir / "ledger.csv")))
    assert rows, "the 0.5 m block from 60 m breaks (E1 about 38 J/kg against Emin 4.5 J/kg)"
    for r in rows:
        # kinetic + potential + elastic one step later (fines included) against the parent's (ledger.energy_check)
        assert int(r["energy_ok"]) == 1, r
        assert abs(float(r["fragments_mass_kg"]) + float(r["fines_mass_kg"]) - float(r["parent_mass_kg"])) \
            <= 1e-9 * float(r["parent_mass_kg"])
    frag = pd.read_csv(res.run_dir / "fragments.csv")
    # every piece made that did not break again is a body at the end (pieces break again under the
    # default rule: the block breaks during its loading, its pieces are loaded on)
    made = sum(int(r["n_fragments"]) for r in rows)
    again = sum(1 for r in rows if int(r["generation"]) >= 1)
    assert len(frag) == made - again and (frag["generation"] >= 1).all()
    row, _ = analyze_run(res.run_dir)                       # the analysis reads it unchanged
    assert 0.0 < row["Br"] <= 1.0 and row["n_fragments"] == len(frag)
    vtk = read_fragments(res.run_dir / "vtk" / "rocks.pvd")    # the last VTK frame: the same bodies
    assert sorted(vtk["id"]) == sorted(frag["id"])
    assert np.allclose(sorted(vtk["volume_m3"]), sorted(frag["volume_m3"]), rtol=1e-12)
    # fragments.csv as the YADE scenes write it: each piece's state and its travel from the first contact
    from yade_scripts.fragment_table import FRAGMENT_COLUMNS, FRAGMENT_STATES
    assert tuple(frag.columns) == FRAGMENT_COLUMNS and set(frag["state"]) <= set(FRAGMENT_STATES)
    x0, y0, _ = done["summary"]["first_contact_xyz_m"]
    assert np.allclose(frag["travel_m"], np.hypot(frag["x_m"] - x0, frag["y_m"] - y0), rtol=1e-12)
    assert (frag.loc[frag["state"] != "left_domain", ["x_m", "y_m"]].abs() <= 1.0).all().all()   # inside the 2 m bed


def test_families_are_refined_once_their_stressing_is_over_as_in_yade(tmp_path):
    """Under the default rules (a body breaks during its loading, t10 rule "stressing") the fineness
    follows the whole stressing: the block's family of fragments is refined with one common t10'
    once it is over (yade_scripts/breakage/refining.py, shared with the YADE scenes). A LIGGGHTS
    driver without families (as before) writes no families.csv row and no refinement."""
    spec = RockfallSpec("limestone", 1.0, 16.5, 1, breakage_enabled=True, max_time_s=0.031, end_criterion="max_time",
                        engine="liggghts", **QUICK)
    res = run_scene(spec, tmp_path / "run")
    assert res.status == "completed", res.message
    assert json.loads((res.run_dir / "params.json").read_text())["breakage"]["t10_rule"] == "stressing"
    fams = pd.read_csv(res.run_dir / "families.csv")
    ledger = pd.read_csv(res.run_dir / "ledger.csv")
    assert len(fams) >= 1
    first = ledger.iloc[0]
    root = fams[fams["family_root"] == first["parent_id"]].iloc[0]     # the block's own family
    assert first["cause"] == "strength" and first["family_root"] == first["parent_id"]
    # the whole stressing holds at least the work that broke the block (Ecum, Eq. 7: beyond Emin), so its
    # target is no finer
    assert root["family_e_cum_j_per_kg"] >= first["e_damage_before_j_per_kg"] + first["e_excess_j_per_kg"] - 1e-12
    assert root["family_target_t10"] >= first["t10"]
    refined = ledger[ledger["cause"] == "refinement"]
    assert len(refined) >= 1, "this block's family (2 members at the end) is refined: t10' about 0.08"
    assert (refined["family_root"] == first["parent_id"]).all()
    assert np.allclose(refined["t10"], root["refinement_t10"], rtol=0, atol=0)
    assert (refined["energy_ok"] == 1).all()
    assert json.loads((res.run_dir / "breakage.json").read_text())["n_families"] == len(fams)


def test_sweep_with_engine_liggghts_gives_run_directories_the_analysis_reads(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nscene = "rockfall"\nlithologies = ["limestone"]\ntimeout_s = 600\n'
                     '[grid]\nblock_size_m = [0.5]\nheight_m = [4.0]\n[replicates]\nseeds = [1]\n'
                     '[fidelity]\nengine = "liggghts"\nbreakage_enabled = true\nbed_size_ratio = 4.0\n'
                     'bed_extent_factor = 4.0\nbed_depth_factor = 0.5\nbed_base_depth_factor = 0.0\nmax_time_s = 0.01\n')
    assert rockfrag(["sweep", str(sweep), "--out", str(tmp_path / "sw"), "--workers", "1", "--no-progress",
                     "--no-figures"]) == 0
    (run,) = list((tmp_path / "sw" / "runs").iterdir())
    assert read_run_json(run)["engine"] == "liggghts" and check_outputs(run) is None
    assert rockfrag(["analyze", str(tmp_path / "sw"), "--out", str(tmp_path / "an")]) == 0
    b = pd.read_csv(tmp_path / "an" / "breakage.csv")
    assert len(b) == 1 and b["Br"].iloc[0] == pytest.approx(0.0)      # 4 m: the block does not break
    assert rockfrag(["render", str(run), "--pictures", "--quiet"]) == 0     # the pictures read it unchanged
    assert all((run / "figures" / f"{name}.png").stat().st_size > 10_000 for name in ("initial", "final"))


def test_two_mpi_processes_run_the_same_scene(tmp_path):
    spec = RockfallSpec("limestone", 0.5, 60.0, 1, breakage_enabled=True, max_time_s=0.002, end_criterion="max_time",
                        engine="liggghts", **QUICK)
    one = run_scene(spec, tmp_path / "np1", threads=1)
    two = run_scene(spec, tmp_path / "np2", threads=2)
    assert one.status == two.status == "completed", (one.message, two.message)
    assert json.loads((two.run_dir / "completed.json").read_text())["versions"]["mpi_processes"] == 2
    a, b = pd.read_csv(one.run_dir / "energy.csv"), pd.read_csv(two.run_dir / "energy.csv")
    assert list(a["step"]) == list(b["step"])
    for col in ("ke_rock_j", "pe_rock_j", "ke_bed_j", "elastic_rock_contacts_j"):
        assert np.allclose(a[col], b[col], rtol=1e-6, atol=1e-9 * a["ke_rock_j"].iloc[0]), col


def test_drop_weight_in_liggghts_breaks_the_particle_and_the_ball_rebounds(tmp_path):
    from workflows.scene.specs import DropWeightSpec

    # pieces of at least 8 mm (the default, 2 mm, makes ~120 bodies at the new default of breaking
    # during the loading, and LIGGGHTS-PUBLIC's multisphere bodies then cost ~20 min here)
    spec = DropWeightSpec("limestone", 0.02, 2.5, 1, breakage_enabled=True, engine="liggghts",
                          min_fragment_size_m=0.008)
    res = run_scene(spec, tmp_path / "dw")
    assert res.status == "completed", res.message
    assert check_outputs(res.run_dir) is None
    done = json.loads((res.run_dir / "completed.json").read_text())
    assert abs(done["mass_balance"]["rel"]) <= 1e-9
    s = done["summary"]
    assert s["end_reason"] == "separated" and 0.0 < s["rebound_ratio"] < 1.0 and s["peak_force_n"] > 0.0
    rows = list(csv.DictReader(open(res.run_dir / "ledger.csv")))
    # 6.9 J of the ball on 11 g of limestone, Emin 10.6 J/kg: it breaks
    assert rows and float(rows[0]["specific_energy_j_per_kg"]) > float(rows[0]["e_min_j_per_kg"])
    for r in rows:
        assert int(r["energy_ok"]) == 1, r       # ledger.energy_check: kinetic + potential + elastic, fines in


def test_version_probe_writes_nothing_where_it_is_called(tmp_path, monkeypatch):
    """``liggghts -h`` alone writes log.liggghts into the caller's directory (it landed at the
    repository's top level twice); the probe passes ``-log none``."""
    from workflows.run import liggghts_engine
    monkeypatch.chdir(tmp_path)
    assert liggghts_engine.version().startswith("LIGGGHTS-PUBLIC")
    assert list(tmp_path.iterdir()) == []
