"""The final fragments of a run as closed triangulated surfaces, written for CAD and GIS tools.

:func:`final_fragments` reads the last frame of the run's VTK series (``vtk/run.pvd``, through
``render_scene.load_snapshot``): polyhedra and clump fragments are triangles grouped by their
cell field ``id``; a sphere fragment (a point with a radius) becomes a triangulated sphere
(``pyvista.Sphere``) scaled so that it encloses the sphere's volume 4/3 pi r^3. Bed grains and
the drop-weight ball (generation -1) are not fragments. Each surface is checked closed (every
edge shared by exactly two triangles) and oriented outward (``vtkPolyDataNormals``), so that
its enclosed volume (``vtkMassProperties``) is the body's.

:func:`write_fragments` writes them with meshio: ``vtu`` and ``ply`` one file holding every
fragment with per-face arrays :data:`FIELDS` (PLY as ASCII face properties written by plyfile:
meshio's PLY writer drops cell data, and its binary reader misreads face properties);
``stl`` and ``obj`` carry no per-face data, so one file per fragment plus
:data:`INDEX_NAME` (id, mass_kg, generation, volume_m3, file). Every file is written atomically.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import meshio
import numpy as np
import pandas as pd
import pyvista as pv
from plyfile import PlyData, PlyElement

from ..core.atomic_io import write_csv_atomic, write_with_atomic
from ..core.nodes import require_writable_target
from ..run.rundir import is_kept, run_status
from .render_scene import load_snapshot

FORMATS = ("stl", "ply", "obj", "vtu")
#: formats holding every fragment in one file, with per-face arrays; the others: a file per fragment
ONE_FILE = ("ply", "vtu")
#: the per-fragment values every format keeps (per face, or in the index)
FIELDS = ("id", "mass_kg", "generation", "volume_m3")
INDEX_NAME = "fragments_index.csv"
#: resolution of a sphere fragment's surface (vtkSphereSource): 2 x 24 x (12 - 2) = 480 triangles
SPHERE_THETA, SPHERE_PHI = 24, 12


@dataclass(frozen=True)
class Fragments:
    """The rock bodies of one VTK frame: a row of :data:`FIELDS` and a closed outward surface each."""

    time_s: float
    table: pd.DataFrame            # FIELDS, one row per fragment, ordered by id
    surfaces: tuple                # pv.PolyData per row of ``table``: triangles, float64 points


def default_out(run_dir, fmt: str) -> Path:
    """RUN_DIR/export/fragments.<fmt> (vtu, ply), or the folder RUN_DIR/export/fragments_<fmt>/ (stl, obj:
    one folder per format, so that the two indexes do not overwrite each other)."""
    return Path(run_dir) / "export" / (f"fragments.{fmt}" if fmt in ONE_FILE else f"fragments_{fmt}")


def check_run_dir(run_dir) -> Path:
    """``run_dir`` as a Path if it holds a finished run (status completed or cut, with its completion
    marker); else ValueError naming it."""
    p = Path(run_dir)
    if not p.is_dir():
        raise ValueError(f"RUN_DIR {str(run_dir)!r} is not a directory")
    if not is_kept(p):
        status = run_status(p)
        why = "it holds no run.json" if status is None else f"its run.json says status {status!r}"
        raise ValueError(f"RUN_DIR {str(run_dir)!r} is not a finished run directory ({why}; completed or cut "
                         "with completed.json is needed)")
    return p


@lru_cache(maxsize=1)
def _unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    """Points and triangles of a triangulated sphere of volume 4/3 pi (radius 1, scaled up)."""
    s = pv.Sphere(radius=1.0, theta_resolution=SPHERE_THETA, phi_resolution=SPHERE_PHI)
    scale = (4.0 / 3.0 * math.pi / s.volume) ** (1.0 / 3.0)
    return np.asarray(s.points, dtype=float) * scale, np.asarray(s.regular_faces)


def _closed_outward(points: np.ndarray, tris: np.ndarray, body: int, where) -> pv.PolyData:
    """The surface of one body, its unused points dropped, checked closed and oriented outward."""
    used, local = np.unique(tris, return_inverse=True)
    surf = pv.PolyData.from_regular_faces(points[used], local.reshape(-1, 3))
    edges = surf.extract_feature_edges(boundary_edges=True, non_manifold_edges=True, feature_edges=False,
                                       manifold_edges=False)
    if edges.n_cells:
        raise ValueError(f"{where}: fragment {body}: open surface ({edges.n_cells} edge(s) not shared by exactly "
                         "two triangles)")
    out = surf.compute_normals(cell_normals=True, point_normals=False, consistent_normals=True,
                               auto_orient_normals=False, non_manifold_traversal=False)
    pts, faces = np.asarray(out.points, dtype=float), np.asarray(out.regular_faces)
    # outward = positive enclosed volume (divergence theorem); VTK's auto-orientation, a heuristic
    # from one extreme point's normal, turned one clump cell of a test run inside out
    if _signed_volume_m3(pts, faces) < 0.0:
        faces = faces[:, ::-1]
    return pv.PolyData.from_regular_faces(pts, faces)


def _signed_volume_m3(points: np.ndarray, tris: np.ndarray) -> float:
    """Volume enclosed by consistently oriented triangles, positive when they face outward:
    sum of p0 . (p1 x p2) / 6 (the divergence theorem).

    >>> cube = pv.Cube().triangulate()
    >>> round(_signed_volume_m3(np.asarray(cube.points), np.asarray(cube.regular_faces)), 12)
    1.0
    """
    v = points[tris]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)


def _values(data, k: int, where) -> dict:
    missing = [f for f in FIELDS if f not in data]
    if missing:
        raise ValueError(f"{where}: the VTK frame's bodies lack {missing}: not a series this version writes")
    return {f: (int if f in ("id", "generation") else float)(data[f][k]) for f in FIELDS}


def final_fragments(run_dir) -> Fragments:
    """The fragments of the last frame of ``run_dir``'s VTK series (ValueError when there is none, or no
    fragment in it)."""
    snap = load_snapshot(run_dir)
    where = Path(run_dir) / "vtk"
    rows, surfaces = [], []
    if snap.rocks is not None and snap.rocks.n_cells:
        rocks = snap.rocks.triangulate()   # a no-op on the series' triangles; cell data follow a polygon
        cd = rocks.cell_data
        ids = np.asarray(cd["id"]).astype(np.int64)
        points, tris = np.asarray(rocks.points, dtype=float), rocks.regular_faces
        for body in np.unique(ids):
            sel = ids == body
            rows.append(_values(cd, int(np.flatnonzero(sel)[0]), where))
            surfaces.append(_closed_outward(points, tris[sel], int(body), where))
    if snap.rock_spheres is not None and snap.rock_spheres.n_points:
        pd_ = snap.rock_spheres.point_data
        unit, faces = _unit_sphere()
        for k, centre in enumerate(np.asarray(snap.rock_spheres.points, dtype=float)):
            rows.append(_values(pd_, k, where))
            surfaces.append(pv.PolyData.from_regular_faces(unit * float(pd_["radius"][k]) + centre, faces))
    if not rows:
        raise ValueError(f"{where}: the last VTK frame (t = {snap.time_s:g} s) holds no fragment: nothing to export")
    table = pd.DataFrame(rows, columns=list(FIELDS))
    order = np.argsort(table["id"].to_numpy(), kind="stable")
    return Fragments(snap.time_s, table.iloc[order].reset_index(drop=True), tuple(surfaces[i] for i in order))


def targets(fragments: Fragments, fmt: str, out) -> list[Path]:
    """The files an export of ``fragments`` as ``fmt`` writes under ``out``, the index last."""
    out = Path(out)
    if fmt in ONE_FILE:
        return [out]
    return [out / f"fragment_{i}.{fmt}" for i in fragments.table["id"]] + [out / INDEX_NAME]


def write_fragments(fragments: Fragments, fmt: str, out) -> list[Path]:
    """Write ``fragments`` as ``fmt`` (:data:`FORMATS`) to ``out`` (a file for vtu and ply, a folder for
    stl and obj); every target is checked before the first is written. Returns the files written."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    paths = targets(fragments, fmt, out)
    for p in paths:   # a FIFO or a device where a fragment's file goes: refused before anything is written
        require_writable_target(p)
    if fmt in ONE_FILE:
        points, tris, per_face = _merged(fragments)
        write = _write_ply if fmt == "ply" else _write_vtu
        return [write_with_atomic(paths[0], lambda tmp: write(tmp, points, tris, per_face))]
    for path, surf in zip(paths, fragments.surfaces):
        mesh = meshio.Mesh(np.asarray(surf.points, dtype=float), [("triangle", surf.regular_faces)])
        write_with_atomic(path, lambda tmp, m=mesh: meshio.write(tmp, m, file_format=fmt))
    index = fragments.table.assign(file=[p.name for p in paths[:-1]])
    write_csv_atomic(index, paths[-1], float_format=None)
    return paths


def _merged(fragments: Fragments) -> tuple[np.ndarray, np.ndarray, dict]:
    """Every surface in one set of points and triangles, with :data:`FIELDS` per triangle."""
    counts = [s.n_points for s in fragments.surfaces]
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    points = np.concatenate([np.asarray(s.points, dtype=float) for s in fragments.surfaces])
    tris = np.concatenate([s.regular_faces + o for s, o in zip(fragments.surfaces, offsets)])
    n_tris = [s.n_cells for s in fragments.surfaces]
    per_face = {f: np.repeat(fragments.table[f].to_numpy(), n_tris) for f in FIELDS}
    return points, tris, per_face


def _write_vtu(path, points, tris, per_face) -> None:
    meshio.write(path, meshio.Mesh(points, [("triangle", tris)], cell_data={k: [v] for k, v in per_face.items()}),
                 file_format="vtu")


def _write_ply(path, points, tris, per_face) -> None:
    """ASCII PLY, doubles at full precision, faces with the properties id, mass_kg, generation, volume_m3."""
    vertex = np.rec.fromarrays(points.T, names="x,y,z")
    face = np.empty(len(tris), dtype=[("vertex_indices", "<i4", (3,))] + [
        (k, "<i4" if k in ("id", "generation") else "<f8") for k in FIELDS])
    face["vertex_indices"] = tris
    for k, v in per_face.items():
        face[k] = v
    PlyData([PlyElement.describe(vertex, "vertex"),
             PlyElement.describe(face, "face", len_types={"vertex_indices": "u1"})], text=True).write(str(path))
