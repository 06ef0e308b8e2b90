"""Calibration fits (workflows.analysis.calibration_fit).

These tests check the FITTING, not the physics: the "reference data" are drawn
from the breakage model itself (paper Eqs. 6-10 through breakage_plugin) with
known parameters, and the fit must recover them. Nothing here says the model
describes real rock.
"""
import json
import math

import numpy as np
import pytest

import breakage_plugin as bp
from workflows.analysis import calibration_fit as cf
from workflows.analysis import calibration_outputs as co

LIMESTONE = bp.load_material("limestone")
TRUE_S, TRUE_EMIN, TRUE_A = 0.05, 20.0, 0.45
D_M = 0.02  # particle size; vogel_peukert: Emin(d) = 20 * 0.011 / 0.02 = 11 J/kg


def _truth():
    return cf._with_params(LIMESTONE, s=TRUE_S, emin_ref=TRUE_EMIN, a=TRUE_A)


def _pb_data(trials, rng=None, energies=(8.0, 12.0, 14.0, 17.0, 21.0, 27.0, 36.0)):
    e = np.asarray(energies, dtype=float)
    d = np.full(e.shape, D_M)
    p = np.asarray(bp.breakage_probability(e, d, _truth()))
    n = np.full(e.shape, trials, dtype=int)
    k = np.round(n * p).astype(int) if rng is None else rng.binomial(n, p)
    return cf.PbData(e, n, k, d)


def test_pb_fit_recovers_parameters_from_expected_counts():
    # counts equal to n * Pb (rounded): the maximum-likelihood estimate must sit on the truth
    fit = cf.fit_pb(_pb_data(100000), LIMESTONE)
    assert fit.s_kg_per_j == pytest.approx(TRUE_S, rel=0.01)
    assert fit.e_min_ref_j_per_kg == pytest.approx(TRUE_EMIN, rel=0.01)
    assert fit.s_interval[0] < TRUE_S < fit.s_interval[1]
    assert fit.e_min_ref_interval[0] < TRUE_EMIN < fit.e_min_ref_interval[1]
    assert not fit.warnings


def test_pb_fit_intervals_cover_truth_at_laboratory_sample_size():
    # 7 levels x 20 trials, like a drop-weight campaign; 95% profile intervals should
    # cover the truth in most of 20 independent data sets (binomial: >= 16 of 20 with p~0.98)
    rng = np.random.default_rng(12345)
    cover_s = cover_e = 0
    for _ in range(20):
        fit = cf.fit_pb(_pb_data(20, rng), LIMESTONE, grid=25)
        cover_s += fit.s_interval[0] <= TRUE_S <= fit.s_interval[1]
        cover_e += fit.e_min_ref_interval[0] <= TRUE_EMIN <= fit.e_min_ref_interval[1]
    assert cover_s >= 16 and cover_e >= 16, (cover_s, cover_e)


def test_pb_fit_paper_scaling_and_several_sizes():
    # several particle sizes with the paper's literal Emin = Emin,ref * d/dref
    truth = _truth()
    e = np.array([20.0, 30.0, 40.0, 60.0, 25.0, 35.0, 45.0, 70.0])
    d = np.array([0.01] * 4 + [0.02] * 4)
    p = np.asarray(bp.breakage_probability(e, d, truth, emin_scaling="paper"))
    n = np.full(e.shape, 100000)
    data = cf.PbData(e, n, np.round(n * p).astype(int), d)
    fit = cf.fit_pb(data, LIMESTONE, emin_scaling="paper")
    assert fit.s_kg_per_j == pytest.approx(TRUE_S, rel=0.01)
    assert fit.e_min_ref_j_per_kg == pytest.approx(TRUE_EMIN, rel=0.01)
    assert fit.emin_scaling == "paper"


def test_a_fit_recovers_t10_max():
    truth = _truth()
    x = np.array([1 / 1.2, 1 / 1.5, 1 / 2, 1 / 4, 1 / 10, 1 / 25, 1 / 50, 1 / 75])
    energy = 25.0
    t10 = bp.t10(energy, D_M, truth)
    y = np.asarray(bp.progeny_passing(x, t10, truth))
    rng = np.random.default_rng(7)
    psd = cf.PsdData(x, np.clip(y + rng.normal(0, 0.005, y.shape), 0, 1), energy, D_M)
    fit = cf.fit_t10_max(psd, LIMESTONE, s_kg_per_j=TRUE_S, e_min_ref_j_per_kg=TRUE_EMIN)
    assert fit.t10_max == pytest.approx(TRUE_A, rel=0.05)
    assert fit.t10_max_interval[0] < TRUE_A < fit.t10_max_interval[1]
    assert fit.t10_at_energy == pytest.approx(t10, rel=0.05)


def test_wilson_interval_matches_formula():
    # Wilson score interval by hand for 7 of 15 (z = 1.959964)
    k, n, z = 7, 15, 1.959963985
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = cf.wilson_interval([k, 0, 15], [n, 15, 15])
    assert lo[0] == pytest.approx(centre - half, rel=1e-6)
    assert hi[0] == pytest.approx(centre + half, rel=1e-6)
    assert lo[1] == 0.0 and 0 < hi[1] < 0.25
    assert hi[2] == pytest.approx(1.0) and 0.75 < lo[2] < 1


def test_reference_files_roundtrip_and_material_toml(tmp_path):
    data = _pb_data(200, np.random.default_rng(3))
    ref = tmp_path / "ref.csv"
    with open(ref, "w") as fh:
        fh.write("# my lab, limestone, 20 mm\nspecific_energy_j_per_kg,trials,breaks\n")
        for e, n, k in zip(data.specific_energy_j_per_kg, data.trials, data.breaks):
            fh.write(f"{e},{n},{k}\n")
    back = cf.read_reference_pb(ref, particle_size_m=D_M)
    np.testing.assert_array_equal(back.breaks, data.breaks)
    fit = cf.fit_pb(back, LIMESTONE)
    mat = co.calibrated_material(LIMESTONE, fit, name="my_limestone")
    out = co.write_material_toml(tmp_path / "material.toml", mat, fit, base_name="limestone")
    loaded = bp.load_material("my_limestone", path=out)
    assert loaded.selection_s_kg_per_j == pytest.approx(fit.s_kg_per_j)
    assert loaded.e_min_ref_j_per_kg == pytest.approx(fit.e_min_ref_j_per_kg)
    assert loaded.tn_alpha_beta == LIMESTONE.tn_alpha_beta
    assert loaded.young_pa == LIMESTONE.young_pa
    with pytest.raises(ValueError, match="refusing"):
        co.write_material_toml(bp.data_dir() / "materials.toml", mat)


@pytest.mark.parametrize(
    "body, match",
    [
        ("specific_energy_j_per_kg,trials\n10,15\n", r"missing column\(s\) 'breaks'"),
        ("specific_energy_j_per_kg,trials,breaks\n10,15,3\n20,-15,3\n", r"row 2, column 'trials': a count cannot be negative"),
        ("specific_energy_j_per_kg,trials,breaks\n10,15,-1\n", r"row 1, column 'breaks': a count cannot be negative"),
        ("specific_energy_j_per_kg,trials,breaks\n10,15,3\n20,15,16\n", r"row 2, column 'breaks': breaks \(16\) exceed trials \(15\)"),
        ("specific_energy_j_per_kg,trials,breaks\n10,15,3\nnan,15,4\n", r"row 2, column 'specific_energy_j_per_kg': expected a finite number"),
        ("specific_energy_j_per_kg,trials,breaks\n10,15,3\n20,abc,4\n", r"row 2, column 'trials': expected a finite number, got 'abc'"),
        ("specific_energy_j_per_kg,trials,breaks\n10,15,3.5\n", r"row 1, column 'breaks': a count must be a whole number"),
        ("specific_energy_j_per_kg,trials,breaks\n-10,15,3\n", r"row 1, column 'specific_energy_j_per_kg': specific energy must be > 0"),
        ("specific_energy_j_per_kg,trials,breaks,particle_size_m\n10,15,3,0\n", r"row 1, column 'particle_size_m'"),
        ("specific_energy_j_per_kg,trials,breaks\n", r"no data rows"),
    ],
)
def test_bad_reference_pb(tmp_path, body, match):
    ref = tmp_path / "bad.csv"
    ref.write_text(body)
    with pytest.raises(ValueError, match=match) as exc:
        cf.read_reference_pb(ref, particle_size_m=0.02)
    assert "bad.csv" in str(exc.value)


def test_bad_reference_pb_needs_a_size_and_a_file(tmp_path):
    ref = tmp_path / "nosize.csv"
    ref.write_text("specific_energy_j_per_kg,trials,breaks\n10,15,3\n")
    with pytest.raises(ValueError, match="particle_size_m"):
        cf.read_reference_pb(ref)
    with pytest.raises(ValueError, match="does not exist"):
        cf.read_reference_pb(tmp_path / "missing.csv", particle_size_m=0.02)


@pytest.mark.parametrize(
    "body, match",
    [
        ("size_m,passing\n0.01,0.5\n", r"missing column\(s\) 'passing_fraction'"),
        ("diameter,passing_fraction\n0.01,0.5\n", r"'size_m' or 'size_ratio'"),
        ("size_m,passing_fraction\n0.01,0.5\n0.005,1.2\n", r"row 2, column 'passing_fraction'"),
        ("size_m,passing_fraction\n0.03,0.5\n", r"row 1, column 'size_m': sieve size must not exceed"),
        ("size_ratio,passing_fraction\n0.5,0.5\n2.0,0.6\n", r"row 2, column 'size_ratio'"),
        ("size_m,passing_fraction,specific_energy_j_per_kg\n0.01,0.5,20\n0.005,0.3,25\n",
         r"row 2, column 'specific_energy_j_per_kg': must be the same on every row"),
    ],
)
def test_bad_reference_psd(tmp_path, body, match):
    ref = tmp_path / "psd.csv"
    ref.write_text(body)
    with pytest.raises(ValueError, match=match):
        cf.read_reference_psd(ref, specific_energy_j_per_kg=20.0, particle_size_m=0.02)


def test_unfittable_data_is_refused():
    e = np.array([10.0, 20.0])
    d = np.full(2, D_M)
    with pytest.raises(ValueError, match="no particle broke"):
        cf.fit_pb(cf.PbData(e, np.array([15, 15]), np.array([0, 0]), d), LIMESTONE)
    with pytest.raises(ValueError, match="every particle broke"):
        cf.fit_pb(cf.PbData(e, np.array([15, 15]), np.array([15, 15]), d), LIMESTONE)
    with pytest.raises(ValueError, match="at least 2 energy levels"):
        cf.fit_pb(cf.PbData(e[:1], np.array([15]), np.array([4]), d[:1]), LIMESTONE)
    psd = cf.PsdData(np.array([0.5, 0.1]), np.array([0.8, 0.2]), 1.0, D_M)
    with pytest.raises(ValueError, match="at or below Emin"):
        cf.fit_t10_max(psd, LIMESTONE)


def test_cli_fits_a_reference_file_without_yade(tmp_path, capsys):
    # model-generated counts again (fitting, not physics), through `rockfrag calibrate --no-campaign`
    from workflows.cli import main as cli_main

    data = _pb_data(400, np.random.default_rng(11))
    ref = tmp_path / "lab.csv"
    ref.write_text("specific_energy_j_per_kg,trials,breaks,particle_size_m\n" + "".join(
        f"{e},{n},{k},{D_M}\n" for e, n, k in zip(data.specific_energy_j_per_kg, data.trials, data.breaks)))
    out = tmp_path / "fit"
    assert cli_main(["calibrate", "--lithology", "limestone", "--reference", str(ref), "--no-campaign",
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "S        =" in text and "Emin,ref =" in text
    fit = json.loads((out / "fit.json").read_text())
    lo, hi = fit["pb_fit"]["s_interval"]
    assert lo < TRUE_S < hi
    mat = bp.load_material("limestone_calibrated", path=out / "material_limestone_calibrated.toml")
    assert mat.selection_s_kg_per_j == pytest.approx(fit["pb_fit"]["s_kg_per_j"])
    assert (out / "reference_pb.csv").is_file()
    # bad command lines are refused before anything runs (exit code 2, message naming the option)
    assert cli_main(["calibrate", "--lithology", "granite", "--out", str(out)]) == 2
    assert "--lithology" in capsys.readouterr().err
    assert cli_main(["calibrate", "--lithology", "limestone", "--trials", "0", "--out", str(out)]) == 2
    assert "--trials" in capsys.readouterr().err
    assert cli_main(["calibrate", "--lithology", "limestone", "hs_sandstone", "--reference", str(ref),
                     "--out", str(out)]) == 2
