"""The breakage callback inside the generated scenes of workflows/ (run through workflows.run.runner.run_scene)."""
import csv
import json
import math
from pathlib import Path

import pytest

from workflows.run.runner import run_scene
from workflows.scene.specs import DropWeightSpec, RockfallSpec


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _check_run(run_dir: Path, v_impact=None):
    run = json.loads((run_dir / "run.json").read_text())
    assert run["status"] == "completed", (run_dir / "log.txt").read_text()[-3000:]
    summary = json.loads((run_dir / "breakage.json").read_text())
    ledger = _rows(run_dir / "ledger.csv")
    fines = _rows(run_dir / "fines.csv")
    frags = _rows(run_dir / "fragments.csv")
    for row in ledger:
        m = float(row["parent_mass_kg"])
        assert abs(float(row["fragments_mass_kg"]) + float(row["fines_mass_kg"]) - m) <= 1e-9 * m
        # kinetic + potential + elastic energy one step after the replacement, fines included, against the
        # parent's: at most 1 % of its kinetic + elastic energy more (yade_scripts/breakage/replacing.py)
        assert int(row["energy_ok"]) == 1, row
        assert float(row["energy_change_j"]) <= 0.01 * (float(row["parent_kinetic_j"]) + float(row["parent_elastic_j"]))
        fm = math.fsum(float(f["mass_kg"]) for f in fines if f["event"] == row["event"])
        assert fm == pytest.approx(float(row["fines_mass_kg"]), rel=1e-9, abs=1e-15)
        if v_impact is not None:   # a block broken while spinning, during its loading: its rim a little faster
            assert float(row["max_fragment_speed_m_per_s"]) <= v_impact * 1.01
    # final bodies (fragments.csv, written from the registry) plus all fines = the initial rock mass
    body_mass = math.fsum(float(f["mass_kg"]) for f in frags)
    fines_mass = math.fsum(float(r["fines_mass_kg"]) for r in ledger)
    assert body_mass + fines_mass == pytest.approx(summary["initial_rock_mass_kg"], rel=1e-9)
    # the family tree: every fragment's parent is a body that broke
    parents = {int(r["parent_id"]) for r in ledger}
    for f in frags:
        if int(f["generation"]) > 0:
            assert int(f["parent_id"]) in parents
    return ledger, frags, summary


def test_drop_weight_scene_breaks_far_above_emin(tmp_path):
    """Generated drop-weight scene (88 mm ball at 2.5 m/s onto a 2 cm limestone particle): breaks; files consistent."""
    spec = DropWeightSpec(lithology="limestone", particle_size_m=0.02, velocity_m_per_s=2.5, seed=1,
                          breakage_enabled=True, breakage_period_steps=1, min_fragment_size_m=0.01, vtk_frames=0)
    res = run_scene(spec, tmp_path / "dw", timeout_s=900)
    assert res.status == "completed", res.message
    ledger, frags, summary = _check_run(tmp_path / "dw")
    assert len(ledger) >= 1
    first = ledger[0]
    # it breaks during the ball's loading, at the step where Pb of the work so far reaches its strength
    assert int(first["generation"]) == 0 and float(first["strength"]) <= float(first["pb"]) < 1.0
    assert float(first["specific_energy_j_per_kg"]) > float(first["e_min_j_per_kg"])
    assert any(int(f["generation"]) == 1 for f in frags) or float(first["fines_mass_kg"]) > 0
    # the particle's strength is the first draw of the run's breakage generator, on every row it has
    from yade_scripts.draws import BREAKAGE_STREAM, run_generator
    params = json.loads((tmp_path / "dw" / "params.json").read_text())
    u0 = float(run_generator(params, BREAKAGE_STREAM).random())
    own = [r for r in _rows(tmp_path / "dw" / "events.csv") if int(r["body_id"]) == int(first["parent_id"])]
    assert own and all(float(r["strength"]) == u0 for r in own)
    assert float(first["strength"]) == u0 and float(first["pb"]) >= u0


def test_rockfall_scene_200m_4m_hs_sandstone(tmp_path):
    """Generated rockfall scene, h = 200 m, D = 4 m, hs_sandstone: no NaN, no fragment faster than impact, ledger checks.

    A coarse, small bed (particles D/5, side 2 D, depth D/2: a few hundred spheres) so
    that settling it in a fresh CI costs little; the default bed (D/10, 3 D x D) was run
    by hand (docs/breakage-callback.md, section 7).
    """
    spec = RockfallSpec(lithology="hs_sandstone", block_size_m=4.0, height_m=200.0, seed=1, breakage_enabled=True,
                        breakage_period_steps=1, min_fragment_size_m=0.8, vtk_frames=2,
                        bed_size_ratio=5.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0)
    res = run_scene(spec, tmp_path / "rf", timeout_s=3000)
    assert res.status == "completed", res.message
    v = spec.impact_velocity_m_per_s()
    ledger, frags, summary = _check_run(tmp_path / "rf", v_impact=v)
    assert ledger, "the block did not break"
    for f in frags:
        vel = math.sqrt(sum(float(f[k]) ** 2 for k in ("vx_m_per_s", "vy_m_per_s", "vz_m_per_s")))
        assert math.isfinite(vel) and vel <= v * (1 + 1e-3)
