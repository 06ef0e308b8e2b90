"""The families of fragments and their refinement once the stressing is over (either engine).

Under the default rules (event rule "impact_within": a body breaks during its loading, as soon as
the work so far reaches its strength; t10 rule "stressing") :class:`RefiningMixin`, part of
:class:`yade_scripts.breakage.callback.BreakageCallback`, makes the fineness follow the whole
stressing. Why and how the fineness then follows the whole stressing: ``breakage_plugin.families``.

* A breakage of a body outside any open family starts one (:meth:`_family_add`): its fragments,
  the parent's size, mass, damage, Emin, the energy at breakage, the fines it made; a breakage of
  a member hands its place to its fragments and adds its fines.
* Every sample, the loading power of each member's contacts with bodies outside the family
  (share x force x approach, where it loads) is added to the family's external work.
* A family's stressing is over once, for :data:`QUIET_CALLS` calls in a row, no member was loaded
  from outside and its members' centre of mass no longer moves into the ground (its velocity
  along the parent's at breakage is below the tracker's ``speed_fraction`` of that speed), or once
  every member is slower than the run's rest speed (:meth:`_at_rest`: pieces resting in their
  crater are loaded by the grains under them at every call, so they are never quiet; measured: a
  family of 5 pieces at rest from 0.1 s was refined only by the run's end at 0.80 s). Then
  its members at least d/10 across are broken once more with one common t10' (ledger
  ``cause`` = "refinement"), so that the family's expected mass finer than d/10 is
  A Pb(Ecum of the whole stressing).

The mixin reads the engine through four methods of its host: ``_rock_states(ids)`` (masses,
velocities and positions of rock bodies), ``_other_rock(sample)`` (the rock body on the other side
of a contact sample, or None), ``_clock()`` (step and time) and the host's registry, tracker,
material, size law and ledger; the YADE callback and ``liggghts_scripts.breakage`` provide them.
"""
from __future__ import annotations

import numpy as np

from breakage_plugin.families import Family, cumulative_pb, refinement_t10

#: calls (steps, at the default period) without external loading after which a family's stressing is over
QUIET_CALLS = 100


class RefiningMixin:
    """Families and refinements (module doc); needs the callback's registry, tracker and material."""

    def _init_families(self) -> None:
        self.families: list[Family] = []
        self._family_of: dict[int, Family] = {}
        self._family_quiet: dict[int, int] = {}     # root id -> calls without external loading
        self._family_dir: dict[int, tuple] = {}     # root id -> the parent's velocity at breakage
        self._rest_probe: dict[int, int] = {}       # root id -> the member _at_rest found moving last

    def _family_add(self, row: dict, fragment_ids: list, fines_mass_kg: float) -> None:
        """Book a replacement: a new family, or the member's place handed to its fragments (only
        under t10_rule "stressing" with a body broken during its loading)."""
        if not (self.within_impact and self.t10_rule == "stressing"):
            return
        pid = row["parent_id"]
        fam = self._family_of.pop(pid, None)
        if fam is None:
            fam = Family(root_id=pid, parent_mass_kg=row["parent_mass_kg"], parent_d_m=row["parent_d_m"],
                         e_damage_j_per_kg=row["e_damage_before_j_per_kg"],
                         e_at_break_j_per_kg=row["specific_energy_j_per_kg"], e_min_j_per_kg=row["e_min_j_per_kg"],
                         t10_first=row["t10"])
            self.families.append(fam)
            self._family_quiet[pid] = 0
            v = tuple(float(x) for x in self._rock_states(fragment_ids[:1])[1][0]) if fragment_ids else None
            self._family_dir[pid] = (row.get("parent_velocity") or (v if v is not None else (0.0, 0.0, 0.0)))
        else:
            fam.members.pop(pid, None)
        fam.passed_kg += fines_mass_kg
        cut = fam.parent_d_m / 10.0
        for i in fragment_ids:
            info = self.registry[i]
            if info.d_eq_m < cut:
                fam.passed_kg += info.mass_kg       # finer than d/10 already: it passes, whatever it does
            else:
                fam.members[i] = info.mass_kg
                self._family_of[i] = fam
        row["family_root"] = fam.root_id

    def _family_sample(self, bid: int, samples) -> None:
        """Add the loading work of ``bid``'s contacts with bodies outside its family (this interval)."""
        fam = self._family_of.get(bid)
        if fam is None or not samples:
            return
        work = 0.0
        for c in samples:
            rock = self._other_rock(c)
            if rock is not None and self._family_of.get(rock) is fam:
                continue
            p = c.power_w
            if p > 0.0:
                work += p
        if work > 0.0:
            fam.external_work_j += work * self._interval
            self._family_quiet[fam.root_id] = -1     # loaded in this call

    def _refinements_besides(self, broken: list, run_end: bool = False) -> list:
        """The refinement rows due now (:meth:`_families_due`) of bodies not already in ``broken``; at the
        run's end (``run_end``) the stressing of every open family is over."""
        if run_end:
            for fam in self.families:
                self._family_quiet[fam.root_id] = 10 ** 9
                self._family_dir[fam.root_id] = (0.0, 0.0, 0.0)
        breaking = {x["parent_id"] for x in broken}
        return [r for r in self._families_due() if r["parent_id"] not in breaking]

    def _families_due(self) -> list:
        """Rows of the refinements due now (the families whose stressing is over), or []."""
        rows = []
        for fam in list(self.families):
            q = self._family_quiet[fam.root_id] + 1
            self._family_quiet[fam.root_id] = q
            keeper = getattr(self, "keeper", None)
            members = [i for i in fam.members if i in self.registry and not (keeper is not None and keeper.is_parked(i))]
            if members and (q < QUIET_CALLS or self._moving_in(fam, members)) and not self._at_rest(members, fam.root_id):
                continue
            self.families.remove(fam)
            for i in members:
                self._family_of.pop(i, None)
            rows += self._refinement_rows(fam, members)
        return rows

    def _at_rest(self, members, key=None) -> bool:
        """Every member slower than the run's rest speed (``params["end"]["rest_speed_m_per_s"]``; False
        without one): a family lying in its crater is still loaded by the grains it rests on, so it is
        never quiet, and its stressing would otherwise close only with the run (module doc).

        Asked at every call while a family is open, so it stops at the first member still moving and
        asks that one first next time (``key``: the family); reading all members' states each call cost
        0.43 of a DEM step for 55 clump pieces (bench/bench_breakage_callback.py)."""
        rest = ((getattr(self, "params", None) or {}).get("end") or {}).get("rest_speed_m_per_s")
        if rest is None:
            return False
        rest = float(rest)
        probe = self._rest_probe

        def moving(i) -> bool:
            _, v, _ = self._rock_states([i])
            return not bool(np.linalg.norm(v, axis=1)[0] < rest)

        last = probe.get(key)
        if last is not None and last in members and moving(last):
            return False
        for i in members:
            if i != last and moving(i):
                probe[key] = i
                return False
        return True

    def _moving_in(self, fam: Family, members) -> bool:
        v0 = np.asarray(self._family_dir[fam.root_id], dtype=float)
        s0 = float(np.linalg.norm(v0))
        if not s0 > 0.0:
            return False
        m, v, _ = self._rock_states(members)
        v_cm = (m[:, None] * v).sum(axis=0) / m.sum()
        return float(v_cm @ v0) / s0 > self.tracker.speed_fraction * s0

    def _refinement_rows(self, fam: Family, members) -> list:
        """The ledger rows that break each member at least d/10 across with the common t10'."""
        e_cum = fam.e_cum_total_j_per_kg()
        target = self.material.t10_max * cumulative_pb(e_cum, fam.parent_d_m, self.material, self.size_law)
        fam_row = {"family_root": fam.root_id, "family_e_cum_j_per_kg": e_cum, "family_target_t10": target,
                   "family_external_work_j": fam.external_work_j}
        self.ledger.families.append(dict(fam_row, parent_mass_kg=fam.parent_mass_kg, parent_d_m=fam.parent_d_m,
                                         t10_first=fam.t10_first, members=len(members), time_s=self._clock()[1]))
        if not members:
            return []
        sizes = [self.registry[i].d_eq_m for i in members]
        masses = [self.registry[i].mass_kg for i in members]
        t10p = refinement_t10(sizes, masses, fam.passed_kg, fam.parent_mass_kg, fam.parent_d_m, target,
                              self.material.t10_max, self.material)
        fam.refined_t10 = t10p
        self.ledger.families[-1]["refinement_t10"] = t10p
        if not t10p > 0.0:
            return []
        rows = []
        step, now_s = self._clock()
        mass, _, pos = self._rock_states(members)
        for i, m_kg, p in zip(members, mass, pos):
            info = self.registry[i]
            rows.append(dict(step=step, time_s=now_s, parent_id=i, generation=info.generation,
                             parent_mass_kg=float(m_kg), parent_d_m=info.d_eq_m, specific_energy_j_per_kg=0.0,
                             e_damage_before_j_per_kg=info.e_damage_j_per_kg, e_cum_j_per_kg=info.e_damage_j_per_kg,
                             e_min_j_per_kg=self._emin(i, info.d_eq_m), e_excess_j_per_kg=0.0, pb=0.0,
                             strength=info.strength, t10=t10p, contact_x_m=p[0], contact_y_m=p[1],
                             contact_z_m=p[2] - 0.5 * info.d_eq_m, peak_force_n=0.0, cause="refinement", **fam_row))
        return rows
