"""Br, Bp, eta and l against closed forms (paper Eq. 12; Einav 2007)."""
import math

import numpy as np
import pandas as pd
import pytest

from workflows.analysis import breakage_metrics as bm
from workflows.analysis.breakage_metrics import length_ratio, normalised_breakage_index, specific_impact_energy_j_per_kg
from workflows.analysis.distributions import cumulative_passing, fractal_ultimate, log_size_grid, run_distributions
from workflows.analysis.reading import read_fragments

DM = 2.0
DMIN = 2e-3


def _grid_f0_fu(df=2.5, n=2001):
    d = log_size_grid(DMIN, DM, n)
    f0 = cumulative_passing([DM], [1.0], d)  # a single block of size dM
    fu = fractal_ultimate(d, DM, df)
    return d, f0, fu


def bp_closed_form(df, dmin=DMIN, dmax=DM):
    """Bp = Int_{dm}^{dM} (d/dM)^(3-Df) d ln d = [1 - (dm/dM)^(3-Df)] / (3 - Df)."""
    return (1 - (dmin / dmax) ** (3 - df)) / (3 - df)


def test_exports():
    assert bm.relative_breakage and bm.potential_breakage and read_fragments


@pytest.mark.parametrize("df", [2.0, 2.5, 2.6])
def test_bp_closed_form(df):
    d, f0, fu = _grid_f0_fu(df)
    assert np.all(f0 == 0)  # the block sits at dM: no area on [dm, dM)
    assert bm.potential_breakage(d, f0, fu) == pytest.approx(bp_closed_form(df), rel=1e-6)


def test_bp_depends_on_dm():
    d1 = log_size_grid(1e-3, 1.0, 2001)
    d2 = log_size_grid(1e-2, 1.0, 2001)
    b1 = bm.potential_breakage(d1, cumulative_passing([1.0], [1], d1), fractal_ultimate(d1, 1.0))
    b2 = bm.potential_breakage(d2, cumulative_passing([1.0], [1], d2), fractal_ultimate(d2, 1.0))
    assert b1 == pytest.approx(bp_closed_form(2.5, 1e-3, 1.0), rel=1e-6)
    assert b2 == pytest.approx(bp_closed_form(2.5, 1e-2, 1.0), rel=1e-6)
    assert b1 > b2


def test_br_no_breakage_is_zero():
    d, f0, fu = _grid_f0_fu()
    assert bm.relative_breakage(d, f0, f0, fu) == 0.0


def test_br_ultimate_is_one():
    d, f0, fu = _grid_f0_fu()
    assert bm.relative_breakage(d, f0, fu, fu) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("w", [0.0, 0.1, 0.37, 0.5, 0.9, 1.0])
def test_br_mixture_is_w(w):
    d, f0, fu = _grid_f0_fu()
    fc = w * fu + (1 - w) * f0
    assert bm.relative_breakage(d, f0, fc, fu) == pytest.approx(w, abs=1e-12)


def test_br_of_half_size_fragments_closed_form():
    """All mass in fragments of d = dM/2: Br = ln 2 / Bp (Fc - F0 = 1 on [dM/2, dM))."""
    d, f0, fu = _grid_f0_fu(n=4001)
    fc = cumulative_passing([DM / 2], [1.0], d)
    expected = math.log(2) / bp_closed_form(2.5)
    # the step of Fc falls on the grid to within one cell: trapezoid error <= one cell in ln d
    cell = math.log(DM / DMIN) / 4000
    assert bm.relative_breakage(d, f0, fc, fu) == pytest.approx(expected, abs=cell / bp_closed_form(2.5))


def test_run_distributions_includes_fines():
    v0 = math.pi / 6 * DM ** 3
    # break the block into halves by mass plus fines of 10 % of the mass at 1 cm
    frag_v = np.full(2, 0.45 * v0)
    frag_d = np.cbrt(6 * frag_v / math.pi)
    rd = run_distributions(frag_d, 0.45 * np.ones(2), [DM], [1.0], [0.01], [0.1], d_min_m=DMIN)
    assert rd.sizes_m[0] == DMIN and rd.sizes_m[-1] == DM
    i = np.searchsorted(rd.sizes_m, 0.011)
    assert rd.Fc[i] == pytest.approx(0.1)  # the fines pass every size above their class
    assert rd.Fc[-2] == pytest.approx(1.0)
    br_with = bm.relative_breakage(rd.sizes_m, rd.F0, rd.Fc, rd.Fu)
    rd_no = run_distributions(frag_d, 0.5 * np.ones(2), [DM], [1.0], d_min_m=DMIN)
    br_without = bm.relative_breakage(rd_no.sizes_m, rd_no.F0, rd_no.Fc, rd_no.Fu)
    assert br_with > br_without > 0


def test_eta_and_length_ratio():
    assert normalised_breakage_index(0.5, 2.0) == pytest.approx(0.5 / (1 - math.exp(-2.0)))
    assert length_ratio(10.0, 2.0) == 5.0
    assert specific_impact_energy_j_per_kg(10.0) == pytest.approx(98.1)


@pytest.mark.parametrize("bad, match", [
    (dict(Fc=np.full(5, np.nan)), "NaN"),
    (dict(Fc=np.full(4, 0.5)), "shape"),
    (dict(Fc=np.full(5, 1.5)), r"\[0, 1\]"),
    (dict(sizes_m=np.array([1, 2, 2, 3, 4.0])), "increasing"),
    (dict(Fu=np.zeros(5)), "Bp"),
])
def test_bad_input(bad, match):
    args = dict(sizes_m=np.geomspace(0.01, 1, 5), F0=np.zeros(5), Fc=np.full(5, 0.2), Fu=np.linspace(0.1, 1, 5))
    args.update(bad)
    with pytest.raises(ValueError, match=match):
        bm.relative_breakage(**args)


def test_bad_distribution_input():
    with pytest.raises(ValueError, match="d_min_m"):
        log_size_grid(0.0, 1.0)
    with pytest.raises(ValueError, match="smaller"):
        log_size_grid(1.0, 0.5)
    with pytest.raises(ValueError, match="fractal_dimension"):
        fractal_ultimate([0.1, 1.0], 1.0, 3.0)
    with pytest.raises(ValueError, match="sum to zero"):
        cumulative_passing([0.1], [0.0], [0.1, 1.0])
    with pytest.raises(ValueError, match="eta|bp"):
        normalised_breakage_index(0.3, 0.0)
    with pytest.raises(ValueError, match="h_m"):
        length_ratio(-1.0, 1.0)


def test_unbroken_block_with_round_off_in_sizes_is_zero():
    """d_eq of the same volume computed two ways differs in the last bits: Br must still be 0."""
    rd = run_distributions([0.020000000000000007], [1.0], [0.020000000000000004], [1.0])
    assert bm.relative_breakage(rd.sizes_m, rd.F0, rd.Fc, rd.Fu) == 0.0


def test_fines_spread_log_uniformly_within_classes():
    from workflows.analysis.distributions import fines_class_bounds, fines_passing_kg
    np.testing.assert_allclose(fines_class_bounds([0.002, 0.001]), [0.001, 0.0005])
    g = np.array([0.0005, 0.001, math.sqrt(0.002e-3), 0.002, 0.01])
    np.testing.assert_allclose(fines_passing_kg(g, [0.001, 0.002], [1.0, 1.0]), [0, 1, 1.5, 2, 2])
    with pytest.raises(ValueError, match="class_lower_m"):
        fines_passing_kg(g, [0.001], [1.0], class_lower_m=[0.002])


def test_block_ground_entirely_to_fines_is_analysed(tmp_path):
    """No rock body left (fragments.csv empty), all mass in fines.csv following Fu: Br ~ 1."""
    from analysis_fixtures import write_run
    from workflows.analysis.analyze import analyze_run

    rd = write_run(tmp_path / "r", "limestone", 1.0, 50.0, 1, w=1.0, fines_below_ratio=1.0)
    assert len(pd.read_csv(rd / "fragments.csv")) == 0
    row, _ = analyze_run(rd)
    assert row["n_fragments"] == 0 and row["largest_fragment_fraction"] == 0.0
    assert row["fines_fraction"] == pytest.approx(1.0)
    assert row["Br"] == pytest.approx(1.0, abs=0.05)
    assert abs(row["mass_balance_rel"]) < 1e-9


def test_resolved_breakage_depends_only_on_the_simulated_sizes(tmp_path):
    """Br_resolved (Br over [0.1 D, D], Hardin's Fu) is the passing fraction averaged over ln d on
    that range: where the fines lie below 0.1 D does not move it, the full-range Br does move; moving
    mass from the block into the fines moves both. A Br_resolved that were the full-range Br (or
    a constant) fails the first or the last assertion."""
    from analysis_fixtures import write_run
    from workflows.analysis.analyze import RESOLVED_D_MIN_D, analyze_run

    assert RESOLVED_D_MIN_D == 0.1
    fine = write_run(tmp_path / "fine", "limestone", 1.0, 50.0, 1, w=0.6, fines_below_ratio=1.0,
                     ultimate="hardin", d_min_ratio=1e-3)     # the fines at 0.5-1 mm
    coarse = write_run(tmp_path / "coarse", "limestone", 1.0, 50.0, 1, w=0.6, fines_below_ratio=1.0,
                       ultimate="hardin", d_min_ratio=0.09)   # the same mass at 45-90 mm
    less = write_run(tmp_path / "less", "limestone", 1.0, 50.0, 1, w=0.3, fines_below_ratio=1.0,
                     ultimate="hardin", d_min_ratio=1e-3)
    r_fine, r_coarse, r_less = (analyze_run(rd)[0] for rd in (fine, coarse, less))

    def by_hand(w):   # F = w from 0.1 D up to the core's size (1 - w)^(1/3) D, then 1: mean over ln d
        return w + (1 - w) * math.log(1 / (1 - w) ** (1 / 3)) / math.log(1 / RESOLVED_D_MIN_D)
    assert r_fine["Br_resolved"] == pytest.approx(by_hand(0.6), abs=2e-3)
    assert r_coarse["Br_resolved"] == pytest.approx(r_fine["Br_resolved"], abs=1e-9)
    assert r_fine["Br"] - r_coarse["Br"] > 0.3                  # the full range sees where the fines are
    assert r_less["Br_resolved"] == pytest.approx(by_hand(0.3), abs=2e-3)
