"""The refinement of a family of fragments (breakage_plugin.families): the t10 of the whole stressing.

Checked against hand values: a member the parent's own size refined at t10' has exactly the
progeny curve's passing fraction at x = 1/10, i.e. t10'; a family already past its target is not
refined; one that cannot reach it gets A.
"""
import math

import pytest

from breakage_plugin import load_material, progeny_passing
from breakage_plugin.families import Family, family_passing, refinement_t10

LIME = load_material("limestone")


def test_a_member_the_parents_size_passes_exactly_its_own_t10():
    for t in (0.05, 0.2, 0.4):
        assert family_passing([0.5], [2.0], 0.0, 2.0, 0.5, t, LIME) == pytest.approx(t, abs=1e-12)
        assert refinement_t10([0.5], [2.0], 0.0, 2.0, 0.5, t, LIME.t10_max, LIME) == pytest.approx(t, abs=2e-4)


def test_the_passing_fraction_is_the_mass_average_of_the_members_curves():
    sizes, masses = [0.4, 0.2, 0.04], [0.6, 0.3, 0.1]
    t = 0.3
    hand = (0.05 + 0.6 * progeny_passing(0.05 / 0.4, t, LIME) + 0.3 * progeny_passing(0.05 / 0.2, t, LIME) + 0.1) / 1.05
    assert family_passing(sizes, masses, 0.05, 1.05, 0.5, t, LIME) == pytest.approx(hand, rel=1e-12)


def test_a_family_past_its_target_is_left_alone_and_an_unreachable_one_gets_a():
    assert refinement_t10([0.1], [1.0], 0.5, 1.5, 0.5, 0.2, LIME.t10_max, LIME) == 0.0     # 1/3 passes already
    assert refinement_t10([0.5], [1.0], 0.0, 1.0, 0.5, 0.99, LIME.t10_max, LIME) == LIME.t10_max


def test_refinement_grows_with_the_target():
    got = [refinement_t10([0.45, 0.3], [0.7, 0.3], 0.0, 1.0, 0.5, t, LIME.t10_max, LIME) for t in (0.1, 0.2, 0.3, 0.4)]
    assert got == sorted(got) and got[0] > 0


def test_the_whole_stressing_adds_the_work_on_the_fragments_per_unit_parent_mass():
    f = Family(root_id=1, parent_mass_kg=10.0, parent_d_m=0.5, e_damage_j_per_kg=0.2, e_at_break_j_per_kg=5.0,
               e_min_j_per_kg=3.0, t10_first=0.01, external_work_j=40.0)
    assert f.e_cum_total_j_per_kg() == pytest.approx(0.2 + 5.0 + 4.0 - 3.0)
    assert math.isclose(Family(1, 10.0, 0.5, 0.0, 1.0, 3.0, 0.0).e_cum_total_j_per_kg(), 0.0)
