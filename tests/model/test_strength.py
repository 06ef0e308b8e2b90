"""One strength per body (stressing_outcome) and the size laws, against hand-computed values."""
import math

import numpy as np
import pytest

from breakage_plugin import SizeLaw, as_size_law, load_material
from breakage_plugin.criterion import (
    accumulate_damage,
    breakage_probability,
    excess_probability,
    excess_t10,
    min_specific_energy,
    stressing_outcome,
    t10,
)

# limestone, d = 0.02 m, Vogel-Peukert: Emin = 15.8 * 0.011 / 0.02 = 8.69 J/kg, S g = 0.033 * 0.02 / 0.011 = 0.06 kg/J
D = 0.02
EMIN = 8.69
SG = 0.06


@pytest.fixture(scope="module")
def limestone():
    return load_material("limestone")


def _run(events, strength, mat, law="vogel_peukert"):
    """Apply events to one body until it breaks; return (index of the breaking event or None, outcomes)."""
    dmg, outs = 0.0, []
    for k, e in enumerate(events):
        out = stressing_outcome(dmg, e, D, strength, mat, law)
        outs.append(out)
        if out.broke:
            return k, outs
        dmg = out.e_damage_after_j_per_kg
    return None, outs


def test_body_keeps_its_strength_and_breaks_when_pb_passes_it(limestone):
    # strength u = 0.5: breaks once 1 - exp(-0.06 Ecum) >= 0.5, i.e. Ecum >= ln 2 / 0.06 = 11.5525 J/kg
    # event 0: 15   -> counts, Ecum = 6.31,           Pb = 1 - exp(-0.3786) = 0.315181 < 0.5
    # event 1: 3    -> below Emin: nothing changes
    # event 2: 8    -> below Emin (8 < 8.69): nothing changes
    # event 3: 13.5 -> Ecum = 6.31 + 4.81 = 11.12,    Pb = 1 - exp(-0.6672) = 0.486857 < 0.5
    # event 4: 9.2  -> Ecum = 11.12 + 0.51 = 11.63,   Pb = 1 - exp(-0.6978) = 0.502321 >= 0.5: breaks
    k, outs = _run([15.0, 3.0, 8.0, 13.5, 9.2, 50.0], 0.5, limestone)
    assert k == 4
    assert [o.counts for o in outs] == [True, False, False, True, True]
    np.testing.assert_allclose([o.e_excess_j_per_kg for o in outs], [6.31, 6.31, 6.31, 11.12, 11.63], rtol=1e-12)
    np.testing.assert_allclose([o.pb for o in outs], [0.315181, 0.315181, 0.315181, 0.486857, 0.502321],
                               atol=2e-6)
    assert outs[4].pb == pytest.approx(1 - math.exp(-SG * 11.63), rel=1e-12)
    # the same history with a stronger body (u = 0.6) never breaks here; with u = 0.3 it breaks at event 0
    assert _run([15.0, 3.0, 8.0, 13.5, 9.2], 0.6, limestone)[0] is None
    assert _run([15.0, 3.0, 8.0, 13.5, 9.2], 0.3, limestone)[0] == 0
    # Pb equal to the strength breaks ("reaches it")
    x = -math.log(1 - 0.25) / SG
    assert stressing_outcome(0.0, EMIN + x, D, excess_probability(x, D, limestone), limestone).broke


def test_events_below_emin_never_break_and_leave_damage_unchanged(limestone):
    assert min_specific_energy(D, limestone) == pytest.approx(EMIN, rel=1e-12)
    rng = np.random.default_rng(7)
    below = rng.uniform(0.0, EMIN, 5000)
    below[:3] = (0.0, EMIN, np.nextafter(EMIN, 0.0))    # the threshold itself does not count
    for dmg in (0.0, 4.0, 30.0):
        for u in (0.0, 1e-12, 0.5):
            pb0 = excess_probability(dmg, D, limestone)
            for e in below:
                out = stressing_outcome(dmg, float(e), D, u, limestone)
                assert not out.counts and not out.broke
                assert out.e_damage_after_j_per_kg == dmg and out.pb == pb0
    # strength 0 breaks at the first event above Emin, never before
    assert stressing_outcome(0.0, np.nextafter(EMIN, 100.0), D, 0.0, limestone).broke
    h = accumulate_damage(np.concatenate((below, [EMIN + 1.0])), D, limestone, e_damage0_j_per_kg=2.0)
    assert np.all(h.e_cum[:-1] == 2.0) and h.e_cum[-1] == pytest.approx(3.0)


def test_breaking_frequency_is_pb_whatever_the_number_of_events(limestone):
    """u uniform: P(broken after events summing to Ecum) = Pb(Ecum), for one event or twenty."""
    rng = np.random.default_rng(11)
    n = 20000
    u = rng.random(n)
    one = [EMIN + 10.0]                       # Ecum = 10
    twenty = [EMIN + 0.5] * 20                # Ecum = 20 x 0.5 = 10, plus events below Emin in between
    twenty = [x for e in twenty for x in (e, 0.3 * EMIN)]
    p = 1 - math.exp(-SG * 10.0)
    for hist in (one, twenty):
        h = accumulate_damage(hist, D, limestone)
        broken = u <= h.breakage_probability.max()
        assert h.breakage_probability[-1] == pytest.approx(p, rel=1e-12)
        assert abs(broken.mean() - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_size_laws_by_hand(limestone):
    dref, emin_ref = 0.011, 15.8
    d = 1.0
    # paper: g = d/dref = 90.909, Emin = 15.8 * 90.909 = 1436.4
    law = as_size_law("paper", limestone)
    assert law.size_factor(d, dref) == pytest.approx(90.909091, rel=1e-6)
    assert min_specific_energy(d, limestone, "paper") == pytest.approx(1436.3636, rel=1e-6)
    # vogel_peukert: Emin = 15.8 / 90.909 = 0.1738
    assert min_specific_energy(d, limestone, "vogel_peukert") == pytest.approx(0.1738, rel=1e-6)
    # power, gamma = 0.5: g = 90.909^0.5 = 9.53463, Emin = 15.8 / 9.53463 = 1.65712
    pw = {"name": "power", "gamma": 0.5}
    assert as_size_law(pw).size_factor(d, dref) == pytest.approx(9.534626, rel=1e-6)
    assert min_specific_energy(d, limestone, pw) == pytest.approx(1.657118, rel=1e-6)
    # Pb at E = 5 J/kg: 1 - exp(-0.033 * 9.534626 * (5 - 1.657118)) = 1 - exp(-1.051815) = 0.650696
    assert breakage_probability(5.0, d, limestone, pw) == pytest.approx(0.650696, abs=2e-6)
    # tavares, d0 = 0.1 m, phi = 1: g = (1 + 0.1/0.011) / (1 + 0.1/1) = 10.090909 / 1.1 = 9.173554
    tv = SizeLaw("tavares", d0_m=0.1, phi=1.0)
    assert tv.size_factor(d, dref) == pytest.approx(9.173554, rel=1e-6)
    assert min_specific_energy(d, limestone, tv) == pytest.approx(15.8 * 1.1 / 10.090909, rel=1e-6)
    # above d0 it saturates at 1 + d0/dref = 10.0909; below it follows d/dref (d0 >> d)
    assert tv.size_factor(1e6, dref) == pytest.approx(10.090909, rel=1e-5)
    assert SizeLaw("tavares", d0_m=1e6, phi=1.0).size_factor(0.05, dref) == pytest.approx(0.05 / dref, rel=1e-4)
    # every law gives the laboratory values at the reference size
    for lw in ("paper", "vogel_peukert", pw, tv, SizeLaw("power", gamma=0.0)):
        assert min_specific_energy(dref, limestone, lw) == pytest.approx(emin_ref, rel=1e-12)
        assert breakage_probability(30.0, dref, limestone, lw) == pytest.approx(1 - math.exp(-0.033 * 14.2))
    # gamma = 1 is Vogel-Peukert; t10 = A Pb; the excess forms agree with the E'cum + E forms
    for e in (0.5, 3.0, 40.0):
        assert breakage_probability(e, d, limestone, {"name": "power", "gamma": 1.0}) == \
            pytest.approx(breakage_probability(e, d, limestone, "vogel_peukert"), rel=1e-12)
        x = max(e - min_specific_energy(d, limestone, tv), 0.0)
        assert excess_t10(x, d, limestone, tv) == pytest.approx(t10(e, d, limestone, tv), rel=1e-12)


def test_size_law_parameters_from_the_material_and_bad_values(limestone):
    mat = limestone.__class__(**{**limestone.__dict__, "size_law_gamma": 0.4, "size_law_d0_m": 0.2,
                                 "size_law_phi": 1.0})
    assert as_size_law("power", mat) == SizeLaw("power", gamma=0.4)
    assert as_size_law("tavares", mat) == SizeLaw("tavares", d0_m=0.2, phi=1.0)
    assert as_size_law({"name": "tavares", "d0_m": 0.5}, mat) == SizeLaw("tavares", d0_m=0.5, phi=1.0)
    bare = limestone.__class__(**{**limestone.__dict__, "size_law_gamma": None})
    with pytest.raises(ValueError, match="size law 'power' needs gamma"):
        as_size_law("power", bare)
    with pytest.raises(ValueError, match="must be one of"):
        breakage_probability(1.0, 1.0, limestone, "weibull")
    with pytest.raises(ValueError, match="gamma must lie in"):
        SizeLaw("power", gamma=-1.0)
    with pytest.raises(ValueError, match="strength must lie in"):
        stressing_outcome(0.0, 1.0, 1.0, 1.5, limestone)
    with pytest.raises(ValueError, match="unknown size law parameter"):
        as_size_law({"name": "power", "gamma": 1.0, "beta": 2.0})


def test_breakage_t10_rules_by_hand():
    from breakage_plugin import T10_RULES, breakage_t10
    mat = load_material("limestone")
    a = mat.t10_max
    assert T10_RULES == ("stressing", "pb", "beyond_strength")
    # "pb" and "stressing" (whose fragments are refined later, breakage_plugin.families): Eq. 9 with
    # Eq. 6's exponent, t10 = A Pb, whatever the strength
    assert breakage_t10(0.6, 0.2, mat) == pytest.approx(a * 0.6, rel=1e-15)
    assert breakage_t10(0.6, 0.2, mat, "stressing") == breakage_t10(0.6, 0.2, mat, "pb")
    assert breakage_t10(0.6, 0.5, mat, "pb") == pytest.approx(a * 0.6, rel=1e-15)
    # "beyond_strength": A (Pb - u)/(1 - u): 0 at the strength, A at Pb = 1, A Pb for u = 0
    assert breakage_t10(0.6, 0.5, mat, "beyond_strength") == pytest.approx(a * 0.2, rel=1e-12)
    assert breakage_t10(0.5, 0.5, mat, "beyond_strength") == 0.0
    assert breakage_t10(1.0, 0.7, mat, "beyond_strength") == pytest.approx(a, rel=1e-12)
    assert breakage_t10(0.6, 0.0, mat, "beyond_strength") == pytest.approx(a * 0.6, rel=1e-12)
    # = A [1 - exp(-(x - x_u))] with Pb = 1 - exp(-x), u = 1 - exp(-x_u)
    x, xu = 1.3, 0.4
    assert breakage_t10(-math.expm1(-x), -math.expm1(-xu), mat, "beyond_strength") == pytest.approx(
        a * -math.expm1(-(x - xu)), rel=1e-12)
    with pytest.raises(ValueError, match="t10 rule"):
        breakage_t10(0.6, 0.5, mat, "tavares")
    with pytest.raises(ValueError, match="strength"):
        breakage_t10(0.6, 1.5, mat, "pb")
