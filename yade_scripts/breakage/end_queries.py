"""What the run end asks the breakage callback (either engine; yade_scripts/run_end.py).

:class:`RunEndQueries` is part of :class:`yade_scripts.breakage.callback.BreakageCallback` and of
``liggghts_scripts.breakage.LiggghtsBreakage`` (each gives ``_body_mass_kg(bid)``):
whether a replacement waits for its energy check, how much of a body's kinetic energy its
open impact has stored, whether its loading has peaked, and whether an event of a given
energy would break it under the callback's own criterion.
"""
from __future__ import annotations

from breakage_plugin.criterion import breaking_energy_bound_j_per_kg, stressing_outcome


class RunEndQueries:
    """The run end's questions (module doc); needs the callback's tracker, registry and criterion."""

    def replacement_pending(self) -> bool:
        """True between a replacement and the step after it (its energies not yet measured)."""
        return self._pending is not None

    def open_impact_ratio(self, bid: int, e_now_j_per_kg: float, min_lost_fraction: float = 0.05):
        """Under "impact", for a body whose impact is still open: its loading work per unit mass so
        far over the mechanical energy per unit mass it has lost since the impact began (v^2 / 2 at
        its start less ``e_now_j_per_kg``); None when no impact is open or it has lost less than
        ``min_lost_fraction`` of v^2 / 2 (too early to tell). The run end's k for an impact that
        in a loose bed can outlast the run (run end, yade_scripts/run_end.py)."""
        if self.event_rule != "impact" or not self.tracker.is_open(bid):
            return None
        v = self._open_speed.get(bid, 0.0)
        e0 = 0.5 * v * v
        lost = e0 - float(e_now_j_per_kg)
        if not (e0 > 0.0 and lost > min_lost_fraction * e0):
            return None
        m = self._body_mass_kg(bid)
        return self.tracker.open_energy_j(bid) / m / lost if m > 0.0 else None

    def loading_peaked(self, bid: int, fraction: float) -> bool:
        """True if the loading of body ``bid`` has passed its peak (run end, yade_scripts/run_end.py).

        Under the "impact" rule an event is the whole impact, and :meth:`could_break` adds what
        an open one has stored so far: always True. Under "first_drop" an impact is cut into events: the body has had
        no event, or its last event's E was at most ``fraction`` of its largest."""
        if self.event_rule == "impact":
            return True
        peak = self._event_max.get(bid)
        return peak is None or self._event_last[bid] <= fraction * peak

    def could_break(self, bid: int, e_available_j_per_kg: float) -> bool:
        """Whether an event of body ``bid`` of specific energy ``e_available_j_per_kg`` (plus the energy
        per unit mass of its open event so far under "impact"; the larger of the two under
        "first_drop") would break it: the criterion the events
        use (``stressing_outcome`` with the body's strength; run end, yade_scripts/run_end.py).
        A record-only run asks for the weakest body (strength 0): whether the event would still count
        (E > Emin), since every counting event moves Pb and so the outcome for some strength; it
        records until none can."""
        info = self.registry[bid]
        m = self._body_mass_kg(bid)
        so_far = self.tracker.open_energy_j(bid) / m if m > 0 else 0.0
        if self.event_rule == "impact":     # the open impact's energy so far plus what it may still store
            e = so_far + float(e_available_j_per_kg)
        else:
            e = max(float(e_available_j_per_kg), so_far)
        strength = 0.0 if self.record_only else info.strength
        if e < self._breaking_bound(bid, info.e_damage_j_per_kg, info.d_eq_m, strength):
            return False     # below the body's breaking energy: the exact test would say whole
        return stressing_outcome(info.e_damage_j_per_kg, e, info.d_eq_m, strength, self.material, self.size_law).broke

    def _breaking_bound(self, bid: int, e_damage: float, d_m: float, strength: float) -> float:
        """The body's ``breaking_energy_bound_j_per_kg``, kept until its damage, size or strength changes
        (asked for every loaded body at every step; cProfile put the exact criterion at half the callback,
        docs/breakage-callback.md, section 7)."""
        key = (e_damage, d_m, strength)
        hit = self._bound_cache.get(bid)
        if hit is None or hit[0] != key:
            bound = breaking_energy_bound_j_per_kg(e_damage, d_m, strength, self.material, self.size_law)
            hit = self._bound_cache[bid] = (key, bound)
        return hit[1]

