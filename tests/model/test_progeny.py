"""t_n family (paper Eq. 10) and the interpolated progeny curve, against hand-computed values."""
import dataclasses
import math

import numpy as np
import pytest

from breakage_plugin.materials import load_material
from breakage_plugin.progeny import KNOT_N, TN_KEYS, progeny_passing, progeny_table, tail_exponent, tn

LITHOLOGIES = ("hs_sandstone", "limestone", "ls_sandstone")


@pytest.fixture(scope="module")
def closed_form():
    """Limestone with a t_n table whose incomplete beta has a closed form:
    alpha = 1 -> I_x(1, b) = 1 - (1 - x)^b ; beta = 1 -> I_x(a, 1) = x^a."""
    ab = {1.2: (1.0, 20.0), 1.5: (1.0, 8.0), 2.0: (1.0, 4.0), 4.0: (1.0, 2.0),
          25.0: (1.5, 1.0), 50.0: (2.0, 1.0), 75.0: (3.0, 1.0)}
    return dataclasses.replace(load_material("limestone"), name="closed_form", tn_alpha_beta=ab)


def test_keys():
    assert TN_KEYS == (1.2, 1.5, 2.0, 4.0, 10.0, 25.0, 50.0, 75.0)
    assert KNOT_N == (75.0, 50.0, 25.0, 10.0, 4.0, 2.0, 1.5, 1.2, 1.0)


def test_tn_closed_form(closed_form):
    # t10 = 0.2:  t1.2 = 1 - 0.8^20 = 0.988471 ; t1.5 = 1 - 0.8^8 = 1 - 0.167772 = 0.832228
    # t2 = 1 - 0.8^4 = 0.5904 ; t4 = 1 - 0.8^2 = 0.36 ; t25 = 0.2^1.5 = 0.0894427
    # t50 = 0.2^2 = 0.04 ; t75 = 0.2^3 = 0.008 ; t10 = 0.2
    got = tn(0.2, closed_form)
    want = {1.2: 0.988471, 1.5: 0.832228, 2.0: 0.5904, 4.0: 0.36, 10.0: 0.2,
            25.0: 0.0894427, 50.0: 0.04, 75.0: 0.008}
    assert list(got) == list(TN_KEYS)
    for n in TN_KEYS:
        assert got[n] == pytest.approx(want[n], abs=1e-6), n


def test_tn_limestone_note_values():
    # shared/notes/breakage-model.md §2: limestone at t10 = 0.2
    got = tn(0.2, "limestone")
    want = [0.975, 0.904, 0.789, 0.452, 0.2, 0.083, 0.034, 0.017]
    assert [round(got[n], 3) for n in TN_KEYS] == want


def test_tn_array_and_edges():
    t = np.array([0.0, 0.1, 1.0])
    got = tn(t, "limestone")
    for n in TN_KEYS:
        assert got[n].shape == (3,)
        assert got[n][0] == 0.0 and got[n][2] == 1.0


@pytest.mark.parametrize("name", LITHOLOGIES)
def test_tn_ordering(name):
    """t1.2 > t1.5 > t2 > t4 > t10 > t25 > t50 > t75 over t10 = 0.05 .. A, raw Eq. 10.

    Known exception (Table 3 as published): ls_sandstone's t1.2 drops below its
    t1.5 for t10 above about 0.598, by less than 1e-6; progeny_table enforces the order.
    """
    m = load_material(name)
    grid = np.linspace(0.05, m.t10_max, 60)
    v = np.stack([tn(grid, m)[n] for n in TN_KEYS], axis=1)
    d = np.diff(v, axis=1)  # must be < 0 for each consecutive pair
    if name == "ls_sandstone":
        crossed = grid > 0.5985
        assert crossed.any() and np.all(d[crossed, 0] > 0) and np.all(d[crossed, 0] < 1e-6)
        assert np.all(d[~crossed, 0] < 0)
        assert np.all(d[:, 1:] < 0)
        _, knots = progeny_table(grid, m)
        assert np.all(np.diff(knots, axis=1) >= 0)
        # enforcement lowers t1.5 to t1.2 (running minimum from the coarse end)
        assert np.all(knots[crossed, -3] == knots[crossed, -2])
    else:
        assert np.all(d < 0)


def test_tail_exponent_by_hand(closed_form):
    # A = 0.533: t50(A) = A^2, t75(A) = A^3 -> m = ln(t50/t75)/ln(1.5) = ln(1/0.533)/ln(1.5) = 1.551882
    assert tail_exponent(closed_form) == pytest.approx(1.551882, abs=1e-6)
    for name, m in zip(LITHOLOGIES, (0.966, 0.963, 0.442)):
        assert tail_exponent(name) == pytest.approx(m, abs=5e-4)


def test_passing_by_hand(closed_form):
    t = 0.2
    # knots reproduce t_n exactly
    for n, v in tn(t, closed_form).items():
        assert progeny_passing(1.0 / n, t, closed_form) == pytest.approx(v, rel=1e-12)
    # between d/4 and d/2, linear in ln x: x = 1/3
    # F = t4 + (t2 - t4) * ln(4/3)/ln(2) = 0.36 + 0.2304 * 0.415037 = 0.455625
    assert progeny_passing(1 / 3, t, closed_form) == pytest.approx(0.455625, abs=1e-6)
    # above d/1.2: x = 1/1.1: F = t1.2 + (1 - t1.2) ln(1.2/1.1)/ln(1.2)
    #   = 0.988471 + 0.011529 * 0.477231 = 0.993973
    assert progeny_passing(1 / 1.1, t, closed_form) == pytest.approx(0.993973, abs=1e-6)
    # tail: x = 1/150: F = t75 * (75/150)^m = 0.008 * 0.5^1.551882 = 0.0027285
    assert progeny_passing(1 / 150, t, closed_form) == pytest.approx(0.0027285, abs=1e-7)
    assert progeny_passing(0.0, t, closed_form) == 0.0
    assert progeny_passing(1.0, t, closed_form) == 1.0
    assert progeny_passing(3.0, t, closed_form) == 1.0


def test_no_breakage():
    x = np.array([0.0, 1e-3, 0.5, 0.999999, 1.0])
    np.testing.assert_array_equal(progeny_passing(x, 0.0, "limestone"), [0, 0, 0, 0, 1])


@pytest.mark.parametrize("name", LITHOLOGIES)
def test_passing_monotone_and_bounded(name):
    m = load_material(name)
    x = np.concatenate(([0.0], np.geomspace(1e-8, 1.0, 800), [1.5]))
    t = np.concatenate(([0.0], np.geomspace(1e-6, 1.0, 120)))
    f = progeny_passing(x[None, :], t[:, None], m)
    assert f.shape == (t.size, x.size)
    assert np.all((f >= 0.0) & (f <= 1.0))
    assert np.all(np.diff(f, axis=1) >= 0.0)  # in size
    assert np.all(np.diff(f, axis=0) >= 0.0)  # in t10
    # continuity at the knots (incl. the d/75 junction of the tail) for t10 > 0
    for n in KNOT_N[:-1]:
        lo = progeny_passing(1 / n * (1 - 1e-9), t[1:], m)
        hi = progeny_passing(1 / n * (1 + 1e-9), t[1:], m)
        assert np.max(np.abs(hi - lo)) < 1e-7
    # the tail goes to 0
    assert np.all(progeny_passing(1e-12, t, m) < 1e-4)


def test_scalar_types():
    assert isinstance(progeny_passing(0.5, 0.2, "limestone"), float)
    assert isinstance(tn(0.2, "limestone")[1.2], float)
    assert progeny_passing(np.array([0.5]), 0.2, "limestone").shape == (1,)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: tn(1.5, "limestone"), r"t10 must be finite and in \[0, 1\], got 1\.5"),
        (lambda: tn(-0.1, "limestone"), "t10"),
        (lambda: tn(float("nan"), "limestone"), "t10"),
        (lambda: progeny_passing(-0.5, 0.2, "limestone"), r"size_ratio .*-0\.5"),
        (lambda: progeny_passing([0.5, float("nan")], 0.2, "limestone"), "size_ratio"),
        (lambda: progeny_passing(0.5, 2.0, "limestone"), "t10"),
        (lambda: progeny_passing(0.5, 0.2, "steel"), "steel"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_closed_form_material_is_consistent(closed_form):
    # guard the fixture: betainc closed forms hold for a random t10
    t = 0.37
    got = tn(t, closed_form)
    assert got[2.0] == pytest.approx(1 - (1 - t) ** 4)
    assert got[50.0] == pytest.approx(t ** 2)
    assert math.isclose(got[10.0], t)


def test_ultimate_passing_is_the_progeny_at_a_mass_weighted():
    from breakage_plugin.progeny import progeny_passing, ultimate_passing
    mat = load_material("limestone")
    d = np.array([0.5, 0.1, 0.0133, 1.0, 2.0])
    one = ultimate_passing(d, [1.0], [3.0], mat)
    np.testing.assert_allclose(one, progeny_passing(d / 1.0, 0.533, mat), rtol=1e-14)
    assert one[1] == pytest.approx(0.533) and one[3] == 1.0 and one[4] == 1.0
    # two parents of 1 m (mass 1) and 0.5 m (mass 3): Fu = (F(d/1) + 3 F(d/0.5)) / 4
    two = ultimate_passing(d, [1.0, 0.5], [1.0, 3.0], mat)
    np.testing.assert_allclose(two, (progeny_passing(d, 0.533, mat) + 3 * progeny_passing(d / 0.5, 0.533, mat)) / 4)
    with pytest.raises(ValueError, match="parent"):
        ultimate_passing(d, [1.0], [0.0], mat)
