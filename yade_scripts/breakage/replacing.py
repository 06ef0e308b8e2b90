"""The replacement side of the breakage callback (runs inside YADE): fragments in place of a broken
body, the fines it leaves, and the energy check of every replacement (docs/breakage-callback.md).

:class:`ReplacingMixin` is part of :class:`yade_scripts.breakage.callback.BreakageCallback`: a
batch of broken bodies is replaced at one step (``replace.replace_body``: mass exact, the
parent's rigid-body motion, no mechanical energy added); the step after, the fragments' energy
and the elastic energy of the contacts YADE made for them complete each ledger row
(:func:`energy_check`), and the time step is set again for the smaller bodies.
"""
from __future__ import annotations

import math
import time

import numpy as np

import yade
from breakage_plugin.sampling import fines_class_masses
from yade.wrapper import Polyhedra, PyRunner, Sphere

from ..draws import draw_key_of
from .energy import body_kinetic_energy_j, elastic_energy_j, interactions_of, vec, world_vertices
from .ledger import energy_check, energy_failure_message
from .replace import replace_body


def _sphere_as_vertices(center, radius, n=60):
    """Vertices of a convex polyhedron inscribed in a sphere (Fibonacci lattice), for re-breaking spheres."""
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    th = math.pi * (1 + 5 ** 0.5) * k
    u = np.stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], axis=1)
    return np.asarray(center, dtype=float) + radius * u


class ReplacingMixin:
    """Replacement of broken bodies (module doc); needs the callback's state (registry, draws, ledger, ...)."""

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
        for row in rows:
            t_wall0 = time.time()
            pid = row["parent_id"]
            info = self.registry[pid]
            row["parent_elastic_j"] = elastic_energy_j(O, interactions_of(O, self.registry.contact_ids(pid)))
            row["parent_speed_m_per_s"] = float(O.bodies[pid].state.vel.norm())
            parent_key = draw_key_of(info)
            rng = self.draws.for_replacement(parent_key)
            sample = sample_fragment_volumes(info.volume_m3, row["t10"], self.material, self.min_size_m, rng)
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
                frag = fragment_polyhedron(self._parent_vertices(pid), np.array(targets), cp, rng,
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
                               clump_max_spheres=self.clump_max_spheres,
                               release_j=row["parent_elastic_j"] if self.fragment_release == "contact_energy" else 0.0)
            self.released_j += rep.released_j
            self.n_potential_kept = getattr(self, "n_potential_kept", 0) + int(rep.potential_kept)
            if self._sphere_mat is None:
                self._sphere_mat = next((O.bodies[i].material for i in rep.fragment_ids
                                         if self.registry[i].representation == "sphere"), None)
            self.fines_mass_kg += rep.fines_mass_kg
            self.draws.name_fragments(self.registry, parent_key, rep.fragment_ids)
            speeds = [float(O.bodies[i].state.vel.norm()) for i in rep.fragment_ids]
            for i in rep.fragment_ids:
                self.max_generation = max(self.max_generation, self.registry[i].generation)
            row.update(
                event=len(self.ledger.ledger), batch_step=O.iter, n_fragments=len(rep.fragment_ids),
                fragments_mass_kg=math.fsum(rep.fragment_masses_kg), fines_mass_kg=rep.fines_mass_kg,
                fines_lump_mass_kg=rep.fines_lump_mass_kg, crushed_mass_kg=rep.crushed_mass_kg,
                n_clipped=rep.n_clipped, max_density_factor=rep.max_density_factor,
                parent_kinetic_j=rep.parent_kinetic_j, fragments_kinetic_j=rep.fragments_kinetic_j,
                parent_potential_j=rep.parent_potential_j, fragments_potential_j=rep.fragments_potential_j,
                fines_kinetic_j=rep.fines_kinetic_j, fines_potential_j=rep.fines_potential_j,
                energy_fix_j=rep.energy_fix_j, velocity_scale=rep.velocity_scale,
                max_fragment_speed_m_per_s=max(speeds, default=0.0),
                geometry_median_rel_error=med, representation=self.representation,
                fragment_ids=list(rep.fragment_ids),
            )
            wall_s = time.time() - t_wall0
            self.replace_wall_s += wall_s
            self.replace_wall_s_each.append(wall_s)
            self._record_fines(row, sample, rep.fines_mass_kg)
            if row.get("cause") != "refinement":
                self._family_add(row, list(rep.fragment_ids), rep.fines_mass_kg)
            row.pop("parent_velocity", None)
            self.ledger.ledger.append(row)
        self._update_timestep()
        self._pending = rows
        self._set_period(1)

    def _record_fines(self, row, sample, fines_mass_kg):
        """fines.csv rows of one replacement (breakage_plugin.sampling.fines_class_masses)."""
        uppers, masses = fines_class_masses(sample.fines_class_volume_m3, sample.fines_class_upper_m,
                                            fines_mass_kg, self.min_size_m)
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

    def _complete_pending(self):
        """The step after a replacement: the fragments' energy and the elastic energy of the contacts
        YADE has made for them, and the row's energy check (:func:`energy_check`)."""
        O = self.O
        g = float(self.params.get("gravity_m_per_s2", 9.81))
        for row in self._pending:
            ids = [i for i in row["fragment_ids"] if i in self.registry]
            mech = math.fsum(body_kinetic_energy_j(O.bodies[i]) + O.bodies[i].state.mass * g * O.bodies[i].state.pos[2]
                             for i in ids)
            contact_ids = [c for i in ids for c in self.registry.contact_ids(i)]
            row["fragments_elastic_after_j"] = elastic_energy_j(O, interactions_of(O, contact_ids))
            row["fragments_mechanical_after_j"] = mech
            row.update(energy_check(row))
            row.setdefault("checked_after_step", 1)
            if not row["energy_ok"] and self.energy_failure is None:
                self.energy_failure = energy_failure_message(row)
        self._pending = None
        self._set_period(0)
        self.flush_soon()   # a killed run keeps its breakages but those of its last FLUSH_MIN_CALLS calls

    def check_energy(self):
        """Raise SceneFailure once a replacement has failed its energy check (the first one's row
        named): a run whose replacements made energy is not a result (runtime.check_state calls this)."""
        if self.energy_failure is not None:
            from ..runtime import SceneFailure
            raise SceneFailure(self.energy_failure)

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

