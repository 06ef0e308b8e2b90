"""Output writers of a LIGGGHTS run: the same files and columns as the YADE scenes (docs/engines.md).

* ``fragments.csv``: one row per rock body, the columns of yade_scripts/fragment_table.py.
* ``energy.csv``: one row per record, the columns of yade_scripts/outputs.py's EnergyRecorder;
  ``dashpot_dissipated_j`` and ``poly_friction_dissipated_j`` are YADE's own accumulators and are
  written as nan here (LIGGGHTS' Hertz dashpot is not tracked).
* ``vtk/``: VTK XML PolyData (``yade_scripts.vtk_xml``): ``scene-polyhedra-N.vtp`` (each rock body's
  cell, triangulated; cell data per body), ``scene-spheres-N.vtp`` (bed spheres and the drop-weight
  ball, point data), ``rocks.pvd``, ``spheres.pvd``, ``run.pvd`` with the physical time; the fields
  :data:`VTK_FIELDS` (bed and ball: parent_id = generation = -1).

Every file is written to a temporary name and moved into place. The text formats are YADE's;
the YADE writers import yade, so these are kept here (the pure parts could move to one shared
module: docs/engines.md).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os

import numpy as np
from scipy.spatial import ConvexHull

from yade_scripts import vtk_xml
from yade_scripts.fragment_table import FRAGMENT_COLUMNS, fragment_row, rest_or_moving

ENERGY_COLUMNS = ("step", "time_s", "ke_rock_j", "ke_impactor_j", "ke_bed_j", "pe_rock_j", "pe_impactor_j",
                  "pe_bed_j", "elastic_rock_contacts_j", "dashpot_dissipated_j", "poly_friction_dissipated_j",
                  "n_rock", "v_rock_max_m_per_s")
VTK_FIELDS = ("id", "parent_id", "generation", "mass_kg", "volume_m3", "d_eq_m", "speed_m_per_s", "velocity")


def write_text_atomic(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _json_default(x):
    try:
        return float(x)
    except Exception:
        return str(x)


def write_json_atomic(path: str, obj) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _fmt(x):
    return x if isinstance(x, int) else repr(float(x))


def write_fragments_csv(path: str, registry, state, origin_xy=None, rest_speed_m_per_s=None, touching=(),
                        half_extent_m=None, rested=None) -> int:
    """fragments.csv of the rock bodies (sorted by id; yade_scripts/fragment_table.py's columns). ``state``:
    "left_domain" beyond the bed's half extent ``half_extent_m`` (the LIGGGHTS rockfall has no ground
    beyond its bed), else "rest" when touching something (``touching``: body ids) and slower than
    ``rest_speed_m_per_s`` (fastest material point, |v| + |w| d_eq / 2, as in YADE), else "moving";
    ``travel_m`` from the block's first contact point ``origin_xy``; ``rested``: the ids the run's rest
    rule "window" judged at rest at its last check ("rest" if slow, touching or not; as in YADE)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FRAGMENT_COLUMNS)
    touching = set(touching)
    for info in registry.infos():
        r = state.row(info.body_id)
        x, v, om = state["x"][r], state["v"][r], state["w"][r]
        if half_extent_m is not None and (abs(float(x[0])) > half_extent_m or abs(float(x[1])) > half_extent_m):
            where = "left_domain"
        else:
            fast = float(np.linalg.norm(v)) + float(np.linalg.norm(om)) * 0.5 * info.d_eq_m
            where = rest_or_moving(fast, info.body_id in touching, rest_speed_m_per_s,
                                   judged_at_rest=info.body_id in (rested or ()))
        w.writerow(fragment_row(info, [float(c) for c in x], [float(c) for c in v], where, origin_xy))
    write_text_atomic(path, buf.getvalue())
    return len(registry)


class EnergyRecorder:
    """Rows of energy.csv (module doc); :meth:`record` takes the values the scene measured."""

    def __init__(self):
        self.rows: list = []

    def record(self, **row) -> dict:
        row.setdefault("dashpot_dissipated_j", math.nan)
        row.setdefault("poly_friction_dissipated_j", math.nan)
        self.rows.append(row)
        return row

    def write(self, path: str) -> None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(ENERGY_COLUMNS)
        for r in self.rows:
            w.writerow([_fmt(r.get(c, 0.0)) for c in ENERGY_COLUMNS])
        write_text_atomic(path, buf.getvalue())


def _hull_triangles(local: np.ndarray) -> np.ndarray:
    """Outward triangles of a convex vertex set (Qhull's facets, oriented by its normals)."""
    hull = ConvexHull(local)
    tris = hull.simplices.copy()
    normal = np.cross(local[tris[:, 1]] - local[tris[:, 0]], local[tris[:, 2]] - local[tris[:, 0]])
    inward = np.einsum("ij,ij->i", normal, hull.equations[:, :3]) < 0
    tris[inward] = tris[inward][:, [0, 2, 1]]
    return tris


class VtkSeries:
    """VTK snapshots under ``vtk/`` (module doc). ``write(time_s, rocks, spheres)``: ``rocks`` a list of
    (registry info, world vertices, velocity); ``spheres`` a dict of arrays (id, x, r, mass, v)."""

    def __init__(self, directory: str = "vtk", write_files: bool = True):
        self.dir = directory
        self.write_files = write_files      # False on the processes of a parallel run but the first
        if write_files:
            os.makedirs(directory, exist_ok=True)
        self.frames: list = []
        self._tris: dict = {}

    def _write_file(self, name: str, data: bytes) -> str:
        tmp = os.path.join(self.dir, f".{name}.tmp{os.getpid()}")
        with open(tmp, "wb") as fh:
            fh.write(data)
        os.replace(tmp, os.path.join(self.dir, name))
        return name

    def _polyhedra(self, rocks) -> bytes:
        points, polys, per_cell = [], [], []
        cols = {k: [] for k in VTK_FIELDS}
        for info, verts, vel in rocks:
            tris = self._tris.get(info.body_id)
            if tris is None:
                tris = self._tris[info.body_id] = _hull_triangles(np.asarray(info.extra["local_vertices"]))
            base = len(points)
            points += [tuple(p) for p in np.asarray(verts, dtype=float)]
            polys += [[base + int(a), base + int(b), base + int(c)] for a, b, c in tris]
            per_cell.append(len(tris))
            v = np.asarray(vel, dtype=float)
            for k, x in (("id", info.body_id), ("parent_id", info.parent_id), ("generation", info.generation),
                         ("mass_kg", info.mass_kg), ("volume_m3", info.volume_m3), ("d_eq_m", info.d_eq_m),
                         ("speed_m_per_s", float(np.linalg.norm(v))), ("velocity", tuple(float(c) for c in v))):
                cols[k].append(x)
        cell_data = {k: [x for x, n in zip(col, per_cell) for _ in range(n)] for k, col in cols.items()}
        return vtk_xml.polydata_bytes(points, polys=polys, cell_data=cell_data)

    @staticmethod
    def _spheres(s: dict) -> bytes:
        r = np.asarray(s["r"], dtype=float)
        vol = 4.0 / 3.0 * math.pi * r ** 3
        v = np.asarray(s["v"], dtype=float)
        n = len(r)
        data = {"radius": r, "id": np.asarray(s["id"], dtype=np.int64), "parent_id": -np.ones(n, dtype=np.int64),
                "generation": -np.ones(n, dtype=np.int64), "mass_kg": np.asarray(s["mass"], dtype=float),
                "volume_m3": vol, "d_eq_m": 2.0 * r, "speed_m_per_s": np.sqrt((v * v).sum(axis=1)), "velocity": v}
        return vtk_xml.polydata_bytes(np.asarray(s["x"], dtype=float), verts=True, point_data=data)

    def write(self, time_s: float, rocks, spheres: dict | None) -> None:
        n = len(self.frames) + 1
        if not self.write_files:
            self.frames.append((float(time_s), "", ""))
            return
        poly = self._write_file(f"scene-polyhedra-{n:08d}.vtp", self._polyhedra(rocks)) if rocks else ""
        sph = (self._write_file(f"scene-spheres-{n:08d}.vtp", self._spheres(spheres))
               if spheres is not None and len(spheres["r"]) else "")
        self.frames.append((float(time_s), poly, sph))
        self.write_pvd()

    def due(self, time_s: float, period_s) -> bool:
        return bool(period_s) and time_s >= self.frames[-1][0] + period_s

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
