"""The replacement-breakage callback that runs between YADE steps (docs/breakage-callback.md).

Usage in a scene (the generated scene.py does this when params["breakage"]["enabled"])::

    from yade_scripts.breakage.callback import BreakageCallback
    breakage = BreakageCallback(O, params, registry, rng=draws.run_generator(params, 1), out_dir=".")
    O.engines += [PyRunner(command="breakage()", iterPeriod=params["breakage"]["period_steps"],
                           label="breakage_runner")]
    ...
    breakage.finish()

Every rock body gets one strength u, drawn from the run's generator when it is
created (the block at the start, each fragment when it is made; a stratified ensemble
may set the initial body's, ``initial_strength``). Each call:
(1) samples the loading power of every contact of every rock body
(``events``) and closes the stressing events that have ended (by the
event rule, default one event per impact); (2) for each closed event with
specific energy E and stored damage E'cum: an event with E <= Emin(d) changes
nothing; otherwise Ecum = E'cum + E - Emin (Eq. 7) and the body breaks iff
Pb(Ecum) >= u (Eq. 6, with the run's size law), else stores Ecum as its damage
(``breakage_plugin.criterion.stressing_outcome``); (3) broken bodies get t10 (Eq. 9), sampled progeny volumes
and Laguerre cells (``breakage_plugin``), and are replaced by their fragments
(``replace``: mass exact, rigid-body velocity field, no stored energy
created); (4) the step after a replacement, the scene's kinetic and elastic
energy are measured again from YADE's own new contacts and the ledger row is
completed; the time step is re-evaluated. See docs/breakage-callback.md.
"""
from __future__ import annotations

import math

import numpy as np

from yade.wrapper import Polyhedra, PyRunner

from breakage_plugin import as_material
from breakage_plugin.criterion import (DEFAULT_EMIN_SCALING, DEFAULT_T10_RULE, T10_RULES, breakage_t10,
                                       min_specific_energy, size_law_of, stressing_outcome)
from breakage_plugin.events import EVENT_RULES, ContactSample, EventTracker, stiffness_share

from ..draws import BreakageDraws
from .end_queries import RunEndQueries
from .energy import vec
from .ledger import BreakageLedger
from .refining import RefiningMixin
from .replace import FRAGMENT_RELEASES, REPRESENTATIONS, SMALL_REPRESENTATIONS
from .replacing import ReplacingMixin

#: the rule "impact" with a body broken within its open impact (see ``within_impact``)
WITHIN_IMPACT_RULE = "impact_within"

#: default minimum simulated fragment size, as a fraction of the largest initial rock body (d_eq)
DEFAULT_MIN_SIZE_FRACTION = 0.1
#: least callback calls between a flush and the next one asked for after a replacement
#: (BreakageCallback.flush_soon; calls, not wall time: docs/breakage-callback.md, section 6)
FLUSH_MIN_CALLS = 1000
#: stressing events below this fraction of Emin(d) are not written to events.csv (resting contacts)
EVENT_LOG_FRACTION = 1e-3


def silence_polyhedra_warnings():
    """Silence ``Polyhedra_support.cpp ... Unhandled switch case`` (touching faces), keep errors."""
    try:
        from yade import log
        log.setLevel("Polyhedra_support.cpp", log.ERROR)
    except Exception:   # older YADE without the per-file logger
        pass


class BreakageCallback(ReplacingMixin, RefiningMixin, RunEndQueries):
    """Breakage between YADE steps. ``__call__`` from a PyRunner; ``finish()`` at the end of the run.

    ``params["breakage"]`` keys: ``enabled``, ``period_steps``, ``min_fragment_size_m``
    (None/absent: 0.1 x the largest initial rock d_eq), ``size_law`` (a name or a dict with
    the law's parameters, see ``breakage_plugin/size_law.py``; ``emin_scaling`` is read when
    it is absent), ``event_rule`` ("impact" or "first_drop"), ``t10_rule`` ("pb" or
    "beyond_strength", ``breakage_plugin.breakage_t10``), ``record_only`` (track and
    record events, never break), ``representation`` ("polyhedron", "sphere",
    "clump", "polyhedron_above"), optional ``sphere_below_m`` and ``small_representation``
    ("sphere" or "clump", for "polyhedron_above"), ``clump_max_spheres`` (5), ``volume_tol``
    (relative tolerance of the cells' volumes against the sampled fragment volumes, 1e-3),
    ``end_drop`` ("first_drop" end, 0.1), ``end_fraction`` and ``speed_fraction`` ("impact" end, 0.1 each),
    ``crush_fraction`` (0.5), ``flush_every_calls`` (calls between flushes, 1000; files are also
    written after a breakage, unless they were less than :data:`FLUSH_MIN_CALLS` calls ago; the periodic
    flush is skipped when no table has grown since the last).
    ``params["material"]``: the lithology (Material.to_dict()).

    Bodies of generation 0 are also tracked with the other event rule (``event_rules.csv``),
    so one run shows how the intact block's event energy depends on the rule.
    """

    def __init__(self, O, params: dict, registry, rng, out_dir: str = ".", runner_label: str = "breakage_runner",
                 contact_law=None):
        self.O = O
        #: the scene's RockContactLaw: it reads the rock contacts earlier in the same step, before Newton, and
        #: :meth:`_samples` takes its reads instead of reading every interaction again (None: read here)
        self.contact_law = contact_law
        self.params = params
        self.registry = registry
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.draws = BreakageDraws(params, rng)     # which numbers each body gets (draws.py: stream or lineage)
        b = dict(params.get("breakage", {}))
        self.material = as_material(params["material"])
        self.size_law = size_law_of(b.get("size_law", b.get("emin_scaling", DEFAULT_EMIN_SCALING)), self.material)
        self.emin_scaling = self.size_law                            # the criterion functions' argument
        rule = b.get("event_rule", WITHIN_IMPACT_RULE)
        if rule not in EVENT_RULES + (WITHIN_IMPACT_RULE,):
            raise ValueError(f"params['breakage']['event_rule'] must be one of {EVENT_RULES + (WITHIN_IMPACT_RULE,)}, "
                             f"got {rule!r}")
        #: "impact_within": the impact's events, and a body breaks within its open impact as soon as
        #: the loading work so far breaks it (the fast-breakage anchors break when the accumulated
        #: energy passes the strength) instead of when the impact ends
        self.within_impact = rule == WITHIN_IMPACT_RULE
        self.event_rule = "impact" if self.within_impact else rule
        self.t10_rule = b.get("t10_rule", DEFAULT_T10_RULE)
        if self.t10_rule not in T10_RULES:
            raise ValueError(f"params['breakage']['t10_rule'] must be one of {T10_RULES}, got {self.t10_rule!r}")
        self.record_only = bool(b.get("record_only", False))
        self.representation = b.get("representation", "polyhedron")
        if self.representation not in REPRESENTATIONS:
            raise ValueError(f"params['breakage']['representation'] must be one of {REPRESENTATIONS}, "
                             f"got {self.representation!r}")
        d0 = max((registry[i].d_eq_m for i in registry.ids()), default=0.0)
        ms = b.get("min_fragment_size_m")
        self.min_size_m = float(ms) if ms is not None else DEFAULT_MIN_SIZE_FRACTION * d0
        if not (self.min_size_m > 0 and math.isfinite(self.min_size_m)):
            raise ValueError(f"params['breakage']['min_fragment_size_m'] must be > 0, got {ms!r}")
        self.sphere_below_m = float(b.get("sphere_below_m", 0.3 * d0))
        self.small_representation = b.get("small_representation", "sphere")
        if self.small_representation not in SMALL_REPRESENTATIONS:
            raise ValueError(f"params['breakage']['small_representation'] must be one of {SMALL_REPRESENTATIONS}, "
                             f"got {self.small_representation!r}")
        self.clump_max_spheres = int(b.get("clump_max_spheres", 5))
        self.fragment_release = b.get("fragment_release", FRAGMENT_RELEASES[0])
        if self.fragment_release not in FRAGMENT_RELEASES:
            raise ValueError(f"params['breakage']['fragment_release'] must be one of {FRAGMENT_RELEASES}, "
                             f"got {self.fragment_release!r}")
        self.released_j = 0.0         # the parents' contact energy given to fragments (fragment_release)
        self.volume_tol = float(b.get("volume_tol", 1e-3))   # cells' volumes within this of the sampled ones
        self.crush_fraction = float(b.get("crush_fraction", 0.5))
        self.flush_every_calls = int(b.get("flush_every_calls", 1000))
        if self.flush_every_calls < 1:
            raise ValueError(f"params['breakage']['flush_every_calls'] must be >= 1, got {self.flush_every_calls!r}")
        self.move_runner = bool(b.get("move_runner_before_newton", True))
        self._velocity_leads = True
        ends = dict(end_drop=float(b.get("end_drop", 0.1)), end_fraction=float(b.get("end_fraction", 0.1)),
                    speed_fraction=float(b.get("speed_fraction", 0.1)))
        self.tracker = EventTracker(rule=self.event_rule, **ends)
        other = next(r for r in EVENT_RULES if r != self.event_rule)
        self.compare_tracker = EventTracker(rule=other, **ends)   # generation-0 bodies only (event_rules.csv)
        self.ledger = BreakageLedger(out_dir)
        self.runner_label = runner_label
        self._young_rock = float(self.material.young_pa)
        self._share_cache: dict = {}
        self._mass_cache: dict = {}      # rock body id -> its mass (kg), see _body_mass_kg
        self._emin_cache: dict = {}
        self._bound_cache: dict = {}      # body id -> ((damage, d, strength), breaking-energy bound), end_queries.py
        self._flushed_call = -FLUSH_MIN_CALLS   # the call of the last flush, and the tables' sizes then
        self._flushed_sizes = None
        self._last_time = float(O.time)
        self.replace_wall_s = 0.0     # wall time spent replacing bodies (breakage.json, not ledger.csv)
        self.replace_wall_s_each: list[float] = []    # per replacement, in ledger order (breakage.json)
        self._pending = None          # rows waiting for the "after" energies of the next step
        self.energy_failure = None    # the first failed energy check's message (check_energy raises it)
        self._sphere_mat = None
        self.initial_mass_kg = math.fsum(O.bodies[i].state.mass for i in registry.ids())
        self.fines_mass_kg = 0.0
        self.n_calls = 0
        #: largest ratio, over the events so far, of an event's E to the body's v^2 / 2 when it began
        #: (how much of its kinetic energy per unit mass an impact stored; run end, yade_scripts/run_end.py)
        self.energy_ratio = 0.0
        self._open_speed: dict = {}
        self._event_last: dict = {}       # body id -> E of its last evaluated event (J/kg)
        self._event_max: dict = {}        # body id -> largest E of its events (J/kg)
        self.max_generation = max((registry[i].generation for i in registry.ids()), default=0)
        self.draws.name_initial(registry)
        given = b.get("initial_strength")
        if given is not None:
            # a stratified ensemble sets the initial body's strength (rockfrag validate --replicates); it is
            # still drawn above, from the run's breakage stream, which the given strength keys (draws.py)
            if not (0.0 <= float(given) < 1.0):
                raise ValueError(f"params['breakage']['initial_strength'] must be in [0, 1), got {given!r}")
            for i in registry.ids():
                self.registry[i].strength = float(given)
        self._init_families()
        self._interval = 0.0
        self.keeper = None            # the scene's DomainKeeper, if any: parked bodies are not refined
        silence_polyhedra_warnings()
        from .. import runtime
        runtime.add_guard("breakage_energy", self.check_energy)   # a replacement that made energy fails the run

    # ------------------------------------------------------------------ sampling
    def _share(self, oid: int) -> float:
        """The share of a contact's energy that goes to the rock body, against body ``oid`` (kept per body)."""
        s = self._share_cache.get(oid)
        if s is not None:
            return s
        other = self.O.bodies[oid]
        if not other.dynamic:
            s = 1.0
        elif oid in self.registry:
            s = 0.5
        else:
            e_other = float(getattr(other.material, "young", 0.0) or 0.0)
            if isinstance(other.shape, Polyhedra):   # contact.py convention: PolyhedraMat.young = E / d_eq
                e_other *= (6.0 * other.shape.GetVolume() / math.pi) ** (1.0 / 3.0)
            s = stiffness_share(self._young_rock, e_other) if e_other > 0 else 1.0
        self._share_cache[oid] = s
        return s

    def _samples(self, bid: int) -> list:
        """The contact samples of rock body ``bid`` this step: each contact's normal force, the rate at
        which the other body approaches along it, the energy share and the contact point."""
        O = self.O
        law = self.contact_law
        if law is not None and law.reads_iter == O.iter and not self._velocity_leads:
            return self._samples_read(bid, law)
        st = O.bodies[bid].state          # the rock body's motion (a clump's, for its member spheres)
        out = []
        for cid in self.registry.contact_ids(bid):
            self._sample_all(st, cid, out)
        return out

    def _sample_all(self, st, cid: int, out: list) -> None:
        """Append the samples of every real interaction of contact body ``cid``, read from YADE."""
        for i in self.O.bodies[cid].intrs():
            if i.isReal:
                self._sample(st, cid, i, out)

    def _sample(self, st, cid: int, i, out: list) -> None:
        """Append the sample of interaction ``i`` of contact body ``cid`` (motion ``st``) if it carries a force."""
        O = self.O
        fn = i.phys.normalForce
        fmag = fn.norm()
        if not fmag > 0:
            return
        other_id = i.id1 if i.id2 == cid else i.id2
        ob = O.bodies[other_id]
        f_on_b = fn if i.id2 == cid else -fn
        c = i.geom.contactPoint
        os_ = (O.bodies[ob.clumpId] if ob.isClumpMember else ob).state
        v_b = st.vel + st.angVel.cross(c - st.pos)
        v_o = os_.vel + os_.angVel.cross(c - os_.pos)
        approach = f_on_b.dot(v_o - v_b) / fmag
        out.append(ContactSample(other_id=other_id, force_n=float(fmag), approach_m_per_s=float(approach),
                                 share=self._share(other_id), point=(c[0], c[1], c[2])))

    def _samples_read(self, bid: int, law) -> list:
        """:meth:`_samples` from the contact law's reads of this step (the same forces, points and
        velocities, read before Newton as here, in the same order); a contact the law leaves to YADE
        (ViscElPhys), or of a body the law has not seen this step, is read here."""
        O = self.O
        out = []
        reads, cache = law.reads, self._share_cache
        for cid in self.registry.contact_ids(bid):
            keys = law.read_order.get(cid)
            if keys is None:
                self._sample_all(O.bodies[bid].state, cid, out)
                continue
            for key in keys:
                r = reads.get(key)
                if r is None:
                    self._sample(O.bodies[bid].state, cid, O.interactions[key[0], key[1]], out)
                    continue
                fn, c, v1, v2 = r
                fmag = fn.norm()
                if not fmag > 0:
                    continue
                if key[1] == cid:
                    other_id, f_on_b, v_b, v_o = key[0], fn, v2, v1
                else:
                    other_id, f_on_b, v_b, v_o = key[1], -fn, v1, v2
                approach = f_on_b.dot(v_o - v_b) / fmag
                share = cache.get(other_id)
                out.append(ContactSample(other_id=other_id, force_n=float(fmag), approach_m_per_s=float(approach),
                                         share=share if share is not None else self._share(other_id),
                                         point=(c[0], c[1], c[2])))
        return out

    def _loaded(self, bid: int, forces) -> bool:
        """Whether any body carrying the contacts of ``bid`` has a force on it this step."""
        return any(forces.f(cid).squaredNorm() != 0.0 for cid in self.registry.contact_ids(bid))

    # ------------------------------------------------------------------ main entry
    def _place_runner(self):
        """Move the breakage PyRunner in front of NewtonIntegrator (once, at the first call).

        YADE 2023.02a aborts with "malloc(): unaligned fastbin chunk detected" in some runs of
        the generated drop-weight scene (O.trackEnergy on) when any PyRunner, even
        ``PyRunner("pass")``, follows NewtonIntegrator (measured: 2 of 10 runs; 0 of 6 with the
        runner before it, 0 of 10 without it). Assigning O.engines from inside the loop is
        deferred by YADE to the end of the step. Sampling before Newton changes the leapfrog
        bookkeeping (velocity_leads=False in the tracker).
        """
        O = self.O
        engines = list(O.engines)
        names = [type(e).__name__ for e in engines]
        r = self._runner()
        if r is None or "NewtonIntegrator" not in names:
            self._velocity_leads = True
            return
        i_r = next(k for k, e in enumerate(engines) if e is r or (isinstance(e, PyRunner) and e.label == r.label))
        i_n = names.index("NewtonIntegrator")
        if i_r < i_n:
            self._velocity_leads = False
            return
        if not self.move_runner:
            self._velocity_leads = True
            return
        runner = engines.pop(i_r)
        engines.insert(i_n, runner)
        O.engines = engines
        self._velocity_leads = True    # this first sample was taken after Newton; later ones before it
        self._moved = True

    def __call__(self):
        O = self.O
        self.n_calls += 1
        if self.n_calls == 1:
            self._place_runner()
        elif getattr(self, "_moved", False):
            self._velocity_leads = False
        now = float(O.time)
        interval = now - self._last_time
        dt = float(O.dt)
        if not interval > 0:
            interval = dt
        self._interval = interval
        if self._pending is not None:
            self._complete_pending()
        ended = []
        forces = O.forces
        for bid in self.registry.ids():
            # no force on the body and no open event: nothing to sample (saves touching its interactions)
            compare = self.registry[bid].generation == 0
            if not self.tracker.is_open(bid) and not (compare and self.compare_tracker.is_open(bid)) \
                    and not self._loaded(bid, forces):
                continue
            if not self.tracker.is_open(bid):
                self._open_speed[bid] = float(O.bodies[bid].state.vel.norm())
            samples = self._samples(bid)
            vel = O.bodies[bid].state.vel
            vel = (vel[0], vel[1], vel[2])
            self._family_sample(bid, samples)
            ev = self.tracker.update(bid, samples, interval, now, dt, self._velocity_leads, vel)
            # a record-only run records whole impacts: it asks what they would break (run_end.py), never stops one
            if (ev is None and self.within_impact and not self.record_only and self.tracker.is_open(bid)
                    and self.could_break(bid, 0.0)):
                ev = self.tracker.close(bid, now)   # the loading work so far breaks it: the event ends here
            if ev is not None:
                ended.append(ev)
                self._record_rule(ev, primary=True)
            if compare:
                cev = self.compare_tracker.update(bid, samples, interval, now, dt, self._velocity_leads, vel)
                if cev is not None:
                    self._record_rule(cev, primary=False)
        broken = []
        for ev in ended:
            row = self._evaluate(ev)
            if row is not None:
                broken.append(row)
        if self.families and self._pending is None:
            broken += self._refinements_besides(broken)
        if broken:
            self._replace_batch(broken)
        self._last_time = now
        if self.n_calls % self.flush_every_calls == 0 and self._table_sizes() != self._flushed_sizes:
            self.flush(reuse=True)      # the periodic flush, when a table has grown since the last one

    # ------------------------------------------------------------------ the engine, as refining.py reads it
    def _rock_states(self, ids):
        """Masses (n,), velocities (n, 3) and centroids (n, 3) of the rock bodies ``ids``."""
        bodies = self.O.bodies
        states = [bodies[i].state for i in ids]
        return (np.array([s.mass for s in states], dtype=float),
                np.array([vec(s.vel) for s in states], dtype=float).reshape(-1, 3),
                np.array([vec(s.pos) for s in states], dtype=float).reshape(-1, 3))

    def _other_rock(self, sample):
        """The body on the other side of a contact sample (a clump member's clump)."""
        ob = self.O.bodies[sample.other_id]
        return ob.clumpId if ob.isClumpMember else sample.other_id

    def _clock(self):
        return self.O.iter, float(self.O.time)

    def _body_mass_kg(self, bid) -> float:
        """The rock body's mass (YADE's, read once: replace.py sets it when it makes the body; asked for every
        loaded body at every step)."""
        m = self._mass_cache.get(bid)
        if m is None:
            m = self._mass_cache[bid] = float(self.O.bodies[bid].state.mass)
        return m

    def _emin(self, bid, d):
        e = self._emin_cache.get(bid)
        if e is None:
            e = self._emin_cache[bid] = min_specific_energy(d, self.material, self.emin_scaling)
        return e

    def _record_rule(self, ev, primary: bool, truncated: bool = False):
        """event_rules.csv row: an event of a generation-0 body under one of the two rules."""
        info = self.registry[ev.body_id] if ev.body_id in self.registry else None
        if info is None or info.generation != 0:
            return
        m = float(self.O.bodies[ev.body_id].state.mass)
        self.ledger.rules.append(dict(
            rule=ev.rule, primary=int(primary), truncated=int(truncated), body_id=ev.body_id,
            t_start_s=ev.t_start_s, t_end_s=ev.t_end_s, mass_kg=m, d_m=info.d_eq_m, work_j=ev.work_j,
            specific_energy_j_per_kg=ev.work_j / m, peak_work_j=ev.peak_work_j,
            loading_work_j=ev.loading_work_j, n_contacts_max=ev.n_contacts_max))

    def _evaluate(self, ev):
        """Apply one finished event to its body (strength criterion); return a partial ledger row if it breaks."""
        O = self.O
        info = self.registry[ev.body_id]
        m = float(O.bodies[ev.body_id].state.mass)
        d = info.d_eq_m
        e = ev.specific_energy_j_per_kg(m)
        dmg = info.e_damage_j_per_kg
        emin = self._emin(ev.body_id, d)
        v_open = self._open_speed.pop(ev.body_id, 0.0)
        if e < EVENT_LOG_FRACTION * emin:
            return None   # far below Emin: the event does not count (damage unchanged, no breakage), not logged
        if v_open > 0.0:                       # the run end's bookkeeping (yade_scripts/run_end.py)
            self.energy_ratio = max(self.energy_ratio, e / (0.5 * v_open * v_open))
        self._event_last[ev.body_id] = e
        self._event_max[ev.body_id] = max(e, self._event_max.get(ev.body_id, 0.0))
        out = stressing_outcome(dmg, e, d, info.strength, self.material, self.size_law)
        broke = out.broke and not self.record_only
        self.ledger.events.append(dict(
            step=O.iter, time_s=float(O.time), t_start_s=ev.t_start_s, body_id=ev.body_id,
            generation=info.generation, mass_kg=m, d_m=d, rule=ev.rule, work_j=ev.work_j,
            peak_work_j=ev.peak_work_j, loading_work_j=ev.loading_work_j, n_contacts_max=ev.n_contacts_max,
            specific_energy_j_per_kg=e, e_damage_before_j_per_kg=dmg, e_cum_j_per_kg=dmg + e,
            e_min_j_per_kg=emin, e_excess_j_per_kg=out.e_excess_j_per_kg, counts=int(out.counts), pb=out.pb,
            strength=info.strength, broke=int(broke)))
        if not broke:
            info.e_damage_j_per_kg = out.e_damage_after_j_per_kg
            return None
        return dict(
            step=O.iter, time_s=float(O.time), parent_id=ev.body_id, generation=info.generation,
            parent_mass_kg=m, parent_d_m=d, specific_energy_j_per_kg=e, e_damage_before_j_per_kg=dmg,
            e_cum_j_per_kg=dmg + e, e_min_j_per_kg=emin, e_excess_j_per_kg=out.e_excess_j_per_kg, pb=out.pb,
            strength=info.strength, t10=breakage_t10(out.pb, info.strength, self.material, self.t10_rule),
            contact_x_m=ev.contact_point[0], contact_y_m=ev.contact_point[1], contact_z_m=ev.contact_point[2],
            peak_force_n=ev.peak_force_n, cause="strength",
            parent_velocity=tuple(float(x) for x in O.bodies[ev.body_id].state.vel),
        )

    def has_evaluated_event(self, bid: int) -> bool:
        """Has an event of body ``bid`` closed and been evaluated (at least EVENT_LOG_FRACTION of its Emin)?"""
        return bid in self._event_max

    # ------------------------------------------------------------------ outputs
    def summary(self) -> dict:
        O = self.O
        body_mass = math.fsum(O.bodies[i].state.mass for i in self.registry.ids())
        final = body_mass + self.fines_mass_kg
        return dict(
            initial_rock_mass_kg=self.initial_mass_kg, final_body_mass_kg=body_mass,
            fines_mass_kg=self.fines_mass_kg, final_total_mass_kg=final,
            mass_rel_error=(final - self.initial_mass_kg) / self.initial_mass_kg if self.initial_mass_kg else 0.0,
            n_breakages=len(self.ledger.ledger), n_events=len(self.ledger.events),
            n_rock_bodies=len(self.registry), max_generation=self.max_generation,
            min_fragment_size_m=self.min_size_m, representation=self.representation,
            size_law=self.size_law.to_dict(), event_rule=WITHIN_IMPACT_RULE if self.within_impact else self.event_rule,
            t10_rule=self.t10_rule, record_only=self.record_only,
            calls=self.n_calls, time_s=float(O.time), steps=int(O.iter),
            replace_wall_s=self.replace_wall_s, replace_wall_s_each=list(self.replace_wall_s_each),
            n_refinements=sum(1 for r in self.ledger.ledger if r.get("cause") == "refinement"),
            n_families=len(self.ledger.families),
            n_potential_kept=getattr(self, "n_potential_kept", 0),   # replace.py, item 7
            fragment_release=self.fragment_release, released_j=self.released_j,
        )

    def flush(self, reuse: bool = False):
        """Write the breakage files (``reuse``: a flush during the run, ledger.py's module doc)."""
        self.ledger.flush(self.summary(), reuse=reuse)
        self._flushed_call = self.n_calls
        self._flushed_sizes = self._table_sizes()

    def _table_sizes(self) -> tuple:
        led = self.ledger
        return len(led.ledger), len(led.events), len(led.fines), len(led.rules), len(led.families), self._pending is None

    def flush_soon(self):
        """Flush unless the files were written less than :data:`FLUSH_MIN_CALLS` calls ago: each flush
        rewrites the growing tables whole, and after every replacement of a breaking cascade it took
        13 % of the step thread's Python samples (py-spy, limestone D 0.5 m, h 60 m); the run's end
        writes everything."""
        if self.n_calls - self._flushed_call >= FLUSH_MIN_CALLS:
            self.flush(reuse=True)

    def finish(self):
        """Close the events still open (evaluated like any other), complete a pending row, write every file."""
        if self._pending is not None:
            self._complete_pending()
        now = float(self.O.time)
        broken = []
        for bid in self.tracker.open_ids():
            if bid not in self.registry:
                continue
            ev = self.tracker.close(bid, now)
            if ev is None:
                continue
            self._record_rule(ev, primary=True, truncated=True)
            row = self._evaluate(ev)
            if row is not None:
                broken.append(row)
        broken += self._refinements_besides(broken, run_end=True)   # open families' stressing ends with the run
        for bid in self.compare_tracker.open_ids():
            cev = self.compare_tracker.close(bid, now)
            if cev is not None:
                self._record_rule(cev, primary=False, truncated=True)
        if broken:      # no step follows: the check sees the fragments' contacts as placed (none)
            self._replace_batch(broken)
            for row in self._pending:
                row["checked_after_step"] = 0
            self._complete_pending()
        self.flush()
        self.check_energy()   # the ledger is written first: it holds the row that failed
