"""When a LIGGGHTS rockfall run may stop (params["end"]["criterion"]; the YADE scenes' rules).

* ``"max_time"``: at rest (rock kinetic energy below ``stop_ke_fraction`` of its initial value,
  after the first contact) or at ``max_time_s``.
* ``"impact_over"``: also as soon as every rock body is at rest or can no longer break, for
  ``checks`` consecutive checks (yade_scripts/run_end.py says how "cannot break" is judged; the same
  rule on the same callback quantities, from :mod:`liggghts_scripts.breakage`).
* ``"rest"`` (and any other name of a physical end): every rock body at rest (touching something
  and slower than ``rest_speed_m_per_s`` at its fastest point; under ``rest_rule`` "window", slower
  than it for 2 v_rest / g, yade_scripts/run_end.py ``RestRule``) or out of the domain, for ``checks``
  consecutive checks.

Under a physical criterion a run stopped by the time guard ``max_time_s`` is "cut": its
completion record says ``"cut": true`` (docs/engines.md).
"""
from __future__ import annotations

import numpy as np

from yade_scripts.run_end import RestRule   # pure Python: the same rest rule in both engines

PHYSICAL_CRITERIA_DEFAULT = "rest"


class EndCheck:
    """``update(...)`` returns the end reason (str) when the run may stop, else None."""

    def __init__(self, params: dict, breakage=None, z_top_m: float = 0.0):
        self.params = params
        end = params.get("end", {"criterion": "max_time"})
        self.criterion = end.get("criterion", "max_time")
        self.rest_speed = float(end.get("rest_speed_m_per_s", 0.0))
        self.checks_needed = int(end.get("checks", 2))
        self.rule = RestRule(end)
        self.energy_factor = float(end.get("energy_factor", 3.0))
        self.peak_fraction = float(end.get("peak_fraction", 0.5))
        self.g = float(params.get("gravity_m_per_s2", 9.81))
        self.breakage = breakage
        self.z_top_m = float(z_top_m)
        self.streak = 0
        self.last = {}

    def _specific_energy(self, info, ke_j: float, z_m: float) -> float:
        return ke_j / info.mass_kg + self.g * max(z_m - 0.5 * info.d_eq_m - self.z_top_m, 0.0)

    @property
    def rested(self):
        """The ids the rest rule judged at rest at the last check ("window"; None under "contact")."""
        return self.rule.rested

    def _body_done(self, now_s: float, bid, info, state, ke_j, touching: bool, outside: bool) -> str:
        r = state.row(bid)
        speed = float(np.linalg.norm(state["v"][r]) + np.linalg.norm(state["w"][r]) * 0.5 * info.d_eq_m)
        if outside:
            return "left_domain"
        if self.rule.at_rest((bid, info.mass_kg), speed < self.rest_speed, lambda: touching, now_s):
            return "at_rest"
        if self.criterion != "impact_over":
            return "active"
        b = self.breakage
        if b is None:
            return "active" if touching else "separating"
        e_now = self._specific_energy(info, ke_j, float(state["x"][r][2]))
        ratio = b.energy_ratio
        if b.event_rule == "impact" and b.tracker.is_open(bid):
            r_open = b.open_impact_ratio(bid, e_now)
            ratio = -1.0 if r_open is None else max(ratio, r_open)
        k = min(self.energy_factor * ratio, 1.0)
        if ratio <= 0.0 or not b.loading_peaked(bid, self.peak_fraction) or b.could_break(bid, k * e_now):
            return "active"
        return "cannot_break"

    def update(self, time_s: float, touched: bool, ke_fraction: float, bodies: list) -> str | None:
        """``bodies``: (id, info, state, kinetic energy, touching, outside) per rock body."""
        if touched and ke_fraction < self.params["stop_ke_fraction"]:
            return "rest"
        if touched and self.criterion != "max_time":
            if self.breakage is not None and self.breakage.replacement_pending():
                self.streak = 0
            else:
                counts = {"at_rest": 0, "cannot_break": 0, "separating": 0, "left_domain": 0, "active": 0}
                bodies = list(bodies)
                for args in bodies:
                    counts[self._body_done(float(time_s), *args)] += 1
                self.rule.close_check((args[0], args[1].mass_kg) for args in bodies)
                self.last = counts
                self.streak = self.streak + 1 if counts["active"] == 0 else 0
                if self.streak >= self.checks_needed:
                    return self.criterion if self.criterion == "impact_over" else "rest"
        if time_s >= self.params["max_time_s"]:
            return "max_time"
        return None

    def cut(self, reason: str) -> bool:
        """A physical criterion stopped by the time guard."""
        return reason == "max_time" and self.criterion != "max_time"
