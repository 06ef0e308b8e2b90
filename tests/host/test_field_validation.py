"""Pure parts of the field validation (workflows.analysis.field_validation): no YADE here."""
import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from workflows.analysis import field_validation as fv
from workflows.present.validation_figure import plot_validation


def test_events_are_table_1():
    ev = fv.load_events()
    assert list(ev) == ["vallirana", "omells", "lluca"]
    v, o, l = ev["vallirana"], ev["omells"], ev["lluca"]
    assert (v.lithology, o.lithology, l.lithology) == ("limestone", "ls_sandstone", "hs_sandstone")
    assert (v.total_volume_ibsd_m3, o.total_volume_ibsd_m3, l.total_volume_ibsd_m3) == (0.5, 4.2, 10.7)
    assert (v.rbsd_measured_blocks, o.rbsd_estimated_blocks, l.max_measured_volume_m3) == (63, 48, 8.47)
    assert (v.total_impact_height_m, o.total_impact_height_m, l.total_impact_height_m) == (16.5, 14.5, 6.6)
    with pytest.raises(ValueError, match="event must be one of vallirana, omells, lluca, got 'nowhere'"):
        fv.load_event("nowhere")


@pytest.mark.parametrize("name", ["vallirana", "omells", "lluca"])
@pytest.mark.parametrize("seed", [1, 2, 17])
def test_synthetic_ibsd_honours_table_1(name, seed):
    ev = fv.load_event(name)
    ib = fv.synthetic_ibsd(ev, seed=seed)
    assert ib.synthetic and "synthetic" in ib.source and "SYNTHETIC" in ib.describe()
    assert ib.total_volume_m3 == pytest.approx(ev.total_volume_ibsd_m3, rel=1e-12)
    assert ib.volumes_m3.max() <= ev.max_measured_volume_m3 * (1 + 1e-12)
    assert ib.volumes_m3[0] == pytest.approx(ev.max_measured_volume_m3, rel=1e-12)  # anchored
    assert np.all(np.diff(ib.volumes_m3) <= 0) and np.all(ib.volumes_m3 > 0)
    again = fv.synthetic_ibsd(ev, seed=seed)
    np.testing.assert_array_equal(ib.volumes_m3, again.volumes_m3)


def test_synthetic_ibsd_seeds_differ_and_follow_the_power_law():
    # a large made-up event: the rescaling factor is then close to 1, so the drawn blocks
    # must follow the truncated power law N(>v) ~ v^-(D_f/3) on [0.1 v_max, v_max] (KS test)
    ev = dataclasses.replace(fv.load_event("omells"), total_volume_ibsd_m3=1100.0, max_measured_volume_m3=1.1)
    ib = fv.synthetic_ibsd(ev, seed=5)
    other = fv.synthetic_ibsd(ev, seed=6)
    assert len(ib.volumes_m3) != len(other.volumes_m3) or not np.allclose(ib.volumes_m3, other.volumes_m3)
    v = ib.volumes_m3[1:]
    b, lo, hi = 2.5 / 3, 0.11, 1.1
    scale = (ev.total_volume_ibsd_m3 - hi) / v.sum()  # == 1 up to rounding: v are already scaled
    assert scale == pytest.approx(1.0, rel=1e-9)

    def cdf(x):
        return (lo ** -b - np.clip(x, lo, hi) ** -b) / (lo ** -b - hi ** -b)
    # undo the (tiny) rescale by comparing on the scaled support; the shift is < 1/N
    res = stats.kstest(v, cdf)
    assert res.pvalue > 1e-3, res


def test_synthetic_ibsd_bad_arguments():
    ev = fv.load_event("vallirana")
    with pytest.raises(ValueError, match="fractal_dimension"):
        fv.synthetic_ibsd(ev, fractal_dimension=3.5)
    with pytest.raises(ValueError, match="min_volume_ratio"):
        fv.synthetic_ibsd(ev, min_volume_ratio=0.0)
    with pytest.raises(ValueError, match="seed"):
        fv.synthetic_ibsd(ev, seed=1.5)


def test_ibsd_csv(tmp_path):
    good = tmp_path / "ibsd.csv"
    good.write_text("# my DFN\nvolume_m3\n0.1\n0.3\n0.05\n")
    ib = fv.ibsd_for_event(fv.load_event("vallirana"), good)
    assert not ib.synthetic
    np.testing.assert_allclose(ib.volumes_m3, [0.3, 0.1, 0.05])
    bad = tmp_path / "bad.csv"
    bad.write_text("volume_m3\n0.1\n-2\n")
    with pytest.raises(ValueError, match=r"bad.csv: row 2, column 'volume_m3'.*got -2"):
        fv.read_ibsd_csv(bad)
    bad.write_text("volume\n0.1\n")
    with pytest.raises(ValueError, match=r"missing column\(s\) 'volume_m3'"):
        fv.read_ibsd_csv(bad)
    bad.write_text("volume_m3\nabc\n")
    with pytest.raises(ValueError, match="row 1"):
        fv.read_ibsd_csv(bad)
    with pytest.raises(ValueError, match="does not exist"):
        fv.read_ibsd_csv(tmp_path / "none.csv")


def test_normalised_velocity_by_hand():
    # H = 16.5 m, D = 0.5 m: v = sqrt(2*9.81*16.5) = 17.993 m/s; v* = v / sqrt(9.81*0.5) = 8.124
    assert float(fv.impact_velocity_m_per_s(16.5)) == pytest.approx(17.9925, rel=1e-4)
    assert float(fv.normalised_impact_velocity(16.5, 0.5)) == pytest.approx(math.sqrt(2 * 16.5 / 0.5))
    with pytest.raises(ValueError, match="block_size_m"):
        fv.normalised_impact_velocity(10.0, 0.0)
    with pytest.raises(ValueError, match="height_m"):
        fv.impact_velocity_m_per_s(-1.0)


def test_compare_event_counts_and_differences(tmp_path):
    ev = fv.load_event("vallirana")  # measured 63, estimated 57, min 2e-5, max 0.2, total 0.5
    ib = fv.IBSD(np.array([0.3, 0.2]), False, "file x.csv")
    blocks = [
        fv.BlockResult(0.3, np.array([0.1, 0.1, 0.05, 0.04, 1e-5]), fines_volume_m3=0.00999),
        fv.BlockResult(0.2, np.array([0.2]), fines_volume_m3=0.0),
        fv.BlockResult(0.2, np.array([]), status="failed"),
    ]
    row = fv.compare_event(ev, ib, blocks, wall_time_s=12.0)
    assert row["simulated_bodies_all"] == 6
    assert row["simulated_bodies_blocks"] == 5  # the 1e-5 m3 body is below the 2e-5 m3 detection limit
    assert row["simulated_blocks"] == 5         # no fines classes recorded here
    assert row["reported_blocks"] == 63 and row["reported_largest_m3"] == 0.2
    assert row["simulated_largest_m3"] == 0.2 and row["within_factor_1p5_largest"]
    assert not row["within_25pct_blocks"]
    assert row["rel_diff_blocks_vs_measured"] == pytest.approx((5 - 63) / 63)
    assert row["rel_diff_blocks_vs_estimated"] == pytest.approx((5 - 57) / 57)
    assert row["simulated_min_volume_m3"] == 1e-5 and row["simulated_max_volume_m3"] == 0.2
    assert row["rel_diff_max_volume"] == pytest.approx(0.0)
    assert row["simulated_total_volume_m3"] == pytest.approx(0.5)
    assert row["rel_diff_total_volume"] == pytest.approx(0.0, abs=1e-12)
    assert row["runs"] == 3 and row["runs_failed"] == 1
    # > 5% of the in-situ volume: block 1: 0.1, 0.1, 0.05, 0.04 > 0.015 -> 4; block 2: 1
    assert row["simulated_large_fragments"] == 5
    assert set(row) == set(fv.VALIDATION_COLUMNS)
    out = fv.write_validation_csv([row], tmp_path / "validation.csv")
    text = out.read_text()
    assert text.startswith("# IBSD from user files")
    back = pd.read_csv(out, comment="#")
    assert list(back.columns) == fv.VALIDATION_COLUMNS and back.loc[0, "simulated_blocks"] == 5
    synth = dict(row, ibsd_synthetic=True)
    assert fv.write_validation_csv([synth], tmp_path / "v2.csv").read_text().startswith(
        "# IBSD SYNTHETIC (not field data) for: vallirana")


def test_plot_validation_writes_png_and_svg(tmp_path):
    ev = fv.load_event("lluca")
    ib = fv.synthetic_ibsd(ev, seed=1)
    blocks = [fv.BlockResult(v, np.array([0.6 * v, 0.3 * v, 0.1 * v])) for v in ib.volumes_m3]
    paths = plot_validation([(ev, ib, blocks)], tmp_path / "validation")
    assert [p.suffix for p in paths] == [".png", ".svg"]
    assert all(p.stat().st_size > 5000 for p in paths)


def test_fines_counted_per_size_class():
    """simulated_blocks: bodies and fines pieces at or above the detection volume (mass uniform in ln d per class)."""
    from workflows.analysis.piece_counts import fines_pieces_at_least
    ev = fv.load_event("omells")  # detection 7e-4 m3 (d_eq 0.110 m)
    ib = fv.IBSD(np.array([0.5]), False, "x")
    up, vol = np.array([0.3, 0.15, 0.075]), np.array([0.06, 0.03, 0.01])
    b = fv.BlockResult(0.5, np.array([0.3, 0.1]), fines_volume_m3=0.1, fines_class_upper_m=up, fines_class_volume_m3=vol)
    row = fv.compare_event(ev, ib, [b])
    # classes (0.15, 0.3] wholly and (0.075, 0.15] above d = 0.110 m count; (0.0375, 0.075] does not
    d = (6 * 7e-4 / math.pi) ** (1 / 3)
    n1 = 0.06 / math.log(2) * (6 / math.pi) * (0.15 ** -3 - 0.3 ** -3) / 3
    n2 = 0.03 / math.log(2) * (6 / math.pi) * (d ** -3 - 0.15 ** -3) / 3
    assert fines_pieces_at_least(up, vol, 7e-4) == pytest.approx(n1 + n2, rel=1e-12)
    assert row["simulated_blocks"] == pytest.approx(2 + n1 + n2, rel=1e-12)
    assert row["simulated_bodies_blocks"] == 2 and row["simulated_largest_m3"] == 0.3


def test_validate_cli_refuses_bad_input(tmp_path, capsys):
    from workflows.cli import main as cli_main

    out = str(tmp_path / "v")
    assert cli_main(["validate", "--event", "nowhere", "--out", out]) == 2
    assert "--event must be one of vallirana, omells, lluca" in capsys.readouterr().err
    ib = tmp_path / "ibsd.csv"
    ib.write_text("volume_m3\n0.1\n")
    assert cli_main(["validate", "--ibsd", str(ib), "--out", out]) == 2   # --ibsd needs one --event
    assert "exactly one --event" in capsys.readouterr().err
    assert cli_main(["validate", "--event", "lluca", "--bed-size-ratio", "1", "--out", out]) == 2
    assert "--bed-size-ratio" in capsys.readouterr().err
    ib.write_text("volume_m3\n-1\n")
    assert cli_main(["validate", "--event", "lluca", "--ibsd", str(ib), "--out", out]) == 2
    assert "row 1, column 'volume_m3'" in capsys.readouterr().err
    assert not (tmp_path / "v" / "validation.csv").exists()


def test_ensemble_row_takes_the_members_median_and_judges_it():
    from workflows.studies.validation import ENSEMBLE_COLUMNS, ensemble_row

    ev = fv.load_event("vallirana")   # 63 pieces, largest 0.2 m3
    ib = fv.IBSD(np.array([0.2, 0.1]), True, "synthetic, seed 1")
    rows = []
    for n_pieces in (1, 2, 60, 70, 400):   # pieces >= 2e-5 m3, one breakage each but the first
        frags = np.array([0.2] + [0.1 / n_pieces] * n_pieces) if n_pieces > 1 else np.array([0.2, 0.1])
        rows.append(fv.compare_event(ev, ib, [fv.BlockResult(0.3, frags)], wall_time_s=2.0))
    r = ensemble_row(rows, [1], 5, n_boot=200)
    counts = sorted(x["simulated_blocks"] for x in rows)
    assert r["simulated_blocks"] == counts[2] == 61 and r["within_25pct_blocks"]      # the median member
    assert r["simulated_largest_m3"] == 0.2 and r["within_factor_1p5_largest"]
    assert r["simulated_blocks_p05"] < 61 < r["simulated_blocks_p95"]
    assert r["simulated_blocks_median_ci90_lo"] <= 61 <= r["simulated_blocks_median_ci90_hi"]
    assert r["share_members_within_tolerance"] == pytest.approx(2 / 5)             # 61 and 71 pieces
    assert r["members"] == 5 and r["replicates"] == 5 and r["ibsd_seeds"] == "1"
    assert r["runs"] == 5 and r["wall_time_s"] == 10.0
    assert set(ENSEMBLE_COLUMNS) <= set(r) and r["simulated_blocks_batch_medians"] == ""
    by_batch = ensemble_row(rows, [1], 5, n_boot=200, batches=[0, 0, 0, 1, 1])["simulated_blocks_batch_medians"]
    first, second = (np.median([x["simulated_blocks"] for x in part]) for part in (rows[:3], rows[3:]))
    assert by_batch == f"{first:.4g} {second:.4g}" and first < second


def test_event_points_replicates_share_the_run_but_the_strength():
    from workflows.studies.validation import event_points

    ev = fv.load_event("lluca")
    ib = fv.synthetic_ibsd(ev, seed=2)
    one = event_points(ev, ib, seed=2)
    pts = event_points(ev, ib, seed=2, replicates=4)
    n = len(one)
    assert len(pts) == 4 * n and len({p.name for p in pts}) == 4 * n
    for i in range(n):
        reps = [pts[r * n + i] for r in range(4)]
        assert {p.seed for p in reps} == {one[i].seed} and {p.axes["block_size_m"] for p in reps} == {one[i].axes["block_size_m"]}
        assert sorted(int(4 * p.fidelity["initial_strength"]) for p in reps) == [0, 1, 2, 3]
    assert "initial_strength" not in one[0].fidelity
