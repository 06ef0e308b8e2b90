"""Breakage criterion (paper Eqs. 6-9) and damage accumulation, against hand-computed values."""
import math

import numpy as np
import pytest

from breakage_plugin.criterion import (
    EMIN_SCALINGS,
    accumulate_damage,
    stressing_outcome,
    breakage_probability,
    damage_after_event,
    excess_specific_energy,
    min_specific_energy,
    t10,
)
from breakage_plugin.materials import load_material


@pytest.fixture(scope="module")
def limestone():
    return load_material("limestone")


def test_scaling_names():
    assert EMIN_SCALINGS == ("vogel_peukert", "paper")


def test_emin_by_hand(limestone):
    # limestone: Emin,ref = 15.8 J/kg, dref = 0.011 m; d = 0.02 m
    # vogel_peukert: 15.8 * 0.011 / 0.02 = 8.69 J/kg ; paper: 15.8 * 0.02 / 0.011 = 28.727... J/kg
    assert min_specific_energy(0.02, limestone) == pytest.approx(8.69, rel=1e-12)
    assert min_specific_energy(0.02, limestone, emin_scaling="paper") == pytest.approx(28.727272727, rel=1e-9)
    # at d = dref both scalings give Emin,ref
    for s in EMIN_SCALINGS:
        assert min_specific_energy(0.011, limestone, emin_scaling=s) == pytest.approx(15.8)
    # D = 1 m: vogel_peukert 15.8 * 0.011 = 0.1738 J/kg; paper 15.8 / 0.011 = 1436.36 J/kg
    assert min_specific_energy(1.0, "limestone") == pytest.approx(0.1738)
    assert min_specific_energy(1.0, "limestone", emin_scaling="paper") == pytest.approx(1436.3636, rel=1e-6)


def test_pb_and_t10_by_hand(limestone):
    # limestone, d = 0.02 m, E'cum + E = 30 J/kg, vogel_peukert:
    # Emin = 8.69 ; Ecum = 30 - 8.69 = 21.31 ; S*Ecum*d/dref = 0.033 * 21.31 * (0.02/0.011) = 1.278600
    # Pb = 1 - exp(-1.2786) = 1 - 0.278427 = 0.721573 ; t10 = 0.533 * 0.721573 = 0.384599
    x = 0.033 * 21.31 * (0.02 / 0.011)
    assert x == pytest.approx(1.2786, rel=1e-12)
    assert excess_specific_energy(30.0, 0.02, limestone) == pytest.approx(21.31, rel=1e-12)
    assert breakage_probability(30.0, 0.02, limestone) == pytest.approx(0.721573, abs=2e-6)
    assert t10(30.0, 0.02, limestone) == pytest.approx(0.384599, abs=2e-6)
    # paper scaling: Emin = 28.7273, Ecum = 1.27273, x = 0.033 * 1.27273 * 1.81818 = 0.0763636
    # Pb = 1 - exp(-0.0763636) = 0.0735208
    assert breakage_probability(30.0, 0.02, limestone, emin_scaling="paper") == pytest.approx(0.0735208, abs=2e-7)


def test_threshold_clamps_to_zero(limestone):
    emin = min_specific_energy(0.02, limestone)
    for e in (0.0, 0.5 * emin, emin):
        assert breakage_probability(e, 0.02, limestone) == 0.0
        assert t10(e, 0.02, limestone) == 0.0
    assert breakage_probability(emin * 1.001, 0.02, limestone) > 0.0


def test_t10_saturates_at_A():
    for name in ("hs_sandstone", "limestone", "ls_sandstone"):
        m = load_material(name)
        assert t10(1e6, 1.0, m) == pytest.approx(m.t10_max, rel=1e-12)
        assert breakage_probability(1e6, 1.0, m) == pytest.approx(1.0)


def test_broadcast_and_types(limestone):
    e = np.array([[0.0], [30.0], [100.0]])
    d = np.array([0.01, 0.02, 0.05, 0.1])
    pb = breakage_probability(e, d, limestone)
    assert pb.shape == (3, 4)
    assert pb[1, 1] == pytest.approx(breakage_probability(30.0, 0.02, limestone))
    assert np.all(pb[0] == 0.0)
    assert np.all(np.diff(pb, axis=0) >= 0)  # increasing in energy
    assert isinstance(breakage_probability(30.0, 0.02, limestone), float)
    assert isinstance(t10(np.float64(30.0), 0.02, "limestone"), float)
    assert isinstance(min_specific_energy([0.02], limestone), np.ndarray)
    # material given as name and as dict agree with the Material
    assert t10(30.0, 0.02, "limestone") == t10(30.0, 0.02, limestone.to_dict()) == t10(30.0, 0.02, limestone)


def test_damage_after_event_by_hand(limestone):
    # d = 0.02 m: Emin = 8.69 J/kg. Stored 5 J/kg; event 12 J/kg -> 5 + (12 - 8.69) = 8.31
    assert damage_after_event(5.0, 12.0, 0.02, limestone) == pytest.approx(8.31, rel=1e-12)
    # below threshold: unchanged (no healing, nothing stored)
    assert damage_after_event(5.0, 8.0, 0.02, limestone) == 5.0
    assert damage_after_event(0.0, 0.0, 0.02, limestone) == 0.0


def test_accumulate_damage_by_hand(limestone):
    # d = 0.02 m, Emin = 8.69. Events 10, 5, 20 J/kg (one strength per body: Pb is cumulative):
    # event 0: counts (10 > Emin), Ecum = 0 + 10 - 8.69 = 1.31
    # event 1: does not count (5 < Emin): Ecum stays 1.31, damage unchanged
    # event 2: counts, Ecum = 1.31 + 20 - 8.69 = 12.62
    h = accumulate_damage([10.0, 5.0, 20.0], 0.02, limestone)
    assert h.e_min_j_per_kg == pytest.approx(8.69)
    np.testing.assert_array_equal(h.counts, [True, False, True])
    np.testing.assert_allclose(h.e_damage_before, [0.0, 1.31, 1.31], rtol=1e-12)
    np.testing.assert_allclose(h.e_cum, [1.31, 1.31, 12.62], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(h.e_damage_after, [1.31, 1.31, 12.62], rtol=1e-12)
    # Pb after event 2: 1 - exp(-0.033 * 12.62 * 0.02/0.011) = 1 - exp(-0.757200) = 0.531022
    assert h.breakage_probability[2] == pytest.approx(0.531022, abs=2e-6)
    # Pb after events 0 and 1: 1 - exp(-0.033*1.31*1.81818) = 1 - exp(-0.0786) = 0.075590
    assert h.breakage_probability[0] == pytest.approx(0.075590, abs=2e-6)
    assert h.breakage_probability[1] == h.breakage_probability[0]
    # survival of a body of uniform random strength: 1 - Pb(Ecum), not a product over events
    assert h.survival_probability[2] == pytest.approx(1 - 0.531022, abs=2e-6)
    # the history agrees with the single-step helpers
    dmg = 0.0
    for k, e in enumerate([10.0, 5.0, 20.0]):
        out = stressing_outcome(dmg, e, 0.02, 1.0, limestone)
        assert out.counts == h.counts[k] and out.pb == pytest.approx(h.breakage_probability[k], rel=1e-12)
        dmg = damage_after_event(dmg, e, 0.02, limestone)
        assert h.e_damage_after[k] == pytest.approx(dmg) == pytest.approx(out.e_damage_after_j_per_kg)


def test_accumulate_damage_empty(limestone):
    h = accumulate_damage([], 0.02, limestone, e_damage0_j_per_kg=3.0)
    assert h.e_cum.shape == h.e_damage_before.shape == h.survival_probability.shape == (0,)


def test_accumulate_damage_initial_and_scaling(limestone):
    h = accumulate_damage([30.0], 0.02, limestone, emin_scaling="paper", e_damage0_j_per_kg=2.0)
    # paper Emin = 28.7273 ; Ecum = 2 + 30 - 28.7273 = 3.2727 ; after = 2 + 1.2727 = 3.2727
    assert h.e_cum[0] == pytest.approx(2.0 + 30.0 - 15.8 * 0.02 / 0.011)
    assert h.e_damage_after[0] == pytest.approx(2.0 + 30.0 - 15.8 * 0.02 / 0.011)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: breakage_probability(-1.0, 0.02, "limestone"), "e_cum_j_per_kg"),
        (lambda: breakage_probability(float("nan"), 0.02, "limestone"), "e_cum_j_per_kg"),
        (lambda: t10(10.0, -0.02, "limestone"), "d_m"),
        (lambda: t10(10.0, [0.02, float("nan")], "limestone"), "d_m"),
        (lambda: min_specific_energy(0.0, "limestone"), "d_m"),
        (lambda: min_specific_energy(0.02, "limestone", emin_scaling="linear"), "emin_scaling"),
        (lambda: damage_after_event(-1.0, 5.0, 0.02, "limestone"), "e_damage_j_per_kg"),
        (lambda: damage_after_event(0.0, float("inf"), 0.02, "limestone"), "e_event_j_per_kg"),
        (lambda: accumulate_damage([1.0, -2.0], 0.02, "limestone"), "event_energies_j_per_kg"),
        (lambda: accumulate_damage([1.0], [0.02, 0.03], "limestone"), "d_m"),
        (lambda: t10(10.0, 0.02, "steel"), "steel"),
    ],
)
def test_bad_input(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_bad_value_is_named():
    with pytest.raises(ValueError, match=r"d_m must be finite and > 0, got -0\.02"):
        t10(10.0, -0.02, "limestone")
    with pytest.raises(ValueError, match=r"e_cum_j_per_kg .* got -3\.0 \(at index 1\)"):
        breakage_probability([1.0, -3.0], 0.02, "limestone")
    assert math.isfinite(t10(0.0, 1e-9, "limestone"))
