"""Output writers of a run directory (runs inside YADE; stdlib + numpy + yade only).

* ``fragments.csv``: one row per rock body in the registry (final state), columns
  :data:`FRAGMENT_COLUMNS`.
* ``energy.csv``: time series written by :class:`EnergyRecorder` (columns in its doc).
* ``vtk/``: legacy VTK files from ``yade.export.VTKExporter`` (rocks as triangulated
  polyhedra, spheres as points with a radius), with per-body cell/point data, and
  ``vtk/rocks.pvd`` / ``vtk/spheres.pvd`` collections carrying the physical time.
Every file is written to a temporary name and moved into place (os.replace).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os

import yade
from yade import export, utils
from yade.wrapper import Polyhedra, Sphere

FRAGMENT_COLUMNS = ("id", "parent_id", "generation", "volume_m3", "mass_kg", "d_eq_m",
                    "x_m", "y_m", "z_m", "vx_m_per_s", "vy_m_per_s", "vz_m_per_s")


def write_text_atomic(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def write_json_atomic(path: str, obj) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(x):
    try:
        return float(x)
    except Exception:
        return str(x)


def kinetic_energy_j(b) -> float:
    """Translational plus rotational kinetic energy (J) of one body (inertia in its principal frame)."""
    s = b.state
    w = s.ori.conjugate() * s.angVel
    return 0.5 * s.mass * s.vel.squaredNorm() + 0.5 * sum(s.inertia[k] * w[k] ** 2 for k in range(3))


def write_fragments_csv(path: str, registry, O=None) -> int:
    """Write fragments.csv (one row per rock body, sorted by id); returns the number of rows."""
    O = O or yade.O
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FRAGMENT_COLUMNS)
    for info in registry.infos():
        s = O.bodies[info.body_id].state
        w.writerow([info.body_id, info.parent_id, info.generation, repr(info.volume_m3), repr(info.mass_kg),
                    repr(info.d_eq_m)] + [repr(float(s.pos[k])) for k in range(3)]
                   + [repr(float(s.vel[k])) for k in range(3)])
    write_text_atomic(path, buf.getvalue())
    return len(registry)


class EnergyRecorder:
    """Rows of energy.csv, one per :meth:`record` call.

    Columns: step, time_s; ke_rock_j (kinetic energy, translation + rotation, of all rock
    bodies), ke_impactor_j (the drop-weight ball), ke_bed_j (bed spheres); pe_rock_j,
    pe_impactor_j, pe_bed_j (gravity potential m g z of the same groups, z from the scene's
    origin); elastic_rock_contacts_j (stored in the contacts of rock bodies, from
    RockContactLaw); dashpot_dissipated_j (cumulative work of the rock dashpot);
    poly_friction_dissipated_j (cumulative friction work of the polyhedron-polyhedron
    law, which YADE keeps out of O.energy);
    yade_<name> for every entry of YADE's O.energy (e.g. plastDissip: friction work,
    viscDamp: bed viscosity, elastPotential, gravWork) when O.trackEnergy is on;
    n_rock (number of rock bodies); v_rock_max_m_per_s (fastest rock body's speed).
    """

    def __init__(self, params: dict, registry, contact_law=None, impactor_ids=(), bed_ids=(), O=None):
        self.O = O or yade.O
        self.registry = registry
        self.law = contact_law
        self.impactor_ids = list(impactor_ids)
        self.bed_ids = list(bed_ids)
        self.g = float(params.get("gravity_m_per_s2", 9.81))
        self.rows: list[dict] = []
        self._yade_keys: list[str] = []
        # the polyhedra law keeps its friction work in its own accumulator (traceEnergy=True)
        self._poly_laws = [f for e in self.O.engines if hasattr(e, "lawDispatcher") for f in e.lawDispatcher.functors
                           if type(f).__name__ == "Law2_PolyhedraGeom_PolyhedraPhys_Volumetric" and f.traceEnergy]

    def _group(self, ids):
        ke = pe = 0.0
        bodies = self.O.bodies
        for i in ids:
            b = bodies[i]
            if b is None or not b.dynamic:
                continue
            ke += kinetic_energy_j(b)
            pe += b.state.mass * self.g * b.state.pos[2]
        return ke, pe

    def _bed_pe(self) -> float:
        bodies, g = self.O.bodies, self.g
        return sum(bodies[i].state.mass * g * bodies[i].state.pos[2] for i in self.bed_ids)

    def _ke_as_yade_counts(self, ke_rock: float) -> float:
        """The rock kinetic energy as ``utils.kineticEnergy`` counts it: clumps by their members."""
        bodies, reg = self.O.bodies, self.registry
        clumps = [i for i in reg.ids() if reg[i].representation == "clump"]
        if not clumps:
            return ke_rock
        members = [m for i in clumps for m in reg[i].extra["members"] + reg[i].extra["mass_points"]]
        return (ke_rock - sum(kinetic_energy_j(bodies[i]) for i in clumps)
                + sum(kinetic_energy_j(bodies[m]) for m in members))

    def record(self) -> dict:
        O = self.O
        ke_r, pe_r = self._group(self.registry.ids())
        ke_i, pe_i = self._group(self.impactor_ids)
        if self.bed_ids:
            # the bed is every moving body that is neither rock nor impactor: its kinetic
            # energy is YADE's total (C++) minus theirs, which avoids a Python loop over it
            # (YADE's total counts a clump's members, not the clump)
            ke_b, pe_b = max(utils.kineticEnergy() - self._ke_as_yade_counts(ke_r) - ke_i, 0.0), self._bed_pe()
        else:
            ke_b, pe_b = 0.0, 0.0
        vmax = max((O.bodies[i].state.vel.norm() for i in self.registry.ids()), default=0.0)
        row = {"step": O.iter, "time_s": O.time, "ke_rock_j": ke_r, "ke_impactor_j": ke_i, "ke_bed_j": ke_b,
               "pe_rock_j": pe_r, "pe_impactor_j": pe_i, "pe_bed_j": pe_b,
               "elastic_rock_contacts_j": self.law.elastic_energy_j() if self.law else 0.0,
               "dashpot_dissipated_j": self.law.dissipated_j if self.law else 0.0,
               "poly_friction_dissipated_j": sum(f.plasticDissipation() for f in self._poly_laws),
               "n_rock": len(self.registry), "v_rock_max_m_per_s": vmax}
        if O.trackEnergy:
            for k, v in O.energy.items():
                if k not in self._yade_keys:
                    self._yade_keys.append(k)
                row["yade_" + k] = v
        self.rows.append(row)
        return row

    def write(self, path: str) -> None:
        cols = ["step", "time_s", "ke_rock_j", "ke_impactor_j", "ke_bed_j", "pe_rock_j", "pe_impactor_j",
                "pe_bed_j", "elastic_rock_contacts_j", "dashpot_dissipated_j", "poly_friction_dissipated_j", "n_rock",
                "v_rock_max_m_per_s"]
        cols += ["yade_" + k for k in self._yade_keys]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in self.rows:
            w.writerow([_fmt(r.get(c, 0.0)) for c in cols])
        write_text_atomic(path, buf.getvalue())


def _fmt(x):
    return x if isinstance(x, int) else repr(float(x))


class VtkSeries:
    """VTK snapshots of the scene under ``vtk/`` plus .pvd collections with physical time.

    Rocks (polyhedra) carry cell data id, parent_id, generation, volume_m3, d_eq_m,
    speed_m_per_s and velocity (one value per triangle of the body); spheres carry
    id, radius and velocity. ``sphere_ids`` limits the sphere output (e.g. ball + bed).
    """

    def __init__(self, registry, sphere_ids=(), directory: str = "vtk", O=None):
        self.O = O or yade.O
        self.registry = registry
        self.sphere_ids = list(sphere_ids)
        self.dir = directory
        os.makedirs(directory, exist_ok=True)
        self.exporter = export.VTKExporter(os.path.join(directory, "scene"))
        export._rockfrag_registry = registry   # read by the 'what' expressions below (eval in yade.export)
        self.frames: list[tuple[float, str, str]] = []

    def write(self) -> None:
        O = self.O
        n = len(self.frames) + 1          # numLabel 0 would be ignored by VTKExporter
        rock_ids = [i for i in self.registry.ids() if isinstance(O.bodies[i].shape, Polyhedra)]
        poly_file = sph_file = ""
        if rock_ids:
            self.exporter.exportPolyhedra(ids=rock_ids, numLabel=n, what=dict(
                id="b.id", parent_id="_rockfrag_registry[b.id].parent_id",
                generation="_rockfrag_registry[b.id].generation",
                volume_m3="_rockfrag_registry[b.id].volume_m3", d_eq_m="_rockfrag_registry[b.id].d_eq_m",
                speed_m_per_s="b.state.vel.norm()", velocity="b.state.vel"))
            poly_file = f"scene-polyhedra-{n:08d}.vtk"
        sph_ids = self.sphere_ids + [c for i in self.registry.ids() for c in self.registry.contact_ids(i)
                                     if isinstance(O.bodies[c].shape, Sphere)]   # clumps: their contact spheres
        if sph_ids:
            self.exporter.exportSpheres(ids=sph_ids, numLabel=n, what=dict(
                id="b.id", velocity="b.state.vel"))
            sph_file = f"scene-spheres-{n:08d}.vtk"
        self.frames.append((O.time, poly_file, sph_file))
        self.write_pvd()

    def write_every(self, period_s) -> None:
        """Write a frame if ``period_s`` (s, None: never) has passed since the last one."""
        if period_s and self.O.time >= self.frames[-1][0] + period_s:
            self.write()

    def write_pvd(self) -> None:
        for name, col in (("rocks.pvd", 1), ("spheres.pvd", 2)):
            items = [(f[0], f[col]) for f in self.frames if f[col]]
            if not items:
                continue
            lines = ['<?xml version="1.0"?>',
                     '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
            lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file="{fn}"/>' for t, fn in items]
            lines += ["  </Collection>", "</VTKFile>", ""]
            write_text_atomic(os.path.join(self.dir, name), "\n".join(lines))
