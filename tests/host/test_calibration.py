"""Host-side parts of the drop-weight campaign (workflows.studies.calibration): levels, aggregation, figure."""
import math

import numpy as np
import pytest

import breakage_plugin as bp
from workflows.present.calibration_figure import plot_calibration
from workflows.studies import calibration as cal


def test_ball_and_levels():
    # 88 mm steel ball, 7850 kg/m3: m = 7850 * pi/6 * 0.088^3 = 2.801 kg; 3 J at 1.4636 m/s
    assert cal.ball_mass_kg() == pytest.approx(2.8010, rel=1e-4)
    v = cal.campaign_levels(4)
    assert v[0] == 1.0 and v[-1] == 2.5 and len(v) == 5
    assert np.any(np.isclose(v, math.sqrt(2 * 3.0 / cal.ball_mass_kg())))
    assert np.all(np.diff(v) > 0)
    with pytest.raises(ValueError, match="n_levels"):
        cal.campaign_levels(0)


def test_nominal_energy_by_hand():
    # limestone d = 0.05 m: m = 2710 * pi/6 * 1.25e-4 = 0.17737 kg; at 2 m/s K = 5.602 J -> 31.58 J/kg
    e = float(cal.nominal_specific_energy(2.0, 0.05, "limestone"))
    assert e == pytest.approx(0.5 * 2.8010 * 4 / (2710 * math.pi / 6 * 0.05 ** 3), rel=1e-4)


def test_trial_seeds_are_distinct():
    plan = cal.CampaignPlan(["limestone", "hs_sandstone"], [0.04, 0.05], cal.campaign_levels(4), 15, 1)
    t = plan.table()
    assert len(t) == 2 * 2 * 5 * 15
    assert t["seed"].is_unique


def test_passing_at_ratios_by_hand():
    # parent d = 0.1 m; fragments of d_eq 0.06 and 0.02 m, fines 0.001 kg at class 0.001 m
    rho = 2000.0
    vols = np.pi / 6 * np.array([0.06, 0.02]) ** 3
    masses = vols * rho
    total = masses.sum() + 0.001
    f = cal.passing_at_ratios(vols, [0.001], [0.001], rho, 0.1, ratios=[0.005, 0.01, 0.3, 0.6, 1.0])
    np.testing.assert_allclose(f, [0.0, 0.001 / total, (0.001 + masses[1]) / total,
                                   (0.001 + masses[1]) / total, 1.0], rtol=1e-12)


def _fake_trials(seed=0):
    """Trials drawn from the model (the aggregation is checked, not the physics)."""
    rng = np.random.default_rng(seed)
    plan = cal.CampaignPlan(["limestone"], [0.05], cal.campaign_levels(4), 15, 1).table()
    mat = bp.load_material("limestone")
    pb = np.asarray(bp.breakage_probability(plan["specific_energy_j_per_kg"], plan["particle_size_m"], mat))
    plan["broke"] = rng.random(len(plan)) < pb
    plan["event_specific_energy_j_per_kg"] = plan["specific_energy_j_per_kg"] * 0.8
    plan["t10"] = np.where(plan["broke"], bp.t10(plan["specific_energy_j_per_kg"], 0.05, mat), np.nan)
    return plan


def test_pb_curve_counts_and_model():
    trials = _fake_trials()
    pb = cal.pb_curve(trials)
    assert list(pb.columns) == cal.PB_COLUMNS
    assert len(pb) == 5 and (pb["trials"] == 15).all()
    for _, row in pb.iterrows():
        g = trials[trials["level"] == row["level"]]
        assert row["breaks"] == int(g["broke"].sum())
        assert row["pb_lo95"] <= row["pb"] <= row["pb_hi95"]
        assert row["pb_model"] == pytest.approx(bp.breakage_probability(row["specific_energy_j_per_kg"], 0.05, "limestone"))
        assert row["pb_model_at_event_energy"] == pytest.approx(
            bp.breakage_probability(0.8 * row["specific_energy_j_per_kg"], 0.05, "limestone"))


def test_psd_and_figure(tmp_path):
    trials = _fake_trials()
    mat = bp.load_material("limestone")
    passing = {}
    for _, r in trials[trials["broke"]].iterrows():
        passing[(r["lithology"], r["particle_size_m"], r["level"], r["trial"])] = np.asarray(
            bp.progeny_passing(cal.PSD_SIZE_RATIOS, r["t10"], mat))
    psd = cal.psd_at_energy(trials, passing)
    lvl3 = int(np.argmin(np.abs(cal.campaign_levels(4) - math.sqrt(6 / cal.ball_mass_kg()))))
    assert (psd["level"] == lvl3).all()
    assert len(psd) == len(cal.PSD_SIZE_RATIOS)
    # every trial's curve is the model at the same t10, so mean == model and spread == 0
    np.testing.assert_allclose(psd["passing_mean"], psd["passing_model"], atol=1e-12)
    paths = plot_calibration(cal.pb_curve(trials), psd, tmp_path / "calibration")
    assert all(p.exists() and p.stat().st_size > 5000 for p in paths)
