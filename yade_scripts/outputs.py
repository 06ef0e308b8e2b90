"""Output writers of a run directory (runs inside YADE; stdlib + numpy + yade only).

* ``fragments.csv``: one row per rock body in the registry (final state), columns
  :data:`FRAGMENT_COLUMNS`.
* ``energy.csv``: time series written by :class:`EnergyRecorder` (columns in its doc).
* ``vtk/``: VTK XML PolyData files (rocks as triangulated polyhedra, spheres as
  points with a radius) with per-body cell/point data (:class:`VtkSeries`), and
  ``vtk/rocks.pvd`` / ``vtk/spheres.pvd`` / ``vtk/run.pvd`` (both, one part each)
  collections carrying the physical time.
Every file is written to a temporary name and moved into place (os.replace).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os

import numpy as np
import yade
from yade import Vector3, utils
from yade.wrapper import Polyhedra, Sphere

from . import vtk_xml
from .bulk import Coordinates
from .fragment_table import FRAGMENT_COLUMNS, FRAGMENT_STATES, fragment_row, rest_or_moving  # noqa: F401 (the table's columns, states)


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


def _touching(O, registry, bid) -> bool:
    return any(i.isReal for cid in registry.contact_ids(bid) for i in O.bodies[cid].intrs())


def write_fragments_csv(path: str, registry, O=None, parked=None, origin_xy=None, rest_speed_m_per_s=None,
                        rested=None) -> int:
    """Write fragments.csv (one row per rock body, sorted by id); returns the number of rows.

    ``parked``: body id -> its exit record (yade_scripts/ground.py) for the bodies that left the
    domain: their row gives the exit position and velocity. ``origin_xy``: the block's first
    contact point; ``travel_m`` is the horizontal distance from it (empty without it).
    ``rest_speed_m_per_s``: the run's rest speed (without it, every body in the domain is "moving"
    unless its speed is 0). ``rested``: the ids the run's rest rule judged at rest at its last check
    (rest_rule "window", yade_scripts/run_end.py): "rest" if slow, whether or not they touch anything now."""
    O = O or yade.O
    parked = parked or {}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FRAGMENT_COLUMNS)
    for info in registry.infos():
        s = O.bodies[info.body_id].state
        ex = parked.get(info.body_id)
        exit_cols = ["", "", "", ""]
        if ex is not None and "rest_x_m" in ex:
            pos, vel = (ex["rest_x_m"], ex["rest_y_m"], ex["rest_z_m"]), (0.0, 0.0, 0.0)
            state, t_exit = "run_out", repr(float(ex["time_s"]))
            exit_cols = [repr(float(ex[k])) for k in ("x_m", "y_m", "z_m", "speed_m_per_s")]
        elif ex is not None:
            pos = (ex["x_m"], ex["y_m"], ex["z_m"])
            vel = (ex["vx_m_per_s"], ex["vy_m_per_s"], ex["vz_m_per_s"])
            state, t_exit = "left_domain", repr(float(ex["time_s"]))
            exit_cols = [repr(float(ex[k])) for k in ("x_m", "y_m", "z_m", "speed_m_per_s")]
        else:
            pos = tuple(float(s.pos[k]) for k in range(3))
            vel = tuple(float(s.vel[k]) for k in range(3))
            fast = s.vel.norm() + s.angVel.norm() * 0.5 * info.d_eq_m
            state = rest_or_moving(fast, _touching(O, registry, info.body_id), rest_speed_m_per_s,
                                   judged_at_rest=info.body_id in (rested or ()))
            t_exit = ""
        w.writerow(fragment_row(info, pos, vel, state, origin_xy, t_exit, exit_cols))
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
    law, which YADE keeps out of O.energy); work_on_ground_j (cumulative work of the rock
    contacts on the bed spheres: the energy the rock hands to the ground); rolling_dissipated_j
    (cumulative work of the rolling resistance of round-membered fragments, contact.py);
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
        self._bed_mg = self._bed_z = None     # the bed's m g (N) and its z reader, at the first record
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
        """m g z of the bed (J), summed in the bed's id order: each sphere's m g once (masses do not
        change), its z from one C++ pass (:class:`yade_scripts.bulk.Coordinates`)."""
        if self._bed_mg is None:
            bodies, g = self.O.bodies, self.g
            self._bed_mg = [bodies[i].state.mass * g for i in self.bed_ids]
            self._bed_z = Coordinates(self.O, self.bed_ids)
        return sum(mg * z for mg, z in zip(self._bed_mg, self._bed_z.axis(2)))

    def record(self) -> dict:
        O = self.O
        ke_r, pe_r = self._group(self.registry.ids())
        ke_i, pe_i = self._group(self.impactor_ids)
        if self.bed_ids:
            # the bed is every moving body that is neither rock nor impactor: its kinetic
            # energy is YADE's total (C++) minus theirs, which avoids a Python loop over it.
            # YADE's total counts a clump, not its members (measured: equal to the clumps' sum to
            # the last bit, for 8 spinning clump fragments; their members' sum differs by 1e-14)
            ke_b, pe_b = max(utils.kineticEnergy() - ke_r - ke_i, 0.0), self._bed_pe()
        else:
            ke_b, pe_b = 0.0, 0.0
        vmax = max((O.bodies[i].state.vel.norm() for i in self.registry.ids()), default=0.0)
        row = {"step": O.iter, "time_s": O.time, "ke_rock_j": ke_r, "ke_impactor_j": ke_i, "ke_bed_j": ke_b,
               "pe_rock_j": pe_r, "pe_impactor_j": pe_i, "pe_bed_j": pe_b,
               "elastic_rock_contacts_j": self.law.elastic_energy_j() if self.law else 0.0,
               "dashpot_dissipated_j": self.law.dissipated_j if self.law else 0.0,
               "poly_friction_dissipated_j": sum(f.plasticDissipation() for f in self._poly_laws),
               "work_on_ground_j": getattr(self.law, "work_on_others_j", 0.0) if self.law else 0.0,
               "rolling_dissipated_j": getattr(self.law, "rolling_dissipated_j", 0.0) if self.law else 0.0,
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
                "pe_bed_j", "elastic_rock_contacts_j", "dashpot_dissipated_j", "poly_friction_dissipated_j",
                "work_on_ground_j", "rolling_dissipated_j", "n_rock", "v_rock_max_m_per_s"]
        cols += ["yade_" + k for k in self._yade_keys]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in self.rows:
            w.writerow([_fmt(r.get(c, 0.0)) for c in cols])
        write_text_atomic(path, buf.getvalue())


def _fmt(x):
    return x if isinstance(x, int) else repr(float(x))


#: the parts of a rockfall's energy budget (:func:`energy_budget`), in the order a figure stacks them
BUDGET_PARTS = ("kinetic_j", "elastic_j", "left_bed_j", "contact_losses_j", "work_on_ground_j",
                "fracture_work_j", "fines_kinetic_j", "sleep_losses_j", "potential_change_j", "residual_j")


def parked_potential_j(parked: dict, g: float) -> float:
    """Potential energy (J) of the bodies handed on beyond the bed, where they came to rest (the lumped
    run-out's ``rest_z_m``) or, parked at the domain's edge, where they left: a parked body is not
    dynamic, so the recorder's ``pe_rock_j`` no longer counts it."""
    return math.fsum(p["mass_kg"] * g * p.get("rest_z_m", p["z_m"]) for p in parked.values())


def energy_budget(recorder, parked: dict, breakage=None, flights=None) -> dict:
    """Where the block's kinetic energy at impact went, in J (docs/scenes.md, "Energy budget").

    ``initial_kinetic_j`` (the block's, m g h) = ``kinetic_j`` (rock bodies still in the domain,
    translation and rotation) + ``elastic_j`` (in the rock contacts) + ``left_bed_j``
    (what the ground beyond the bed took from the bodies that left it: their kinetic energy then,
    and the potential energy of their fall to where the lumped run-out put them to rest) + ``contact_losses_j`` (the rock
    contacts' dashpots, friction and rolling resistance) + ``work_on_ground_j`` (work of the rock contacts on the bed
    spheres: what the ground took) + ``fracture_work_j`` (what the replacements took out: the
    parents' contact energy and what neither fragments nor fines took) + ``fines_kinetic_j``
    (kinetic energy the fines took away) + ``sleep_losses_j`` (what resting bodies still had when
    they were put to sleep for a flight, yade_scripts/flight.py) + ``potential_change_j`` (potential energy of the bodies
    at the end, the handed-on ones where they came to rest (:func:`parked_potential_j`), plus what the fines had when they left, less the
    block's at the start: negative when the rock came down into the bed) + ``residual_j`` (the
    integration's error; every other part is measured on its own).
    """
    first, last = recorder.rows[0], recorder.rows[-1]
    ledger = breakage.ledger.ledger if breakage is not None else []
    fines_pe = math.fsum(float(r.get("fines_potential_j", 0.0)) for r in ledger)
    out = {"initial_kinetic_j": float(first["ke_rock_j"]), "initial_potential_j": float(first["pe_rock_j"]),
           "kinetic_j": float(last["ke_rock_j"]),
           "elastic_j": float(last["elastic_rock_contacts_j"]),
           "left_bed_j": math.fsum(p.get("runout_loss_j", p.get("kinetic_j", 0.0)) for p in parked.values()),
           "contact_losses_j": float(last["dashpot_dissipated_j"]) + float(last.get("yade_plastDissip", 0.0))
           + float(last["poly_friction_dissipated_j"]) + float(last.get("rolling_dissipated_j", 0.0)),
           "work_on_ground_j": float(last["work_on_ground_j"]),
           "fracture_work_j": math.fsum(float(r.get("fracture_work_j", 0.0)) for r in ledger),
           "fines_kinetic_j": math.fsum(float(r.get("fines_kinetic_j", 0.0)) for r in ledger),
           "sleep_losses_j": float(getattr(flights, "sleep_losses_j", 0.0)),
           "potential_change_j": float(last["pe_rock_j"]) + fines_pe + parked_potential_j(parked, recorder.g)
           - float(first["pe_rock_j"])}
    out["residual_j"] = out["initial_kinetic_j"] - math.fsum(out[k] for k in BUDGET_PARTS if k != "residual_j")
    return out


#: per-body fields of every VTK file (cell data of polyhedra, point data of spheres)
VTK_FIELDS = ("id", "parent_id", "generation", "mass_kg", "volume_m3", "d_eq_m", "speed_m_per_s", "velocity")


class _BodyFields:
    """Per-body values of the VTK series.

    Rock bodies (in the registry) give their registry values; other bodies (bed spheres,
    the drop-weight ball) give parent_id = generation = -1, their YADE mass and, for a
    sphere, d_eq = 2 r (kept per id: they do not change): every series carries the same fields.
    """

    def __init__(self, registry):
        self.registry = registry
        self._fixed: dict[int, tuple] = {}

    def _static(self, b) -> tuple:
        info = self.registry[b.id] if b.id in self.registry else None
        if info is not None:
            return info.parent_id, info.generation, info.mass_kg, info.volume_m3, info.d_eq_m
        got = self._fixed.get(b.id)
        if got is None:
            vol = (4.0 / 3.0 * math.pi * b.shape.radius ** 3 if isinstance(b.shape, Sphere)
                   else float(b.shape.GetVolume()))
            got = self._fixed[b.id] = (-1, -1, float(b.state.mass), vol, (6.0 * vol / math.pi) ** (1.0 / 3.0))
        return got

    def table(self, bodies) -> dict:
        """{field: list of one value (or xyz triple) per body} for :data:`VTK_FIELDS`."""
        cols = {k: [] for k in VTK_FIELDS}
        for b in bodies:
            parent, gen, mass, vol, d_eq = self._static(b)
            v = b.state.vel
            for k, x in (("id", b.id), ("parent_id", parent), ("generation", gen), ("mass_kg", mass),
                         ("volume_m3", vol), ("d_eq_m", d_eq), ("speed_m_per_s", v.norm()),
                         ("velocity", (v[0], v[1], v[2]))):
                cols[k].append(x)
        return cols


class VtkSeries:
    """VTK snapshots of the scene under ``vtk/`` plus .pvd collections with physical time.

    Files are VTK XML PolyData (:mod:`yade_scripts.vtk_xml`, full double precision):
    ``scene-polyhedra-N.vtp`` (rock polyhedra and clump fragments' clipped cells: their
    triangulated surfaces, the vertices of each body written separately) and ``scene-spheres-N.vtp`` (sphere fragments and
    ``sphere_ids``, e.g. ball or bed: one vertex cell per sphere, point data ``radius``).
    Every body carries :data:`VTK_FIELDS` (id, parent_id, generation, mass_kg, volume_m3,
    d_eq_m, speed_m_per_s, velocity): polyhedra as cell data, one value per triangle;
    spheres as point data; bed and ball have parent_id = generation = -1. ``rocks.pvd``
    and ``spheres.pvd`` list each series, ``run.pvd`` both (part 0 rocks, part 1 spheres),
    at the physical time O.time (s): ParaView opens ``run.pvd`` as the whole run.
    """

    def __init__(self, registry, sphere_ids=(), directory: str = "vtk", O=None):
        self.O = O or yade.O
        self.registry = registry
        self.sphere_ids = list(sphere_ids)
        self.dir = directory
        os.makedirs(directory, exist_ok=True)
        self.fields = _BodyFields(registry)
        self.frames: list[tuple[float, str, str]] = []
        self._clump_surfaces: dict[int, tuple] = {}

    def _write_file(self, name: str, data: bytes) -> str:
        tmp = os.path.join(self.dir, f".{name}.tmp{os.getpid()}")
        with open(tmp, "wb") as fh:
            fh.write(data)
        os.replace(tmp, os.path.join(self.dir, name))
        return name

    def _is_clump(self, body_id: int) -> bool:
        return self.registry[body_id].representation == "clump"

    def _clump_surface(self, b):
        """Vertices (body frame) and outward triangles of a clump fragment's clipped cell,
        from the registry's ``local_vertices`` (they never change: computed once per body)."""
        got = self._clump_surfaces.get(b.id)
        if got is None:
            from scipy.spatial import ConvexHull
            v = np.asarray(self.registry[b.id].extra["local_vertices"], dtype=float)
            hull = ConvexHull(v)
            tris = hull.simplices.copy()
            normal = np.cross(v[tris[:, 1]] - v[tris[:, 0]], v[tris[:, 2]] - v[tris[:, 0]])
            inward = np.einsum("ij,ij->i", normal, hull.equations[:, :3]) < 0   # Qhull's facet normals point out
            tris[inward] = tris[inward][:, [0, 2, 1]]
            got = self._clump_surfaces[b.id] = ([Vector3(*map(float, x)) for x in v], tris.ravel().tolist())
        return got

    def _polyhedra(self, bodies) -> bytes:
        points, polys, per_cell = [], [], []
        for b in bodies:
            pos, ori = b.state.pos, b.state.ori
            base = len(points)
            if isinstance(b.shape, Polyhedra):
                verts, f = b.shape.v, b.shape.GetSurfaceTriangulation()
            else:
                verts, f = self._clump_surface(b)
            for v in verts:
                p = pos + ori * v
                points.append((p[0], p[1], p[2]))
            tris = [[base + f[3 * i], base + f[3 * i + 1], base + f[3 * i + 2]] for i in range(len(f) // 3)]
            polys += tris
            per_cell.append(len(tris))
        body = self.fields.table(bodies)
        cell_data = {k: [x for x, n in zip(col, per_cell) for _ in range(n)] for k, col in body.items()}
        return vtk_xml.polydata_bytes(points, polys=polys, cell_data=cell_data)

    def _spheres(self, bodies) -> bytes:
        points = [(b.state.pos[0], b.state.pos[1], b.state.pos[2]) for b in bodies]
        data = {"radius": [b.shape.radius for b in bodies]}
        data.update(self.fields.table(bodies))
        return vtk_xml.polydata_bytes(points, verts=True, point_data=data)

    def write(self) -> None:
        O = self.O
        n = len(self.frames) + 1
        rocks = [O.bodies[i] for i in self.registry.ids()
                 if isinstance(O.bodies[i].shape, Polyhedra) or self._is_clump(i)]
        poly_file = sph_file = ""
        if rocks:
            poly_file = self._write_file(f"scene-polyhedra-{n:08d}.vtp", self._polyhedra(rocks))
        # sphere fragments and the scene's spheres; a clump fragment is drawn as its cell
        # (above), its contact spheres are not bodies of the fragment distribution
        spheres = [O.bodies[i] for i in self.sphere_ids] + [O.bodies[i] for i in self.registry.ids()
                                                            if isinstance(O.bodies[i].shape, Sphere)]
        if spheres:
            sph_file = self._write_file(f"scene-spheres-{n:08d}.vtp", self._spheres(spheres))
        self.frames.append((O.time, poly_file, sph_file))
        self.write_pvd()

    def write_every(self, period_s, growth: float = 0.0) -> None:
        """Write a frame if max(``period_s``, ``growth`` x the time so far) has passed since the last
        one (``period_s`` None: never)."""
        if period_s and self.O.time >= self.frames[-1][0] + max(period_s, growth * self.O.time):
            self.write()

    def write_pvd(self) -> None:
        for name, cols in (("rocks.pvd", (1,)), ("spheres.pvd", (2,)), ("run.pvd", (1, 2))):
            items = [(f[0], part, f[col]) for f in self.frames for part, col in enumerate(cols) if f[col]]
            if not items:
                continue
            lines = ['<?xml version="1.0"?>',
                     '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
            lines += [f'    <DataSet timestep="{t!r}" group="" part="{p}" file="{fn}"/>' for t, p, fn in items]
            lines += ["  </Collection>", "</VTKFile>", ""]
            write_text_atomic(os.path.join(self.dir, name), "\n".join(lines))
