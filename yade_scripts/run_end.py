"""When a rockfall run may stop (runs inside YADE): params["end"]["criterion"].

``"rest"`` (the default, :class:`AllAtRest`): the run ends by physics, at the first of
``params["end"]["checks"]`` consecutive monitor checks at which no fragment replacement is
pending and every rock body is at rest (it touches something and its fastest material point,
|v| + |w| d_eq / 2, is slower than ``rest_speed_m_per_s``) or has left the domain (parked,
yade_scripts/ground.py). A run still going at ``max_time_s`` is stopped there and recorded as
**cut** (completed.json ``cut: true``; the host's run.json status ``"cut"``): its outputs are
complete, but it did not end by physics, and no published result rests on it.

How one body is judged at rest, ``params["end"]["rest_rule"]`` (:class:`RestRule`): ``"contact"`` (the
default; touching something at the check, as above) or ``"window"`` (slower than the rest speed at every
check for 2 v_rest / g, the longest a body in free flight can stay that slow; contact not asked).

``"max_time"``: the run goes on to ``max_time_s`` (or rest of all rock kinetic energy), which
then is its intended end (not cut).

Criterion ``"impact_over"`` (an option: it ends a run before its fragments have come to rest),
checked by the rockfall monitor
every recording period after the first contact. The run ends at the first of
``params["end"]["checks"]`` consecutive checks at which no fragment replacement is pending
and every rock body is *done*:

* **at rest**: it touches something and its fastest material point, |v| + |w| r_b
  (r_b = d_eq / 2), is below ``rest_speed_m_per_s``; or
* **cannot break any more** (breakage on): its next impact could not break it. The
  specific energy an impact stores is taken to be at most k e (an estimate, not a bound:
  7 of the validation ensemble's 4,560 full runs ended by it during an open impact that the
  same block's record run, which asks for strength 0, carried on to a breaking energy;
  ``workflows/studies/surrogate_check.py``, docs/validation.md), with e = (kinetic energy, translation
  and rotation) / m + g max(z - d_eq / 2 - z_top, 0) the body's mechanical energy per unit
  mass above the bed's top (a body in flight keeps it until it lands; one resting on the
  top has none to release) and k = ``energy_factor`` times
  the largest ratio seen so far in the run of an event's E to v^2 / 2 of its body when the
  event began (the breakage callback's ``energy_ratio``: the first impact on a loose bed
  stores about 1e-3 of v^2 / 2, a rigid anvil about all of it). The body cannot break if
  an event of k e would not break it under the callback's own criterion
  (``stressing_outcome``: above Emin(d), Pb of its stored damage plus the excess reaching
  its strength). Under the default "impact" event rule one event is the whole impact, which
  in a loose bed can outlast the run: for a body whose impact is open, the test is on its
  loading work per unit mass so far plus k e, with the impact's own ratio in k too (its
  loading work so far over the mechanical energy it has lost since the impact began, once
  that loss is 5 % of v^2 / 2; before, the body stays active). Under "first_drop" the
  larger of k e and the open event's peak W counts, and its loading must have passed its
  peak: its last event's E at most ``peak_fraction`` (0.5) of its largest (a body without
  events passes; early in an impact the events still grow: a 0.5 m ls_sandstone block at
  22 m/s had events of 0.071, 0.011, 0.216, 0.137 J/kg in its first millisecond).
  No body counts as such before the run's first event has been evaluated (or, under
  "impact", its own open impact gives a ratio); or
* **separating** (breakage off): it touches nothing (in flight).

Criterion ``"first_impact"`` (a measurement, not a rockfall: ``rockfrag convergence``'s impact
tier, workflows/studies/convergence.py): the run ends as soon as the original block's first
impact event has closed and been evaluated by the breakage callback (its E1 is in events.csv),
or the block has broken; its ``end_reason`` is "first_impact" and it is not cut.

With breakage on, a body in flight is never "done" by separating alone: it falls back
with its energy. The run also ends at ``max_time_s`` (the old default end) or at rest of
all rock kinetic energy (``stop_ke_fraction``), whichever comes first; ``end_reason`` and
the counts of the last check go into the run's summary (completed.json, run.json).
"""
from __future__ import annotations

CRITERIA = ("rest", "impact_over", "max_time", "first_impact")
DEFAULT_CRITERION = "rest"
#: how "at rest" is judged for one body (``params["end"]["rest_rule"]``, :class:`RestRule`; the first is the default)
REST_RULES = ("contact", "window")
DEFAULT_REST_RULE = REST_RULES[0]


class RestRule:
    """Whether one rock body is at rest at a check (pure Python, both engines).

    ``"contact"``: slower than v_rest at its fastest point and touching something *at this check*.
    ``"window"``: slower than v_rest at every check for at least ``params["end"]["rest_window_s"]``
    (the host writes 2 v_rest / g: a velocity that changes by g t takes that long from -v_rest to
    +v_rest), in contact or not. A body in free flight cannot do that (its speed
    leaves the band within the window), so it has been supported; a body that rattles at a few
    mm/s on a pile of pieces, in and out of contact from one check to the next, is at rest by it,
    where "contact" needs every such body touching at the same checks (measured in a quick-study
    run, ls_sandstone D 0.5 m h 60 m seed 2 at 0.61-0.64 s: 15 to 31 of its 81 pieces slower than
    v_rest but touching nothing at a check, docs/scenes.md "Run end").

    A body thrown up at 0.2 m/s (v_rest 0.2 m/s), checked every 5 ms through its flight, is never at
    rest by the window (it is slow at every check from its launch to the apex and after); a body on
    a pile that touches nothing from 20 ms on but stays slow is at rest once the window has passed,
    where "contact" loses it:

    >>> end = {"rest_rule": "window", "rest_window_s": 2 * 0.2 / 9.81}
    >>> r, times = RestRule(end), [0.005 * k for k in range(1, 12)]
    >>> any(r.at_rest(("flight", None), abs(0.2 - 9.81 * t) < 0.2, lambda: False, t) for t in times)
    False
    >>> [r.at_rest(("pile", None), True, lambda: t < 0.02, t) for t in times][-4:]
    [False, False, True, True]
    >>> r.close_check([("pile", None)]); r.rested
    {'pile'}
    >>> c = RestRule({})
    >>> [c.at_rest(("pile", None), True, lambda: t < 0.02, t) for t in times][-4:], c.rested
    ([False, False, False, False], None)
    """

    def __init__(self, end: dict):
        self.rule = end.get("rest_rule", DEFAULT_REST_RULE)
        if self.rule not in REST_RULES:
            raise ValueError(f"rest_rule must be one of {REST_RULES}, got {self.rule!r}")
        self.window_s = float(end.get("rest_window_s", 0.0))
        self._since = {}
        self._rested_now = set()
        #: "window": the ids judged at rest at the last closed check (fragments.csv's "rest" stands in
        #: for contact with them); None under "contact", where contact at the instant decides
        self.rested = None if self.rule == "contact" else set()

    def at_rest(self, key, slow: bool, touching, now_s: float) -> bool:
        """``key``: (body id, a tag that tells a new body under a reused id apart); ``touching``: a
        callable, asked only by the "contact" rule (it is the costly part)."""
        if self.rule == "contact":
            return bool(slow) and bool(touching())
        if not slow:
            self._since.pop(key, None)
            return False
        rest = now_s - self._since.setdefault(key, now_s) >= self.window_s
        if rest:
            self._rested_now.add(key[0])
        return rest

    def close_check(self, keys) -> None:
        """The end of one check: forget the bodies not in ``keys`` (gone: replaced, or handed on) and
        publish the ids judged at rest at it as :attr:`rested`."""
        keys = set(keys)
        self._since = {k: t for k, t in self._since.items() if k in keys}
        if self.rested is not None:
            self.rested, self._rested_now = self._rested_now, set()


def fastest_point_speed_m_per_s(state, d_eq_m: float) -> float:
    """|v| + |w| d_eq / 2: an upper bound of the speed of any material point of a body."""
    return state.vel.norm() + state.angVel.norm() * 0.5 * d_eq_m


class AllAtRest:
    """The ``"rest"`` test (module doc). ``check()`` returns True when the run may end;
    ``last``: the counts of the last check (at_rest, left_domain, moving)."""

    def __init__(self, params: dict, registry, O, breakage=None, keeper=None):
        end = params.get("end", {})
        self.O = O
        self.registry = registry
        self.breakage = breakage
        self.keeper = keeper
        self.rest_speed_m_per_s = float(end["rest_speed_m_per_s"])
        self.checks_needed = int(end.get("checks", 2))
        self.rule = RestRule(end)
        self.streak = 0
        self.last = {}

    @property
    def rested(self):
        """The ids the rest rule judged at rest at the last check ("window"; None under "contact")."""
        return self.rule.rested

    def _touching(self, bid) -> bool:
        return any(i.isReal for cid in self.registry.contact_ids(bid) for i in self.O.bodies[cid].intrs())

    def check(self) -> bool:
        if self.breakage is not None and self.breakage.replacement_pending():
            self.streak = 0
            return False
        counts = {"at_rest": 0, "left_domain": 0, "moving": 0}
        now_s, keys = self.O.time, []
        for bid in self.registry.ids():
            if self.keeper is not None and self.keeper.is_parked(bid):
                counts["left_domain"] += 1
                continue
            s = self.O.bodies[bid].state
            slow = fastest_point_speed_m_per_s(s, self.registry[bid].d_eq_m) < self.rest_speed_m_per_s
            key = (bid, s.mass)
            keys.append(key)
            counts["at_rest" if self.rule.at_rest(key, slow, lambda: self._touching(bid), now_s) else "moving"] += 1
        self.rule.close_check(keys)
        self.last = counts
        self.streak = self.streak + 1 if counts["moving"] == 0 else 0
        return self.streak >= self.checks_needed


class FirstImpact:
    """The ``"first_impact"`` test (module doc): the block's first impact has been evaluated."""

    def __init__(self, registry, rock_id: int, breakage):
        if breakage is None:
            raise ValueError("end criterion 'first_impact' needs the breakage callback (breakage_enabled = true)")
        self.registry, self.rock_id, self.breakage = registry, rock_id, breakage
        self.last = {}

    def check(self) -> bool:
        return self.rock_id not in self.registry or self.breakage.has_evaluated_event(self.rock_id)


class ImpactOver:
    """The ``impact_over`` test (module doc). ``check()`` returns True when the run may end."""

    def __init__(self, params: dict, registry, O, breakage=None, z_top_m: float = 0.0):
        end = params.get("end", {})
        self.O = O
        self.registry = registry
        self.breakage = breakage
        self.g = float(params.get("gravity_m_per_s2", 9.81))
        self.z_top_m = float(z_top_m)
        self.rest_speed_m_per_s = float(end["rest_speed_m_per_s"])
        self.energy_factor = float(end.get("energy_factor", 3.0))
        self.peak_fraction = float(end.get("peak_fraction", 0.5))
        self.checks_needed = int(end.get("checks", 2))
        self.streak = 0
        self.last = {}

    def _specific_energy(self, b, info) -> float:
        s = b.state
        w = s.ori.conjugate() * s.angVel
        ke = 0.5 * s.mass * s.vel.squaredNorm() + 0.5 * sum(s.inertia[k] * w[k] ** 2 for k in range(3))
        # potential energy it can still release: the height of its lowest point (centroid - d_eq / 2) above the top
        return ke / s.mass + self.g * max(s.pos[2] - 0.5 * info.d_eq_m - self.z_top_m, 0.0)

    def _in_contact(self, bid) -> bool:
        O = self.O
        return any(i.isReal for cid in self.registry.contact_ids(bid) for i in O.bodies[cid].intrs())

    def check(self) -> bool:
        O = self.O
        if self.breakage is not None and self.breakage.replacement_pending():
            self.streak = 0
            return False
        counts = {"at_rest": 0, "cannot_break": 0, "separating": 0, "active": 0}
        for bid in self.registry.ids():
            b = O.bodies[bid]
            info = self.registry[bid]
            s = b.state
            touching = self._in_contact(bid)
            speed = s.vel.norm() + s.angVel.norm() * 0.5 * info.d_eq_m
            if touching and speed < self.rest_speed_m_per_s:
                counts["at_rest"] += 1
            elif self.breakage is not None:
                e_now = self._specific_energy(b, info)
                ratio = self.breakage.energy_ratio      # 0 until an event has been evaluated: wait for one
                if self.breakage.event_rule == "impact" and self.breakage.tracker.is_open(bid):
                    r_open = self.breakage.open_impact_ratio(bid, e_now)   # None: too early in the impact
                    ratio = -1.0 if r_open is None else max(ratio, r_open)
                k = min(self.energy_factor * ratio, 1.0)
                if (ratio <= 0.0 or not self.breakage.loading_peaked(bid, self.peak_fraction)
                        or self.breakage.could_break(bid, k * e_now)):
                    counts["active"] += 1
                else:
                    counts["cannot_break"] += 1
            elif not touching:
                counts["separating"] += 1
            else:
                counts["active"] += 1
        self.last = counts
        self.streak = self.streak + 1 if counts["active"] == 0 else 0
        return self.streak >= self.checks_needed

