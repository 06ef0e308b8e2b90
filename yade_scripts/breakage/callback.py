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
import time

import numpy as np

import yade
from yade.wrapper import Polyhedra, PyRunner, Sphere

from breakage_plugin import as_material
from breakage_plugin.criterion import (DEFAULT_EMIN_SCALING, DEFAULT_T10_RULE, T10_RULES, breakage_t10,
                                       min_specific_energy, size_law_of, stressing_outcome)

from .energy import (elastic_energy_j, interactions_of,
                     scene_kinetic_energy_j, vec, world_vertices)
from breakage_plugin.events import DEFAULT_EVENT_RULE, EVENT_RULES, ContactSample, EventTracker, stiffness_share
from .ledger import BreakageLedger
from .replace import REPRESENTATIONS, SMALL_REPRESENTATIONS, replace_body

#: the rule "impact" with a body broken within its open impact (see ``within_impact``)
WITHIN_IMPACT_RULE = "impact_within"

#: default minimum simulated fragment size, as a fraction of the largest initial rock body (d_eq)
DEFAULT_MIN_SIZE_FRACTION = 0.1
#: stressing events below this fraction of Emin(d) are not written to events.csv (resting contacts)
EVENT_LOG_FRACTION = 1e-3


def silence_polyhedra_warnings():
    """Silence ``Polyhedra_support.cpp ... Unhandled switch case`` (touching faces), keep errors."""
    try:
        from yade import log
        log.setLevel("Polyhedra_support.cpp", log.ERROR)
    except Exception:   # older YADE without the per-file logger
        pass


def _sphere_as_vertices(center, radius, n=60):
    """Vertices of a convex polyhedron inscribed in a sphere (Fibonacci lattice), for re-breaking spheres."""
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    th = math.pi * (1 + 5 ** 0.5) * k
    u = np.stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], axis=1)
    return np.asarray(center, dtype=float) + radius * u


class BreakageCallback:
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
    written after each breakage: a schedule in wall time would make runs unrepeatable).
    ``params["material"]``: the lithology (Material.to_dict()).

    Bodies of generation 0 are also tracked with the other event rule (``event_rules.csv``),
    so one run shows how the intact block's event energy depends on the rule.
    """

    def __init__(self, O, params: dict, registry, rng, out_dir: str = ".", runner_label: str = "breakage_runner"):
        self.O = O
        self.params = params
        self.registry = registry
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.rng = rng
        b = dict(params.get("breakage", {}))
        self.material = as_material(params["material"])
        self.size_law = size_law_of(b.get("size_law", b.get("emin_scaling", DEFAULT_EMIN_SCALING)), self.material)
        self.emin_scaling = self.size_law                            # the criterion functions' argument
        rule = b.get("event_rule", DEFAULT_EVENT_RULE)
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
        self._emin_cache: dict = {}
        self._last_time = float(O.time)
        self.replace_wall_s = 0.0     # wall time spent replacing bodies (breakage.json, not ledger.csv)
        self.replace_wall_s_each: list[float] = []    # per replacement, in ledger order (breakage.json)
        self._pending = None          # rows waiting for the "after" energies of the next step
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
        for i in registry.ids():
            self._draw_strength(i)
        given = b.get("initial_strength")
        if given is not None:
            # a stratified ensemble sets the initial body's strength (rockfrag validate --replicates); it is
            # still drawn above, from the run's breakage stream, which the given strength keys (draws.py)
            if not (0.0 <= float(given) < 1.0):
                raise ValueError(f"params['breakage']['initial_strength'] must be in [0, 1), got {given!r}")
            for i in registry.ids():
                self.registry[i].strength = float(given)
        silence_polyhedra_warnings()

    def _draw_strength(self, bid: int) -> None:
        """The body's strength u in [0, 1): one uniform draw from the run's generator, at creation."""
        self.registry[bid].strength = float(self.rng.random())

    # ------------------------------------------------------------------ sampling
    def _share(self, other) -> float:
        oid = other.id
        s = self._share_cache.get(oid)
        if s is not None:
            return s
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
        O = self.O
        st = O.bodies[bid].state          # the rock body's motion (a clump's, for its member spheres)
        out = []
        for cid in self.registry.contact_ids(bid):
            for i in O.bodies[cid].intrs():
                if not i.isReal:
                    continue
                fn = i.phys.normalForce
                fmag = fn.norm()
                if not fmag > 0:
                    continue
                other_id = i.id1 if i.id2 == cid else i.id2
                ob = O.bodies[other_id]
                f_on_b = fn if i.id2 == cid else -fn
                c = i.geom.contactPoint
                os_ = (O.bodies[ob.clumpId] if ob.isClumpMember else ob).state
                v_b = st.vel + st.angVel.cross(c - st.pos)
                v_o = os_.vel + os_.angVel.cross(c - os_.pos)
                approach = f_on_b.dot(v_o - v_b) / fmag
                out.append(ContactSample(other_id=other_id, force_n=float(fmag), approach_m_per_s=float(approach),
                                         share=self._share(ob), point=(c[0], c[1], c[2])))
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
            ev = self.tracker.update(bid, samples, interval, now, dt, self._velocity_leads, vel)
            if ev is None and self.within_impact and self.tracker.is_open(bid) and self.could_break(bid, 0.0):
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
        if broken:
            self._replace_batch(broken)
        self._last_time = now
        if self.n_calls % self.flush_every_calls == 0:
            self.flush()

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
        m = float(self.O.bodies[bid].state.mass)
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
        m = float(self.O.bodies[bid].state.mass)
        so_far = self.tracker.open_energy_j(bid) / m if m > 0 else 0.0
        if self.event_rule == "impact":     # the open impact's energy so far plus what it may still store
            e = so_far + float(e_available_j_per_kg)
        else:
            e = max(float(e_available_j_per_kg), so_far)
        return stressing_outcome(info.e_damage_j_per_kg, e, info.d_eq_m, 0.0 if self.record_only else info.strength,
                                 self.material, self.size_law).broke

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
            peak_force_n=ev.peak_force_n,
        )

    # ------------------------------------------------------------------ replacement
    def _parent_vertices(self, bid):
        b = self.O.bodies[bid]
        local = self.registry[bid].extra.get("local_vertices")
        if local is not None:     # a clump: its cell, stored in the clump's frame
            st = b.state
            return np.array([vec(st.pos + st.ori * yade.Vector3(*p)) for p in local], dtype=float)
        if isinstance(b.shape, Polyhedra):
            return world_vertices(b)
        if isinstance(b.shape, Sphere):
            return _sphere_as_vertices(vec(b.state.pos), b.shape.radius)
        raise ValueError(f"cannot fragment body {bid} of shape {type(b.shape).__name__}")

    def _replace_batch(self, rows):
        from breakage_plugin.fragmentation import fragment_polyhedron
        from breakage_plugin.sampling import sample_fragment_volumes

        O = self.O
        ke0, el0 = self._energies()
        for row in rows:
            t_wall0 = time.time()
            pid = row["parent_id"]
            info = self.registry[pid]
            row["parent_elastic_j"] = elastic_energy_j(O, interactions_of(O, self.registry.contact_ids(pid)))
            row["parent_speed_m_per_s"] = float(O.bodies[pid].state.vel.norm())
            sample = sample_fragment_volumes(info.volume_m3, row["t10"], self.material, self.min_size_m, self.rng)
            m_parent = row["parent_mass_kg"]
            row["sampled_fines_mass_kg"] = m_parent * sample.fines_volume_m3 / info.volume_m3
            targets = [float(v) for v in sample.volumes_m3]
            fines_idx = None
            if sample.fines_volume_m3 > 0:
                targets.append(float(sample.fines_volume_m3))
            self.tracker.forget(pid)
            cev = self.compare_tracker.close(pid, float(O.time))
            if cev is not None:
                self._record_rule(cev, primary=False, truncated=True)
            vols = None
            if not targets or len(sample.volumes_m3) == 0:
                cells, fines_idx, med = [self._parent_vertices(pid)], 0, 0.0
            elif len(targets) == 1:
                cells, med = [self._parent_vertices(pid)], 0.0
            else:
                cp = np.array([row["contact_x_m"], row["contact_y_m"], row["contact_z_m"]])
                frag = fragment_polyhedron(self._parent_vertices(pid), np.array(targets), cp, self.rng,
                                           tol=self.volume_tol)
                cells, vols = frag.cells, frag.volumes_m3
                med = frag.median_rel_error
                if sample.fines_volume_m3 > 0:
                    lump = len(targets) - 1
                    hits = [k for k, t in enumerate(frag.target_index) if int(t) == lump]
                    fines_idx = hits[0] if hits else None
            rep = replace_body(O, self.registry, self.params, pid, cells, fines_idx,
                               representation=self.representation, crush_fraction=self.crush_fraction,
                               min_size_m=self.min_size_m, sphere_below_m=self.sphere_below_m,
                               sphere_mat=self._sphere_mat, before_newton=not self._velocity_leads,
                               cell_volumes_m3=vols, small_representation=self.small_representation,
                               clump_max_spheres=self.clump_max_spheres)
            if self._sphere_mat is None:
                self._sphere_mat = next((O.bodies[i].material for i in rep.fragment_ids
                                         if self.registry[i].representation == "sphere"), None)
            self.fines_mass_kg += rep.fines_mass_kg
            for i in rep.fragment_ids:
                self._draw_strength(i)
            speeds = [float(O.bodies[i].state.vel.norm()) for i in rep.fragment_ids]
            for i in rep.fragment_ids:
                self.max_generation = max(self.max_generation, self.registry[i].generation)
            row.update(
                event=len(self.ledger.ledger), batch_step=O.iter, n_fragments=len(rep.fragment_ids),
                fragments_mass_kg=math.fsum(rep.fragment_masses_kg), fines_mass_kg=rep.fines_mass_kg,
                fines_lump_mass_kg=rep.fines_lump_mass_kg, crushed_mass_kg=rep.crushed_mass_kg,
                n_clipped=rep.n_clipped, max_density_factor=rep.max_density_factor,
                parent_kinetic_j=rep.parent_kinetic_j, fragments_kinetic_j=rep.fragments_kinetic_j,
                max_fragment_speed_m_per_s=max(speeds, default=0.0),
                geometry_median_rel_error=med, representation=self.representation,
                fragment_ids=list(rep.fragment_ids), kinetic_before_j=ke0, elastic_before_j=el0,
            )
            wall_s = time.time() - t_wall0
            self.replace_wall_s += wall_s
            self.replace_wall_s_each.append(wall_s)
            self._record_fines(row, sample, rep.fines_mass_kg)
            self.ledger.ledger.append(row)
        self._update_timestep()
        self._pending = rows
        self._set_period(1)

    def _record_fines(self, row, sample, fines_mass_kg):
        """fines.csv rows: the sampled fines classes, rescaled to the fines mass actually removed."""
        vols = np.asarray(sample.fines_class_volume_m3, dtype=float)
        uppers = np.asarray(sample.fines_class_upper_m, dtype=float)
        tot = float(vols.sum())
        if fines_mass_kg <= 0:
            return
        if tot > 0:
            masses = fines_mass_kg * vols / tot
        else:   # no sampled fines (geometry or crushing made them): one class below the minimum size
            uppers, masses = np.array([self.min_size_m]), np.array([fines_mass_kg])
        for up, m in zip(uppers, masses):
            self.ledger.fines.append(dict(event=row["event"], time_s=row["time_s"], parent_id=row["parent_id"],
                                          class_upper_m=float(up), mass_kg=float(m)))

    def _runner(self):
        for e in self.O.engines:
            if isinstance(e, PyRunner) and (e.label == self.runner_label or "breakage" in e.command):
                return e
        return None

    def _set_period(self, period):
        r = self._runner()
        if r is None:
            return
        if period == 1:
            self._saved_period = r.iterPeriod
            r.iterPeriod = 1
        elif getattr(self, "_saved_period", None):
            r.iterPeriod = self._saved_period
            self._saved_period = None

    def _energies(self):
        """(kinetic energy of the scene, elastic energy in the contacts of rock bodies) (J): what a
        replacement can change (bed-bed contacts are not touched; summing their energy in Python
        cost more than the replacement itself in a 9,000-sphere bed)."""
        ids = [c for i in self.registry.ids() for c in self.registry.contact_ids(i)]
        return scene_kinetic_energy_j(), elastic_energy_j(self.O, interactions_of(self.O, ids))

    def _complete_pending(self):
        ke1, el1 = self._energies()
        for row in self._pending:
            row["kinetic_after_j"] = ke1
            row["elastic_after_j"] = el1
        self._pending = None
        self._set_period(0)
        self.flush()   # each breakage is on disk (a killed run keeps it)

    def _update_timestep(self):
        O = self.O
        try:
            from ..timestep import set_timestep
            set_timestep(O, self.params, self.registry)
            return
        except Exception:   # no timestep module or params lack its keys: scale dt with the smallest rock
            pass
        sizes = [self.registry[i].d_eq_m for i in self.registry.ids()]
        if not sizes:
            return
        d_new = min(sizes)
        d_old = getattr(self, "_d_min_dt", None)
        if d_old is None:
            d_old = self._d_min_dt = max(sizes)
        if d_new < d_old:
            O.dt = O.dt * d_new / d_old
            self._d_min_dt = d_new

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
        )

    def flush(self):
        self.ledger.flush(self.summary())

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
        for bid in self.compare_tracker.open_ids():
            cev = self.compare_tracker.close(bid, now)
            if cev is not None:
                self._record_rule(cev, primary=False, truncated=True)
        if broken:
            self._replace_batch(broken)
            self._complete_pending()
        self.flush()
