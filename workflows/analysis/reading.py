"""Read the rock bodies of a run: ``fragments.csv``, a ``.pvd`` series, or one VTK file.

:func:`read_fragments` returns one row per body with at least ``id``, ``volume_m3``,
``mass_kg`` (NaN where the density is unknown) and ``d_eq_m`` = (6 V / pi)^(1/3), the
equivalent-sphere diameter used for every size in this project, plus every other field
found (per-body fields of VTK files, all columns of ``fragments.csv``).

VTK files are read by VTK's own readers through pyvista (:func:`read_vtk_mesh`: legacy
``.vtk``, ASCII or binary, any dataset; XML ``.vtu``/``.vtp``; ``.pvd`` collections with
``pyvista.PVDReader``). Files of ``yade.export.VTKExporter`` are legacy ASCII ``POLYDATA``:

* ``exportPolyhedra``: the surface of each polyhedron as triangles, cell data one value
  per triangle. Triangles are grouped into bodies by the cell field ``id`` (or ``body_id``)
  when present, otherwise by connected components of the mesh (YADE writes each body's
  vertices separately, so bodies never share a point). Each body's surface must be closed
  (no boundary or non-manifold edge, ``extract_feature_edges``) and in one piece; it is
  oriented outward (``vtkPolyDataNormals``) and its volume is VTK's ``vtkMassProperties``
  (divergence theorem, exact for a closed triangulated surface), its centroid the
  volume-weighted mean of the tetrahedra (x0, x1, x2, origin).
* ``exportSpheres``: one point per sphere with point data ``radius``; V = 4/3 pi r^3.

The geometric volume is kept as ``volume_geometry_m3``. When a file carries a per-body
``volume_m3`` field (the project's scenes write the registry volume), ``volume_m3`` is
that field and ``volume_field_rel_diff`` = geometry / field - 1 is the cross-check:
fragments clipped against their neighbours on insertion keep their registry volume and
mass while their YADE shape is smaller. A file that is not VTK, is truncated, or holds a
body with an open surface raises ``ValueError`` naming the file (and the body).

Note: ``VTKExporter`` writes coordinates with ``%g`` (6 significant digits), so volumes
from its files are exact only when the vertex coordinates are; ``fragments.csv`` (written
by the scenes with full precision) is preferred in a run directory.
"""
from __future__ import annotations

import io
import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pyvista as pv
from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter
from vtkmodules.vtkIOLegacy import vtkPolyDataReader, vtkUnstructuredGridReader
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader

from ..core.physics import d_eq_from_volume
from ..core.tables import check_header
from ..run.rundir import read_params

__all__ = ["Inconsistent", "read_fragments", "read_vtk_bodies", "read_vtk_mesh", "read_pvd", "read_fines", "fines_mass_kg",
           "density_from_params"]

ID_FIELDS = ("id", "body_id", "bodyId")
#: largest |d_eq - (6 V / pi)^(1/3)| / d_eq accepted where a table carries both: the scenes write
#: them with full precision (repr), VTK files written with %g carry 6 digits
D_EQ_TOL = 1e-5


class Inconsistent(ValueError):
    """What was read contradicts itself (d_eq against volume, mass against the initial mass): the
    run is refused, never analysed."""
_COMPUTED = ("volume_m3", "d_eq_m", "x_m", "y_m", "z_m", "shape", "radius_m", "source_file")
_XML_READERS = {".vtu": vtkXMLUnstructuredGridReader, ".vtp": vtkXMLPolyDataReader}
_LEGACY_READERS = {"POLYDATA": vtkPolyDataReader, "UNSTRUCTURED_GRID": vtkUnstructuredGridReader}


# --------------------------------------------------------------------------- one VTK file
def _vtk_reader(path: Path):
    """The VTK reader for ``path`` after a look at its first bytes (clear errors for non-VTK files)."""
    with open(path, "rb") as fh:
        head = fh.read(1024)
    suffix = path.suffix.lower()
    if head.lstrip().startswith(b"# vtk DataFile"):
        words = b" ".join(head.split(b"\n")[3:]).split()
        dataset = words[words.index(b"DATASET") + 1].decode("ascii", "replace") if b"DATASET" in words[:-1] else None
        if dataset not in _LEGACY_READERS:
            raise ValueError(f"{path}: legacy VTK dataset {dataset or '(none)'} holds no bodies "
                             f"(expected {' or '.join(_LEGACY_READERS)})")
        reader = _LEGACY_READERS[dataset]()
        for flag in ("Scalars", "Vectors", "Normals", "Tensors", "Fields", "ColorScalars", "TCoords"):
            getattr(reader, f"ReadAll{flag}On")()
        return reader
    if suffix == ".vtk":
        raise ValueError(f"{path}: not a legacy VTK file (first line must start with '# vtk DataFile')")
    if suffix in _XML_READERS:
        if b"<VTKFile" not in head:
            raise ValueError(f"{path}: not a VTK XML file (no <VTKFile> element at its start)")
        return _XML_READERS[suffix]()
    raise ValueError(f"{path}: not a VTK file (expected a legacy .vtk, .vtu or .vtp file)")


def _check_cells(mesh, path: Path) -> None:
    """Cells must refer to existing points (VTK's legacy reader does not check it)."""
    if not isinstance(mesh, pv.PolyData):
        conn = np.asarray(mesh.cell_connectivity)
    else:
        conn = np.concatenate([np.asarray(a.GetConnectivityArray()) if a.GetConnectivityArray() else np.zeros(0)
                               for a in (mesh.GetVerts(), mesh.GetLines(), mesh.GetPolys(), mesh.GetStrips())])
    if conn.size and (conn.min() < 0 or conn.max() >= mesh.n_points):
        raise ValueError(f"{path}: malformed VTK file: a cell refers to a point index outside 0..{mesh.n_points - 1}")


def read_vtk_mesh(path) -> pv.DataSet:
    """One VTK file as a pyvista dataset, read by VTK's own reader with every array.

    Legacy ``.vtk`` (ASCII or binary, POLYDATA or UNSTRUCTURED_GRID), ``.vtu`` and ``.vtp``. Raises
    ``ValueError`` naming the file if it is not VTK, or if VTK's reader reports an error
    or a warning (a truncated file: "truncated VTK file ... (VTK: <its message>)").
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path {str(path)!r} is not a file")
    reader = _vtk_reader(path)
    messages = []
    for event in ("ErrorEvent", "WarningEvent"):  # an observer also keeps VTK from printing to stderr
        obs = pv.Observer(event_type=event, log=False, store_history=True)
        obs.observe(reader)
        messages.append(obs)
    reader.SetFileName(str(path))
    reader.Update()
    alerts = [e.alert for m in messages for e in m.event_history]  # errors first, then warnings
    out = reader.GetOutput()
    if alerts or out is None or out.GetNumberOfPoints() == 0:
        detail = alerts[0] if alerts else "no points read"
        raise ValueError(f"{path}: truncated VTK file or malformed one (VTK: {detail})")
    mesh = pv.wrap(out)
    if isinstance(reader, tuple(_LEGACY_READERS.values())):
        # a data array cut short is dropped without a message: compare with the arrays the file announces
        declared = sum(getattr(reader, f"GetNumberOf{k}InFile")() for k in ("Scalars", "Vectors", "Tensors", "Normals",
                                                                            "TCoords"))
        if len(mesh.point_data.keys()) + len(mesh.cell_data.keys()) < declared:
            raise ValueError(f"{path}: truncated VTK file: it announces {declared} data arrays, "
                             f"{len(mesh.point_data.keys()) + len(mesh.cell_data.keys())} could be read")
    _check_cells(mesh, path)
    return mesh


# --------------------------------------------------------------------------- bodies
def _split_field(name: str, arr: np.ndarray) -> dict:
    if arr.ndim == 1:
        return {name: arr}
    if arr.shape[1] == 3:
        return {f"{name}_{c}": arr[:, k] for k, c in enumerate("xyz")}
    return {f"{name}_{k}": arr[:, k] for k in range(arr.shape[1])}


def _closed_surface_volume(points: np.ndarray, tris: np.ndarray, path: Path, body) -> tuple[float, np.ndarray]:
    """Volume (vtkMassProperties) and centroid of the closed triangulated surface ``tris``.

    Checks that the surface has no boundary or non-manifold edge and is in one piece,
    orients it outward (vtkPolyDataNormals: consistent, auto-oriented), then V = VTK's
    volume and the centroid = sum_t V_t (x0 + x1 + x2) / (4 V), V_t = x0 . (x1 x x2) / 6
    about a local origin (the tetrahedra of each triangle with that origin).
    """
    if len(tris) < 4:
        raise ValueError(f"{path}: body {body}: open surface ({len(tris)} triangles cannot close a volume)")
    used, local = np.unique(tris, return_inverse=True)
    origin = points[used[0]]
    surf = pv.PolyData.from_regular_faces(points[used] - origin, local.reshape(-1, 3))
    edges = surf.extract_feature_edges(boundary_edges=True, non_manifold_edges=True, feature_edges=False,
                                       manifold_edges=False)
    if edges.n_cells:
        a, b = edges.points[edges.lines[1:3]] + origin
        raise ValueError(f"{path}: body {body}: open surface: {edges.n_cells} edge(s) not shared by exactly two "
                         f"triangles, e.g. ({a[0]:g}, {a[1]:g}, {a[2]:g})-({b[0]:g}, {b[1]:g}, {b[2]:g})")
    n_pieces = len(np.unique(surf.connectivity().cell_data["RegionId"]))
    if n_pieces != 1:
        raise ValueError(f"{path}: body {body}: surface is made of {n_pieces} disconnected pieces")
    oriented = surf.compute_normals(cell_normals=True, point_normals=False, consistent_normals=True,
                                    auto_orient_normals=True, non_manifold_traversal=False)
    volume = float(oriented.volume)
    size = float(np.ptp(surf.points, axis=0).max())
    if not volume > 1e-12 * size ** 3:
        raise ValueError(f"{path}: body {body}: surface encloses zero volume")
    v = oriented.points[oriented.regular_faces]
    six_vol = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2]))
    centroid = (six_vol[:, None] * v.sum(axis=1)).sum(axis=0) / (4.0 * six_vol.sum()) + origin
    return volume, centroid


def _body_labels(surf: pv.PolyData, cdata: dict, path: Path) -> np.ndarray:
    """Body of each triangle: the cell id field, else connected components numbered in file order."""
    id_name = next((k for k in ID_FIELDS if k in cdata), None)
    if id_name is not None:
        ids = cdata[id_name]
        if not np.all(np.isfinite(ids)) or not np.all(ids == np.round(ids)):
            raise ValueError(f"{path}: cell field {id_name!r} holds non-integer body ids")
        return ids.astype(np.int64)
    comp = np.asarray(surf.connectivity().cell_data["RegionId"])
    _, first = np.unique(comp, return_index=True)
    remap = {lab: k for k, lab in enumerate(comp[np.sort(first)])}
    return np.array([remap[x] for x in comp], dtype=np.int64)


def _polyhedra_bodies(mesh: pv.DataSet, path: Path) -> pd.DataFrame:
    """Bodies of a surface mesh: triangles grouped by body, one volume and centroid each."""
    if isinstance(mesh, pv.PolyData):
        surf = mesh
    else:  # an unstructured grid: its surface cells (triangles stay triangles, cell data follow)
        flt = vtkDataSetSurfaceFilter()
        flt.SetInputData(mesh)
        flt.Update()
        surf = pv.wrap(flt.GetOutput())
    if surf.n_verts or surf.n_lines:
        raise ValueError(f"{path}: polygons mixed with vertex or line cells: not a file of polyhedra")
    if not surf.is_all_triangles:
        surf = surf.triangulate()  # fan triangulation; cell data follow their polygon
    bad = [k for k, v in surf.cell_data.items() if len(v) != surf.n_cells]
    if bad:
        raise ValueError(f"{path}: malformed VTK file: cell field {bad[0]!r} does not match the cells")
    tris = surf.regular_faces
    pts = np.asarray(surf.points, dtype=float)
    cdata = {k: np.asarray(v) for k, v in surf.cell_data.items()}
    labels = _body_labels(surf, cdata, path)
    rows = []
    for body in pd.unique(labels):
        sel = labels == body
        vol, cen = _closed_surface_volume(pts, tris[sel], path, int(body))
        row = {"id": int(body), "volume_m3": vol, "x_m": cen[0], "y_m": cen[1], "z_m": cen[2], "shape": "polyhedron"}
        for name, arr in cdata.items():
            if name in ID_FIELDS:
                continue
            for k, v in _split_field(name, arr[sel]).items():
                # a field named like a computed column (e.g. the scenes' volume_m3, d_eq_m, written
                # with %g) is kept beside it as <name>_field; the geometry's values come first
                row[f"{k}_field" if k in _COMPUTED else k] = float(v[0])
        rows.append(row)
    return pd.DataFrame(rows)


def _sphere_bodies(mesh: pv.DataSet, path: Path) -> pd.DataFrame:
    """Bodies of a point set with point data ``radius`` (``exportSpheres``)."""
    pdata = {k: np.asarray(v) for k, v in mesh.point_data.items()}
    if "radius" not in pdata:
        raise ValueError(f"{path}: a VTK file with neither polygons nor a 'radius' point field: no bodies to read")
    r = pdata["radius"].astype(float)
    if np.any(~np.isfinite(r)) or np.any(r <= 0):
        k = int(np.flatnonzero(~(np.isfinite(r) & (r > 0)))[0])
        raise ValueError(f"{path}: sphere {k} has radius {r[k]!r}")
    pts = np.asarray(mesh.points, dtype=float)
    id_name = next((k for k in ID_FIELDS if k in pdata), None)
    ids = pdata[id_name].astype(np.int64) if id_name else np.arange(len(r))
    df = pd.DataFrame({"id": ids, "volume_m3": 4.0 / 3.0 * math.pi * r ** 3, "radius_m": r,
                       "x_m": pts[:, 0], "y_m": pts[:, 1], "z_m": pts[:, 2]})
    for name, arr in pdata.items():
        if name in ID_FIELDS or name == "radius":
            continue
        for k, v in _split_field(name, arr).items():
            df[f"{k}_field" if k in _COMPUTED else k] = v
    df["shape"] = "sphere"
    return df


def read_vtk_bodies(path) -> pd.DataFrame:
    """Bodies (id, volume_m3, d_eq_m, centroid, per-body fields) of one VTK file."""
    path = Path(path)
    mesh = read_vtk_mesh(path)
    has_faces = (mesh.GetNumberOfPolys() + mesh.GetNumberOfStrips() if isinstance(mesh, pv.PolyData)
                 else mesh.n_cells) > 0
    df = _polyhedra_bodies(mesh, path) if has_faces else _sphere_bodies(mesh, path)
    # The geometry's volume is always kept (volume_geometry_m3). When the file carries the
    # body's own volume as a field (the scenes write the registry's volume_m3), that is the
    # body's volume: a fragment clipped against its neighbours on insertion keeps its mass
    # and registry volume while its YADE shape is smaller (up to 44 % for 2 mm fragments).
    df["volume_geometry_m3"] = df["volume_m3"]
    if "volume_m3_field" in df.columns:
        fv = df["volume_m3_field"].astype(float)
        ok = np.isfinite(fv) & (fv > 0)
        df["volume_m3"] = np.where(ok, fv, df["volume_geometry_m3"])
        df["volume_field_rel_diff"] = np.where(ok, df["volume_geometry_m3"] / fv.where(ok, 1.0) - 1.0, np.nan)
        df = df.drop(columns="volume_m3_field")
    df["d_eq_m"] = d_eq_from_volume(df["volume_m3"].to_numpy())
    df = df.drop(columns=[c for c in ("d_eq_m_field",) if c in df.columns])
    df["source_file"] = str(path)
    return df


# --------------------------------------------------------------------------- .pvd series
def read_pvd(path) -> pd.DataFrame:
    """The datasets of a ParaView ``.pvd`` collection (``pyvista.PVDReader``): columns
    ``time_s``, ``part``, ``file`` (absolute), sorted by time and part."""
    path = Path(path)
    try:
        datasets = pv.get_reader(path).datasets
    except (ET.ParseError, OSError, IndexError) as exc:
        raise ValueError(f"{path}: not a readable .pvd collection: {exc}") from None
    except KeyError as exc:
        raise ValueError(f"{path}: DataSet without a {exc} attribute") from None
    except ValueError as exc:
        raise ValueError(f"{path}: a DataSet timestep or part is not a number: {exc}") from None
    if not datasets:
        raise ValueError(f"{path}: .pvd collection lists no DataSet")
    parent = path.parent.resolve()  # once, not per dataset (a picture pair read it in 5 ms)
    return pd.DataFrame([dict(time_s=d.time, part=d.part, file=os.path.normpath(parent / d.path))
                         for d in datasets])


def _read_pvd_at(path: Path, time, density_kg_per_m3) -> pd.DataFrame:
    series = read_pvd(path)
    t = snapshot_time(series["time_s"].unique(), time, path)
    files = series.loc[series["time_s"] == t, "file"]
    frames = [read_vtk_bodies(f) for f in files]
    df = pd.concat(frames, ignore_index=True)
    df["time_s"] = t
    return df


def snapshot_time(times, time, source) -> float:
    """The latest of ``times`` (s) at or before ``time`` (the last one when ``time`` is None)."""
    times = np.sort(np.asarray(times, dtype=float))
    if time is None:
        return float(times[-1])
    time = float(time)
    if not np.isfinite(time):
        raise ValueError(f"time={time!r} is not finite")
    tol = 1e-9 * max(1.0, abs(times).max())
    earlier = times[times <= time + tol]
    if len(earlier) == 0:
        raise ValueError(f"time={time!r} s is before the first snapshot of {source} ({times[0]!r} s)")
    return float(earlier[-1])


# --------------------------------------------------------------------------- run directories
def _read_run_csv(p: Path) -> pd.DataFrame:
    """A table of a run directory; ValueError naming it when it is not a readable CSV or names a
    column twice (a doubled ``volume_m3`` would be read as one of the two in silence)."""
    try:
        text = p.read_bytes().decode("utf-8")
        check_header(text, str(p))
        return pd.read_csv(io.StringIO(text))
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: not a readable CSV: {exc}") from None


def density_from_params(params: dict) -> float | None:
    """Rock density (kg/m3) from ``params["material"]["density_kg_per_m3"]`` (or a top-level key)."""
    mat = params.get("material")
    if isinstance(mat, dict) and mat.get("density_kg_per_m3") is not None:
        return float(mat["density_kg_per_m3"])
    if params.get("density_kg_per_m3") is not None:
        return float(params["density_kg_per_m3"])
    return None


def read_fines(run_dir) -> pd.DataFrame:
    """Fines of a run by size class: columns ``class_upper_m``, ``mass_kg`` (summed over events),
    and ``class_lower_m`` when the file has it.

    Reads ``fines.csv`` (tolerant: any extra columns such as event, time_s, parent_id are
    summed over); an absent file means no fines (empty frame).
    """
    p = Path(run_dir) / "fines.csv"
    if not p.exists():
        return pd.DataFrame({"class_upper_m": pd.Series(dtype=float), "mass_kg": pd.Series(dtype=float)})
    df = _read_run_csv(p)
    missing = {"class_upper_m", "mass_kg"} - set(df.columns)
    if missing:
        raise ValueError(f"{p}: missing column(s) {sorted(missing)} (have {list(df.columns)})")
    keys = ["class_lower_m", "class_upper_m"] if "class_lower_m" in df.columns else ["class_upper_m"]
    df = df[keys + ["mass_kg"]].astype(float)
    if not (np.all(np.isfinite(df.to_numpy())) and (df[keys] > 0).all().all() and (df["mass_kg"] >= 0).all()):
        raise ValueError(f"{p}: class bounds must be finite and > 0, mass_kg finite and >= 0")
    return df.groupby(keys, as_index=False)["mass_kg"].sum()


def fines_mass_kg(run_dir, until_s=None) -> float:
    """Mass (kg) of the fines of ``fines.csv``, of the events up to ``until_s`` (s) when given
    and the file has ``time_s`` (0 without the file)."""
    p = Path(run_dir) / "fines.csv"
    if not p.exists():
        return 0.0
    df = _read_run_csv(p)
    if "mass_kg" not in df.columns:
        raise ValueError(f"{p}: missing column 'mass_kg' (have {list(df.columns)})")
    if until_s is not None and "time_s" in df.columns:
        df = df[df["time_s"] <= float(until_s) * (1 + 1e-12)]
    return float(df["mass_kg"].sum())


def _last_vtk_snapshot(vtk_dir: Path, density, time) -> pd.DataFrame:
    # the scenes write rocks.pvd (rock polyhedra), spheres.pvd (bed, ball, sphere rocks) and
    # run.pvd (both): a run's bodies are its rocks, the polyhedra and the spheres of
    # generation >= 0 (bed and ball have -1) at the last time of run.pvd (rocks.pvd ends
    # early when every rock became spheres); older runs: rocks.pvd; other directories:
    # every .pvd merged
    if (vtk_dir / "run.pvd").exists():
        df = _read_pvd_at(vtk_dir / "run.pvd", time, density)
        rock = df["shape"].eq("polyhedron") | df.get("generation", pd.Series(-1, index=df.index)).ge(0)
        return df[rock].reset_index(drop=True)
    if (vtk_dir / "rocks.pvd").exists():
        return _read_pvd_at(vtk_dir / "rocks.pvd", time, density)
    pvds = [p for p in sorted(vtk_dir.glob("*.pvd")) if p.name != "run.pvd"] or sorted(vtk_dir.glob("*.pvd"))
    if pvds:
        return pd.concat([_read_pvd_at(p, time, density) for p in pvds], ignore_index=True)
    files = sorted(f for f in vtk_dir.iterdir() if f.suffix.lower() in (".vtk", ".vtp", ".vtu"))
    if not files:
        raise ValueError(f"{vtk_dir}: no .pvd and no .vtk, .vtp or .vtu files")
    # group by the trailing snapshot number (names like base-polyhedra-00000012.vtk)
    num = [int(m.group(1)) if (m := re.search(r"(\d+)\.vt[kpu]$", f.name)) else -1 for f in files]
    last = max(num)
    return pd.concat([read_vtk_bodies(f) for f, n in zip(files, num) if n == last], ignore_index=True)


def _finish(df: pd.DataFrame, density, source) -> pd.DataFrame:
    if "volume_m3" not in df.columns:
        if "d_eq_m" in df.columns:
            df["volume_m3"] = math.pi / 6.0 * df["d_eq_m"].astype(float) ** 3
        elif "mass_kg" in df.columns and density:
            df["volume_m3"] = df["mass_kg"].astype(float) / density
        else:
            raise ValueError(f"{source}: no volume_m3, d_eq_m or mass_kg column to size the bodies")
    vol = df["volume_m3"].astype(float)
    if not (np.all(np.isfinite(vol)) and np.all(vol > 0)):
        k = int(np.flatnonzero(~(np.isfinite(vol) & (vol > 0)))[0])
        raise ValueError(f"{source}: body {df['id'].iloc[k] if 'id' in df else k} has volume_m3 {vol.iloc[k]!r}")
    if "d_eq_m" not in df.columns:
        df["d_eq_m"] = d_eq_from_volume(vol.to_numpy())
    else:
        _check_d_eq(df, vol.to_numpy(), source)
    if "mass_kg" not in df.columns:
        df["mass_kg"] = vol * density if density else np.nan
    elif density:
        df["mass_kg"] = df["mass_kg"].astype(float).fillna(vol * density)
    if "id" not in df.columns:
        df.insert(0, "id", np.arange(len(df)))
    front = ["id", "volume_m3", "mass_kg", "d_eq_m"]
    return df[front + [c for c in df.columns if c not in front]].reset_index(drop=True)


def _check_d_eq(df: pd.DataFrame, vol: np.ndarray, source) -> None:
    """Inconsistent naming the first row whose d_eq_m is not (6 V / pi)^(1/3) of its volume_m3."""
    d = pd.to_numeric(df["d_eq_m"], errors="coerce").to_numpy(float)
    want = d_eq_from_volume(vol)
    bad = ~(np.abs(d - want) <= D_EQ_TOL * want)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        body = df["id"].iloc[k] if "id" in df else k
        raise Inconsistent(f"{source}: row {k + 1} (body {body}): d_eq_m {float(d[k])!r} is not the equivalent "
                           f"diameter of its volume_m3 {float(vol[k])!r} ((6 V / pi)^(1/3) = {float(want[k])!r}; "
                           f"tolerance {D_EQ_TOL:g})")


def read_fragments(path, time=None, density_kg_per_m3=None) -> pd.DataFrame:
    """One row per body (id, volume_m3, mass_kg, d_eq_m, every other field found).

    ``path`` is a run directory (``fragments.csv`` preferred, else the last snapshot of
    ``vtk/``), a ``.pvd`` collection (the last snapshot, or the latest at or before
    ``time`` in seconds), or one VTK file. ``mass_kg`` uses ``density_kg_per_m3`` when
    given, else the run's ``params.json`` material density; NaN when unknown.
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"path {str(path)!r} does not exist")
    if density_kg_per_m3 is not None:
        density_kg_per_m3 = float(density_kg_per_m3)
        if not (math.isfinite(density_kg_per_m3) and density_kg_per_m3 > 0):
            raise ValueError(f"density_kg_per_m3={density_kg_per_m3!r} must be finite and > 0")
    if p.is_dir():
        density = density_kg_per_m3 or density_from_params(read_params(p))
        csv = p / "fragments.csv"
        if csv.exists() and time is None:
            return _finish(_read_run_csv(csv), density, csv)
        vtk_dir = p / "vtk" if (p / "vtk").is_dir() else p
        return _finish(_last_vtk_snapshot(vtk_dir, density, time), density, vtk_dir)
    if p.suffix.lower() == ".pvd":
        return _finish(_read_pvd_at(p, time, density_kg_per_m3), density_kg_per_m3, p)
    if time is not None:
        raise ValueError(f"time={time!r} applies to a .pvd series or a run directory, not to the single file {p}")
    return _finish(read_vtk_bodies(p), density_kg_per_m3, p)
