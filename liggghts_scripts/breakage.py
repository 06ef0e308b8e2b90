"""The replacement-breakage model between LIGGGHTS steps (docs/engines.md, docs/breakage-callback.md).

The same model and the same files as the YADE scenes' callback (yade_scripts/breakage/callback.py):
every rock body draws one strength u when it is created (the run's breakage stream); at every
sampled step its contacts (``contacts.ContactFinder``: Hertz force of LIGGGHTS' overlaps) feed
the stressing-event tracker (``breakage_plugin.events``) under the run's event rule; a closed event
of specific energy E changes the body's damage or breaks it (``stressing_outcome``: above Emin(d),
Pb(E'cum + E - Emin) >= u); with "impact_within" a body breaks within its open impact as soon as
the loading work so far breaks it. A broken body gets t10 by the run's t10 rule, sampled
progeny volumes and Laguerre cells (``breakage_plugin``), and is replaced by its fragments in
LIGGGHTS (``replace.fragments_of``, ``bodies.RockBodies.insert``): mass exact, the parent's
rigid-body motion, no overlap. The scene's kinetic and elastic energy before the replacement
and at the next sample complete the ledger row. ledger.csv, events.csv, event_rules.csv,
fines.csv and breakage.json are written by ``yade_scripts.breakage.ledger`` (the same columns).
"""
from __future__ import annotations

import math
import time

import numpy as np

from breakage_plugin import as_material
from breakage_plugin.criterion import (DEFAULT_EMIN_SCALING, DEFAULT_T10_RULE, T10_RULES, breakage_t10,
                                       min_specific_energy, size_law_of, stressing_outcome)
from breakage_plugin.events import DEFAULT_EVENT_RULE, EVENT_RULES, EventTracker
from breakage_plugin.sampling import fines_class_masses
from yade_scripts.breakage.end_queries import RunEndQueries
from yade_scripts.draws import BreakageDraws, draw_key_of
from yade_scripts.breakage.ledger import BreakageLedger, energy_check, energy_failure_message
from yade_scripts.breakage.refining import RefiningMixin

from .mpi import world
from .runtime import SceneFailure
from .replace import batch_obstacles, fragments_of, instant_energy_j, never_add_energy, obstacles_near

#: the rule "impact" with a body broken within its open impact (as the YADE callback's)
WITHIN_IMPACT_RULE = "impact_within"
DEFAULT_MIN_SIZE_FRACTION = 0.1
EVENT_LOG_FRACTION = 1e-3


class LiggghtsBreakage(RefiningMixin, RunEndQueries):
    """Breakage of the rock bodies of a LIGGGHTS scene (module doc). The scene calls :meth:`sample`
    after every sampled step and :meth:`finish` at the end. Under the t10 rule "stressing" the
    families of fragments are refined once their stressing is over, as in the YADE scenes
    (yade_scripts/breakage/refining.py; its quiet count is of sampled steps)."""

    def __init__(self, params: dict, registry, bodies, rng, energies, planes=(), out_dir: str = ".", refresh=None):
        self.params = params
        self.registry = registry
        self.bodies = bodies
        self.draws = BreakageDraws(params, rng)     # which numbers each body gets (draws.py: stream or lineage)
        self.energies = energies          # callable () -> (scene kinetic energy, rock contacts' elastic energy) (J)
        self.planes = list(planes)
        self.refresh = refresh            # callable reading the scene again (after an insertion at the end)
        b = dict(params.get("breakage", {}))
        self.material = as_material(params["material"])
        self.size_law = size_law_of(b.get("size_law", b.get("emin_scaling", DEFAULT_EMIN_SCALING)), self.material)
        rule = b.get("event_rule", DEFAULT_EVENT_RULE)
        if rule not in EVENT_RULES + (WITHIN_IMPACT_RULE,):
            raise ValueError(f"params['breakage']['event_rule'] must be one of {EVENT_RULES + (WITHIN_IMPACT_RULE,)}, "
                             f"got {rule!r}")
        self.within_impact = rule == WITHIN_IMPACT_RULE
        self.event_rule = "impact" if self.within_impact else rule
        self.t10_rule = b.get("t10_rule", DEFAULT_T10_RULE)
        if self.t10_rule not in T10_RULES:
            raise ValueError(f"params['breakage']['t10_rule'] must be one of {T10_RULES}, got {self.t10_rule!r}")
        self.record_only = bool(b.get("record_only", False))
        d0 = max((registry[i].d_eq_m for i in registry.ids()), default=0.0)
        ms = b.get("min_fragment_size_m")
        self.min_size_m = float(ms) if ms is not None else DEFAULT_MIN_SIZE_FRACTION * d0
        self.volume_tol = float(b.get("volume_tol", 1e-3))
        self.crush_fraction = float(b.get("crush_fraction", 0.5))
        self.flush_every_calls = int(b.get("flush_every_calls", 1000))
        ends = dict(end_drop=float(b.get("end_drop", 0.1)), end_fraction=float(b.get("end_fraction", 0.1)),
                    speed_fraction=float(b.get("speed_fraction", 0.1)))
        self.tracker = EventTracker(rule=self.event_rule, **ends)
        other = next(r for r in EVENT_RULES if r != self.event_rule)
        self.compare_tracker = EventTracker(rule=other, **ends)
        self.ledger = BreakageLedger(out_dir)
        if world().rank != 0:         # every process keeps the same rows; the first writes them
            self.ledger.flush = lambda summary=None: None
        self.initial_mass_kg = math.fsum(registry[i].mass_kg for i in registry.ids())
        self.fines_mass_kg = 0.0
        self.n_calls = 0
        self.energy_ratio = 0.0
        self._open_speed: dict = {}
        self._event_last: dict = {}
        self._event_max: dict = {}
        self._emin_cache: dict = {}
        self._pending = None
        self.replace_wall_s = 0.0
        self.n_potential_kept = 0     # replacements placed again keeping the potential energy (replace.py item 7)
        self.replace_wall_s_each: list = []
        self.max_generation = max((registry[i].generation for i in registry.ids()), default=0)
        self._init_families()
        self._bound_cache: dict = {}    # the run end's breaking-energy bounds (yade_scripts/breakage/end_queries.py)
        self._interval = 0.0
        self._state = None
        self._clock_now = (0, 0.0)        # (step, time s) of the sample being processed
        self.draws.name_initial(registry)
        given = b.get("initial_strength")
        if given is not None:
            if not (0.0 <= float(given) < 1.0):
                raise ValueError(f"params['breakage']['initial_strength'] must be in [0, 1), got {given!r}")
            for i in registry.ids():
                self.registry[i].strength = float(given)

    def _emin(self, bid, d):
        e = self._emin_cache.get(bid)
        if e is None:
            e = self._emin_cache[bid] = min_specific_energy(d, self.material, self.size_law)
        return e

    # ------------------------------------------------------------------ sampling
    def sample(self, now_s: float, step: int, dt_s: float, interval_s: float, samples: dict, state,
               atoms=None) -> bool:
        """One sampled step: update the events of every body with contacts or an open event, break
        what breaks (then LIGGGHTS advances one step to insert the fragments). True if it replaced."""
        self.n_calls += 1
        self._state, self._interval, self._clock_now = state, interval_s, (int(step), float(now_s))
        if self._pending is not None:
            self._complete_pending()
        ended = []
        for bid in self.registry.ids():
            s = samples.get(bid, [])
            compare = self.registry[bid].generation == 0
            if not s and not self.tracker.is_open(bid) and not (compare and self.compare_tracker.is_open(bid)):
                continue
            self._family_sample(bid, s)
            vel = tuple(float(x) for x in state["v"][state.row(bid)])
            if not self.tracker.is_open(bid):
                self._open_speed[bid] = float(np.linalg.norm(vel))
            ev = self.tracker.update(bid, s, interval_s, now_s, dt_s, False, vel)
            if ev is None and self.within_impact and self.tracker.is_open(bid) and self.could_break(bid, 0.0):
                ev = self.tracker.close(bid, now_s)
            if ev is not None:
                ended.append(ev)
                self._record_rule(ev, primary=True)
            if compare:
                cev = self.compare_tracker.update(bid, s, interval_s, now_s, dt_s, False, vel)
                if cev is not None:
                    self._record_rule(cev, primary=False)
        broken = [row for row in (self._evaluate(ev, step, now_s) for ev in ended) if row is not None]
        if self.families and self._pending is None:
            broken += self._refinements_besides(broken)
        if broken:
            self._replace_batch(broken, state, atoms, step, now_s)
        if self.n_calls % self.flush_every_calls == 0:
            self.flush()
        return bool(broken)

    def _record_rule(self, ev, primary: bool, truncated: bool = False):
        info = self.registry[ev.body_id] if ev.body_id in self.registry else None
        if info is None or info.generation != 0:
            return
        m = info.mass_kg
        self.ledger.rules.append(dict(
            rule=ev.rule, primary=int(primary), truncated=int(truncated), body_id=ev.body_id,
            t_start_s=ev.t_start_s, t_end_s=ev.t_end_s, mass_kg=m, d_m=info.d_eq_m, work_j=ev.work_j,
            specific_energy_j_per_kg=ev.work_j / m, peak_work_j=ev.peak_work_j,
            loading_work_j=ev.loading_work_j, n_contacts_max=ev.n_contacts_max))

    # ------------------------------------------------------------------ the engine, as refining.py reads it
    def _rock_states(self, ids):
        """Masses (n,), velocities (n, 3) and centroids (n, 3) of the rock bodies ``ids`` (the state of
        the sample being processed)."""
        st = self._state
        rows = [st.row(i) for i in ids]
        return (np.array([self.registry[i].mass_kg for i in ids], dtype=float),
                np.asarray(st["v"][rows], dtype=float).reshape(-1, 3), np.asarray(st["x"][rows], dtype=float).reshape(-1, 3))

    @staticmethod
    def _other_rock(sample):
        return sample.other_body_id if sample.other_body_id >= 0 else None

    def _clock(self):
        return self._clock_now

    def _body_mass_kg(self, bid) -> float:
        return self.registry[bid].mass_kg

    # ------------------------------------------------------------------ the criterion
    def _evaluate(self, ev, step: int, now_s: float):
        info = self.registry[ev.body_id]
        m = info.mass_kg
        d = info.d_eq_m
        e = ev.specific_energy_j_per_kg(m)
        dmg = info.e_damage_j_per_kg
        emin = self._emin(ev.body_id, d)
        v_open = self._open_speed.pop(ev.body_id, 0.0)
        if e < EVENT_LOG_FRACTION * emin:
            return None
        if v_open > 0.0:
            self.energy_ratio = max(self.energy_ratio, e / (0.5 * v_open * v_open))
        self._event_last[ev.body_id] = e
        self._event_max[ev.body_id] = max(e, self._event_max.get(ev.body_id, 0.0))
        out = stressing_outcome(dmg, e, d, info.strength, self.material, self.size_law)
        broke = out.broke and not self.record_only
        self.ledger.events.append(dict(
            step=step, time_s=now_s, t_start_s=ev.t_start_s, body_id=ev.body_id, generation=info.generation,
            mass_kg=m, d_m=d, rule=ev.rule, work_j=ev.work_j, peak_work_j=ev.peak_work_j,
            loading_work_j=ev.loading_work_j, n_contacts_max=ev.n_contacts_max, specific_energy_j_per_kg=e,
            e_damage_before_j_per_kg=dmg, e_cum_j_per_kg=dmg + e, e_min_j_per_kg=emin,
            e_excess_j_per_kg=out.e_excess_j_per_kg, counts=int(out.counts), pb=out.pb, strength=info.strength,
            broke=int(broke)))
        if not broke:
            info.e_damage_j_per_kg = out.e_damage_after_j_per_kg
            return None
        return dict(
            step=step, time_s=now_s, parent_id=ev.body_id, generation=info.generation, parent_mass_kg=m,
            parent_d_m=d, specific_energy_j_per_kg=e, e_damage_before_j_per_kg=dmg, e_cum_j_per_kg=dmg + e,
            e_min_j_per_kg=emin, e_excess_j_per_kg=out.e_excess_j_per_kg, pb=out.pb, strength=info.strength,
            t10=breakage_t10(out.pb, info.strength, self.material, self.t10_rule),
            contact_x_m=ev.contact_point[0], contact_y_m=ev.contact_point[1], contact_z_m=ev.contact_point[2],
            peak_force_n=ev.peak_force_n)

    # ------------------------------------------------------------------ replacement
    def _cells(self, row, verts, sample, rng):
        from breakage_plugin.fragmentation import fragment_polyhedron
        from yade_scripts.breakage.clip import volume_m3
        targets = [float(v) for v in sample.volumes_m3]
        if sample.fines_volume_m3 > 0:
            targets.append(float(sample.fines_volume_m3))
        if not targets or len(sample.volumes_m3) == 0:
            return [verts], [volume_m3(verts)], 0, 0.0
        if len(targets) == 1:
            return [verts], [volume_m3(verts)], None, 0.0
        cp = np.array([row["contact_x_m"], row["contact_y_m"], row["contact_z_m"]])
        frag = fragment_polyhedron(verts, np.array(targets), cp, rng, tol=self.volume_tol)
        fines_idx = None
        if sample.fines_volume_m3 > 0:
            lump = len(targets) - 1
            hits = [k for k, t in enumerate(frag.target_index) if int(t) == lump]
            fines_idx = hits[0] if hits else None
        return frag.cells, frag.volumes_m3, fines_idx, frag.median_rel_error

    def _replace_batch(self, rows, state, atoms, step, now_s):
        from breakage_plugin.sampling import sample_fragment_volumes
        g = float(self.params.get("gravity_m_per_s2", 9.81))
        new_bodies, per_row = [], []
        for row in rows:
            t0 = time.time()
            pid = row["parent_id"]
            info = self.registry[pid]
            r = state.row(pid)
            verts = self.bodies.world_vertices(pid, state)
            row["parent_elastic_j"] = self.parent_elastic_j(pid)
            row["parent_speed_m_per_s"] = float(np.linalg.norm(state["v"][r]))
            row["parent_kinetic_j"] = self.bodies.kinetic_energy_j(pid, state)
            row["parent_potential_j"] = info.mass_kg * g * float(state["x"][r][2])
            row.setdefault("parent_velocity", tuple(float(x) for x in state["v"][r]))
            parent_key = draw_key_of(info)
            rng = self.draws.for_replacement(parent_key)
            sample = sample_fragment_volumes(info.volume_m3, row["t10"], self.material, self.min_size_m, rng)
            row["sampled_fines_mass_kg"] = row["parent_mass_kg"] * sample.fines_volume_m3 / info.volume_m3
            self.tracker.forget(pid)
            cev = self.compare_tracker.close(pid, now_s)
            if cev is not None:
                self._record_rule(cev, primary=False, truncated=True)
            cells, vols, fines_idx, med = self._cells(row, verts, sample, rng)
            obstacles = obstacles_near(verts, atoms, self.bodies.ms_of[pid], self.planes) + batch_obstacles(verts, new_bodies)
            for potential_kept in (False, True):   # item 7 of yade_scripts/breakage/replace.py: again only if it lifts
                rep = fragments_of(cells, vols, fines_idx, info.mass_kg, info.density_kg_per_m3, state["x"][r],
                                   state["v"][r], state["w"][r], obstacles, self.min_size_m, self.crush_fraction,
                                   pid, info.generation, potential_kept=potential_kept)
                fines_kinetic_j = 0.5 * rep.fines_mass_kg * float(np.dot(state["v"][r], state["v"][r]))
                fines_potential_j = rep.fines_potential_j(g, float(state["x"][r][2]))
                energies = [instant_energy_j(b, g) for b in rep.bodies]
                lift_j = (math.fsum(e[1] for e in energies) + fines_potential_j
                          - row["parent_potential_j"] + fines_kinetic_j - row["parent_kinetic_j"])
                if not lift_j > 0.0:
                    break
            self.n_potential_kept += int(rep.potential_kept)
            energy_fix_j, velocity_scale = never_add_energy(
                rep, row["parent_kinetic_j"] + row["parent_potential_j"], fines_kinetic_j + fines_potential_j, g,
                energies=energies)
            row.update(event=len(self.ledger.ledger) + len(per_row), n_fragments=len(rep.bodies),
                       fragments_mass_kg=math.fsum(rep.fragment_masses_kg), fines_mass_kg=rep.fines_mass_kg,
                       fines_lump_mass_kg=rep.fines_lump_mass_kg, crushed_mass_kg=rep.crushed_mass_kg,
                       n_clipped=rep.n_clipped, max_density_factor=rep.max_density_factor,
                       geometry_median_rel_error=med, representation="multisphere",
                       # the fines taken away with the parent's motion at its centroid (its spin left out)
                       fines_kinetic_j=fines_kinetic_j, fines_potential_j=fines_potential_j,
                       energy_fix_j=energy_fix_j, velocity_scale=velocity_scale, cause=row.get("cause", "strength"))
            self.fines_mass_kg += rep.fines_mass_kg
            new_bodies += rep.bodies
            per_row.append((row, sample, rep, len(rep.bodies), time.time() - t0, parent_key))
        t_ins = time.time()
        ids = self.bodies.insert(new_bodies, delete_ids=[row["parent_id"] for row in rows],
                                 lithology=self.params.get("lithology", ""))
        ins_each = (time.time() - t_ins) / max(len(rows), 1)
        st = self._state = self.bodies.state()
        k = 0
        for row, sample, rep, n, wall, parent_key in per_row:
            frag = ids[k:k + n]
            k += n
            self.draws.name_fragments(self.registry, parent_key, frag)
            for i in frag:
                self.max_generation = max(self.max_generation, self.registry[i].generation)
            speeds = [float(np.linalg.norm(st["v"][st.row(i)])) for i in frag]
            row.update(batch_step=step + 1, fragment_ids=list(frag),
                       fragments_kinetic_j=math.fsum(self.bodies.kinetic_energy_j(i, st) for i in frag),
                       fragments_potential_j=math.fsum(self.registry[i].mass_kg * g * float(st["x"][st.row(i)][2])
                                                       for i in frag),
                       max_fragment_speed_m_per_s=max(speeds, default=0.0))
            self.replace_wall_s += wall + ins_each
            self.replace_wall_s_each.append(wall + ins_each)
            self._record_fines(row, sample, rep.fines_mass_kg)
            if row.get("cause") != "refinement":
                self._family_add(row, list(frag), rep.fines_mass_kg)
            row.pop("parent_velocity", None)
            self.ledger.ledger.append(row)
        self._pending = rows

    def parent_elastic_j(self, bid: int) -> float:
        cs = getattr(self, "last_contacts", None)
        if cs is None:
            return 0.0
        sel = cs.body == bid
        return float(cs.energy_j[sel].sum())

    def _record_fines(self, row, sample, fines_mass_kg):
        """fines.csv rows of one replacement (breakage_plugin.sampling.fines_class_masses)."""
        uppers, masses = fines_class_masses(sample.fines_class_volume_m3, sample.fines_class_upper_m,
                                            fines_mass_kg, self.min_size_m)
        for up, m in zip(uppers, masses):
            self.ledger.fines.append(dict(event=row["event"], time_s=row["time_s"], parent_id=row["parent_id"],
                                          class_upper_m=float(up), mass_kg=float(m)))

    def _complete_pending(self):
        """The step after a replacement: the fragments' kinetic + potential energy and the elastic energy
        of their contacts, and the row's energy check (yade_scripts/breakage/ledger.py energy_check)."""
        st = self.bodies.state()
        g = float(self.params.get("gravity_m_per_s2", 9.81))
        for row in self._pending:
            ids = [i for i in row["fragment_ids"] if i in self.registry]
            row["fragments_mechanical_after_j"] = math.fsum(
                self.bodies.kinetic_energy_j(i, st) + self.registry[i].mass_kg * g * float(st["x"][st.row(i)][2])
                for i in ids)
            row["fragments_elastic_after_j"] = math.fsum(self.parent_elastic_j(i) for i in ids)
            row.update(energy_check(row))
            row.setdefault("checked_after_step", 1)
        failed = next((r for r in self._pending if not r["energy_ok"]), None)
        self._pending = None
        self.flush()
        if failed is not None:    # the ledger holding the failed row is written first
            raise SceneFailure(energy_failure_message(failed))

    # ------------------------------------------------------------------ outputs
    def summary(self, now_s: float = 0.0, steps: int = 0) -> dict:
        body_mass = math.fsum(self.registry[i].mass_kg for i in self.registry.ids())
        final = body_mass + self.fines_mass_kg
        return dict(
            initial_rock_mass_kg=self.initial_mass_kg, final_body_mass_kg=body_mass,
            fines_mass_kg=self.fines_mass_kg, final_total_mass_kg=final,
            mass_rel_error=(final - self.initial_mass_kg) / self.initial_mass_kg if self.initial_mass_kg else 0.0,
            n_breakages=len(self.ledger.ledger), n_events=len(self.ledger.events),
            n_rock_bodies=len(self.registry), max_generation=self.max_generation,
            min_fragment_size_m=self.min_size_m, representation="multisphere",
            size_law=self.size_law.to_dict(), event_rule=WITHIN_IMPACT_RULE if self.within_impact else self.event_rule,
            t10_rule=self.t10_rule, record_only=self.record_only, calls=self.n_calls, time_s=float(now_s),
            n_families=len(self.ledger.families), n_potential_kept=self.n_potential_kept,
            steps=int(steps), replace_wall_s=self.replace_wall_s, replace_wall_s_each=list(self.replace_wall_s_each),
            engine="liggghts")

    def flush(self, now_s: float = None, steps: int = None):
        if now_s is not None:
            self._now, self._steps = now_s, steps
        self.ledger.flush(self.summary(getattr(self, "_now", 0.0), getattr(self, "_steps", 0)))

    def finish(self, now_s: float, step: int, state, atoms):
        """Close the events still open (evaluated like any other, then replaced), complete a
        pending row, write every file."""
        self._state, self._clock_now = state, (int(step), float(now_s))
        if self._pending is not None:
            self._complete_pending()
        broken = []
        for bid in self.tracker.open_ids():
            if bid not in self.registry:
                continue
            ev = self.tracker.close(bid, now_s)
            if ev is None:
                continue
            self._record_rule(ev, primary=True, truncated=True)
            row = self._evaluate(ev, step, now_s)
            if row is not None:
                broken.append(row)
        broken += self._refinements_besides(broken, run_end=True)   # open families' stressing ends with the run
        for bid in self.compare_tracker.open_ids():
            cev = self.compare_tracker.close(bid, now_s)
            if cev is not None:
                self._record_rule(cev, primary=False, truncated=True)
        if broken:
            self._replace_batch(broken, state, atoms, step, now_s)
            if self.refresh is not None:
                self.refresh()
            self._complete_pending()
        self.flush(now_s, step)
