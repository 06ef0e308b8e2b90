"""A family of fragments lying at rest closes its stressing while the run goes on.

Pieces resting in their crater are loaded by the grains under them at every call (a resting
contact's approach jitters above zero), so a family is never quiet; its refinement then came only
with the run's end (a breakage made by the run's end: quick study, limestone D 1 m, h 16.5 m,
seed 1, refined at 0.80 s, its last step). ``RefiningMixin._at_rest`` closes it once every member is
slower than the run's rest speed. The mixin is driven here through the four methods it reads of
its host (yade_scripts/breakage/refining.py), with the refinement itself left out.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from breakage_plugin.families import Family
from yade_scripts.breakage.refining import QUIET_CALLS, RefiningMixin


class Host(RefiningMixin):
    def __init__(self, speed_m_per_s: float, rest_speed_m_per_s: float | None):
        self.params = {"end": {"rest_speed_m_per_s": rest_speed_m_per_s}} if rest_speed_m_per_s else {}
        self.registry = {1: SimpleNamespace(d_eq_m=0.4, mass_kg=80.0), 2: SimpleNamespace(d_eq_m=0.4, mass_kg=70.0)}
        self.tracker = SimpleNamespace(speed_fraction=0.1)
        self.speed = speed_m_per_s
        self._init_families()
        fam = Family(root_id=0, parent_mass_kg=160.0, parent_d_m=0.5, e_damage_j_per_kg=0.0,
                     e_at_break_j_per_kg=5.0, e_min_j_per_kg=4.0, t10_first=0.02)
        fam.members = {1: 80.0, 2: 70.0}
        self.families.append(fam)
        self._family_quiet[0] = 0
        self._family_dir[0] = (0.0, 0.0, -4.0)      # the parent fell
        self._refinement_rows = lambda fam, members: [("refined", fam.root_id, tuple(members))]

    def _rock_states(self, ids):
        n = len(ids)
        return np.full(n, 75.0), np.tile([self.speed, 0.0, 0.0], (n, 1)), np.zeros((n, 3))

    def calls_until_refined(self, max_calls: int = 5 * QUIET_CALLS):
        for call in range(1, max_calls + 1):
            self._family_quiet[0] = -1               # loaded from outside at every call (_family_sample)
            if self._families_due():
                return call
        return None


def test_a_loaded_family_at_rest_is_refined_during_the_run():
    assert Host(speed_m_per_s=0.01, rest_speed_m_per_s=0.22).calls_until_refined() == 1


def test_a_loaded_family_that_moves_is_not():
    assert Host(speed_m_per_s=1.0, rest_speed_m_per_s=0.22).calls_until_refined() is None


def test_without_a_rest_speed_the_loaded_family_stays_open():
    """A scene without the rest criterion (the drop-weight test): only quiet closes a family."""
    assert Host(speed_m_per_s=0.01, rest_speed_m_per_s=None).calls_until_refined() is None


class Mixed(Host):
    """Two pieces, one resting and one still moving: the rest check asks the moving one first
    once it has found it, and its answer is the all-members one."""

    def __init__(self, moving_id: int | None):
        super().__init__(speed_m_per_s=0.0, rest_speed_m_per_s=0.22)
        self.moving_id, self.asked = moving_id, []

    def _rock_states(self, ids):
        self.asked += list(ids)
        v = np.array([[1.0 if i == self.moving_id else 0.01, 0.0, 0.0] for i in ids])
        return np.full(len(ids), 75.0), v, np.zeros((len(ids), 3))


def test_the_rest_check_answers_for_all_members_and_asks_the_moving_one_first():
    h = Mixed(moving_id=2)
    assert not h._at_rest([1, 2], key=0) and h.asked == [1, 2]
    h.asked.clear()
    assert not h._at_rest([1, 2], key=0) and h.asked == [2]          # the moving one first, then stop
    h.moving_id = None                                                # now both rest
    h.asked.clear()
    assert h._at_rest([1, 2], key=0) and sorted(h.asked) == [1, 2]
    assert not Mixed(moving_id=1)._at_rest([1, 2], key=0)
