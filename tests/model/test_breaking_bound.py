"""The breaking-energy bound (criterion.breaking_energy_bound_j_per_kg) against the exact criterion.

The callback skips the exact test for any event below the bound, so the bound must never exceed
an energy that breaks the body (safe) and must sit within a hair of the smallest one (tight: a
bound of 0 would be safe and useless). ``_bad_bound`` drops Emin, as a wrong inverse would, and
the same checks reject it.
"""
import math

import numpy as np
import pytest

from breakage_plugin.criterion import (BOUND_MARGIN, breaking_energy_bound_j_per_kg, min_specific_energy,
                                       size_law_of, stressing_outcome)
from breakage_plugin.materials import load_material
from breakage_plugin.size_law import SizeLaw

LITHOLOGIES = ("limestone", "hs_sandstone", "ls_sandstone")
LAWS = ("vogel_peukert", "paper", SizeLaw("tavares", d0_m=0.03, phi=1.0), SizeLaw("power", gamma=0.5))


def _cases(n=120, seed=7):
    """Random bodies: damage, size, strength (0 and near 1 included)."""
    rng = np.random.default_rng(seed)
    d = 10.0 ** rng.uniform(-2.5, 0.7, n)
    u = np.concatenate([[0.0, 1e-12, 0.5, 1.0 - 1e-9], rng.uniform(0.0, 1.0, n - 4)])
    dmg = np.where(rng.uniform(size=n) < 0.3, 0.0, 10.0 ** rng.uniform(-3, 3, n))
    return list(zip(dmg.tolist(), d.tolist(), u.tolist()))


def _first_breaking_energy(dmg, d, u, mat, law):
    """The smallest event energy that breaks the body, by bisection on the exact criterion."""
    lo = 0.0
    hi = max(1.0, float(min_specific_energy(d, mat, law)))
    while not stressing_outcome(dmg, hi, d, u, mat, law).broke:
        hi *= 2.0
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        if stressing_outcome(dmg, mid, d, u, mat, law).broke:
            hi = mid
        else:
            lo = mid
    return hi


def _bad_bound(dmg, d, u, mat, law):
    """A wrong inverse (Emin left out): it can lie below the breaking energy yet far from it."""
    return max(-math.log1p(-u) / (mat.selection_s_kg_per_j * float(law.size_factor(d, mat.d_ref_m))) - dmg, 0.0)


def _check(bound_fn, lith, law):
    mat = load_material(lith)
    law = size_law_of(law, mat)
    for dmg, d, u in _cases():
        b = bound_fn(dmg, d, u, mat, law)
        e_break = _first_breaking_energy(dmg, d, u, mat, law)
        assert b <= e_break, (lith, law, dmg, d, u, b, e_break)                       # safe
        slack = (1e-6 + 1e-13 / (1.0 - u)) * (e_break + float(min_specific_energy(d, mat, law)) + dmg)
        assert e_break - b <= slack, (lith, law, dmg, d, u, b, e_break)               # tight


@pytest.mark.parametrize("lith", LITHOLOGIES)
@pytest.mark.parametrize("law", LAWS, ids=lambda x: getattr(x, "name", x))
def test_bound_is_safe_and_tight(lith, law):
    _check(breaking_energy_bound_j_per_kg, lith, law)


def test_a_wrong_inverse_fails_the_same_checks():
    with pytest.raises(AssertionError):
        _check(_bad_bound, "limestone", "vogel_peukert")


def test_no_bound_at_strength_one_or_unknown():
    mat = load_material("limestone")
    assert breaking_energy_bound_j_per_kg(0.0, 0.5, 1.0, mat) == 0.0
    assert breaking_energy_bound_j_per_kg(0.0, 0.5, float("nan"), mat) == 0.0


def test_margin_is_far_above_rounding():
    assert 1e-12 < BOUND_MARGIN < 1e-6
