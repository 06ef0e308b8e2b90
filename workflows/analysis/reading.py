"""Read the rock bodies of a run: ``fragments.csv``, a ``.pvd`` series, or one VTK file.

:func:`read_fragments` returns one row per body with at least ``id``, ``volume_m3``,
``mass_kg`` (NaN where the density is unknown) and ``d_eq_m`` = (6 V / pi)^(1/3), the
equivalent-sphere diameter used for every size in this project, plus every other field
found (per-body fields of VTK files, all columns of ``fragments.csv``).

VTK files written by YADE's ``yade.export.VTKExporter`` are legacy ASCII ``POLYDATA``:

* ``exportPolyhedra``: the surface of each polyhedron as triangles, cell data one value
  per triangle. Triangles are grouped into bodies by the cell field ``id`` (or ``body_id``)
  when present, otherwise by connected components of the mesh (YADE writes each body's
  vertices separately, so bodies never share a point). A body's volume comes from its
  closed triangulated surface by the divergence theorem, V = |sum_t x0 . (x1 x x2)| / 6,
  after checking that every edge of that body is shared by exactly two of its triangles
  and orienting the triangles consistently.
* ``exportSpheres``: one point per sphere with point data ``radius``; V = 4/3 pi r^3.

The geometric volume is kept as ``volume_geometry_m3``. When a file carries a per-body
``volume_m3`` field (the project's scenes write the registry volume), ``volume_m3`` is
that field: fragments clipped against their neighbours on insertion keep their registry
volume and mass while their YADE shape is smaller.

meshio 5.3 does not read legacy ``POLYDATA`` (and exits the interpreter on some failures),
so legacy ASCII files are parsed here; other mesh formats (``.vtu``, binary legacy
unstructured grids) are handed to meshio. A file that is not VTK, is truncated, or holds a
body with an open surface raises ``ValueError`` naming the file (and the body).

Note: ``VTKExporter`` writes coordinates with ``%g`` (6 significant digits), so volumes
from its files are exact only when the vertex coordinates are; ``fragments.csv`` (written
by the scenes with full precision) is preferred in a run directory.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from ..core.physics import d_eq_from_volume
from ..run.rundir import read_params

__all__ = ["read_fragments", "read_vtk_bodies", "parse_legacy_vtk", "read_pvd", "read_fines",
           "density_from_params"]

ID_FIELDS = ("id", "body_id", "bodyId")
_COMPUTED = ("volume_m3", "d_eq_m", "x_m", "y_m", "z_m", "shape", "radius_m", "source_file")


# --------------------------------------------------------------------------- legacy VTK
class _Tokens:
    """Whitespace tokens of the body of a legacy ASCII VTK file, with clear truncation errors."""

    def __init__(self, text: str, path: Path):
        self.tok = text.split()
        self.i = 0
        self.path = path

    def more(self) -> bool:
        return self.i < len(self.tok)

    def peek(self) -> str | None:
        return self.tok[self.i] if self.i < len(self.tok) else None

    def next(self, what: str) -> str:
        if self.i >= len(self.tok):
            raise ValueError(f"{self.path}: truncated VTK file (end of file while reading {what})")
        t = self.tok[self.i]
        self.i += 1
        return t

    def int(self, what: str) -> int:
        t = self.next(what)
        try:
            return int(t)
        except ValueError:
            raise ValueError(f"{self.path}: malformed VTK file: expected an integer for {what}, got {t!r}") from None

    def floats(self, n: int, what: str) -> np.ndarray:
        if self.i + n > len(self.tok):
            raise ValueError(f"{self.path}: truncated VTK file: {what} needs {n} numbers, "
                             f"only {len(self.tok) - self.i} left")
        chunk = self.tok[self.i:self.i + n]
        self.i += n
        try:
            return np.array(chunk, dtype=float)
        except ValueError:
            bad = next(t for t in chunk if not _is_float(t))
            raise ValueError(f"{self.path}: malformed or truncated VTK file: non-numeric {bad!r} in {what}") from None

    def ints(self, n: int, what: str) -> np.ndarray:
        vals = self.floats(n, what)
        if not np.all(vals == np.round(vals)):
            raise ValueError(f"{self.path}: malformed VTK file: non-integer index in {what}")
        return vals.astype(np.int64)


def _is_float(t: str) -> bool:
    try:
        float(t)
        return True
    except ValueError:
        return False


_SECTION = {"POINTS", "VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS", "POINT_DATA", "CELL_DATA",
            "SCALARS", "VECTORS", "NORMALS", "TENSORS", "FIELD", "LOOKUP_TABLE", "TEXTURE_COORDINATES",
            "COLOR_SCALARS", "METADATA"}


def parse_legacy_vtk(path) -> dict:
    """Parse a legacy ASCII VTK ``POLYDATA`` file (what ``yade.export.VTKExporter`` writes).

    Returns ``dict(title, dataset, points (N,3), polygons (list of int arrays), vertices,
    point_data {name: array}, cell_data {name: array})``; vector fields are (n,3) arrays,
    tensors (n,9). Raises ``ValueError`` naming the file if it is not VTK, not ASCII
    POLYDATA, truncated or malformed.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file: {exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = None
    if text is None or not text.lstrip().startswith("# vtk DataFile"):
        raise ValueError(f"{path}: not a legacy VTK file (first line must start with '# vtk DataFile')")
    lines = text.split("\n", 3)
    if len(lines) < 4:
        raise ValueError(f"{path}: truncated VTK file (header incomplete)")
    title, fmt = lines[1].strip(), lines[2].strip().upper()
    if fmt != "ASCII":
        raise ValueError(f"{path}: only ASCII legacy VTK is parsed here (format {fmt!r})")
    tk = _Tokens(lines[3], path)
    if tk.next("DATASET").upper() != "DATASET":
        raise ValueError(f"{path}: malformed VTK file: expected DATASET after the header")
    dataset = tk.next("dataset type").upper()
    if dataset != "POLYDATA":
        raise ValueError(f"{path}: dataset {dataset} is not POLYDATA")
    out = dict(title=title, dataset=dataset, points=np.zeros((0, 3)), polygons=[], vertices=[],
               lines=[], point_data={}, cell_data={})
    n_points = None
    n_cells = 0
    attach = None  # "point" or "cell"
    n_attach = 0
    while tk.more():
        key = tk.next("section keyword").upper()
        if key == "POINTS":
            n_points = tk.int("POINTS count")
            tk.next("POINTS data type")
            out["points"] = tk.floats(3 * n_points, "POINTS").reshape(n_points, 3)
        elif key in ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS"):
            n = tk.int(f"{key} count")
            size = tk.int(f"{key} size")
            flat = tk.ints(size, key)
            cells, j = [], 0
            for _ in range(n):
                if j >= size:
                    raise ValueError(f"{path}: malformed VTK file: {key} size {size} too small for {n} cells")
                k = int(flat[j])
                if j + 1 + k > size:
                    raise ValueError(f"{path}: malformed VTK file: {key} cell overruns the declared size")
                cells.append(flat[j + 1:j + 1 + k])
                j += 1 + k
            if key == "TRIANGLE_STRIPS":
                tris = []
                for s in cells:
                    for q in range(len(s) - 2):
                        t = s[q:q + 3]
                        tris.append(t if q % 2 == 0 else t[[1, 0, 2]])
                cells = tris
                key = "POLYGONS"
            out[key.lower()].extend(cells)
            n_cells += n
            if n_points is not None and any(len(c) and (c.max() >= n_points or c.min() < 0) for c in cells):
                raise ValueError(f"{path}: malformed VTK file: {key} refers to a point index outside 0..{n_points - 1}")
        elif key in ("POINT_DATA", "CELL_DATA"):
            attach = "point" if key == "POINT_DATA" else "cell"
            n_attach = tk.int(f"{key} count")
        elif key in ("SCALARS", "VECTORS", "NORMALS", "TENSORS", "COLOR_SCALARS", "TEXTURE_COORDINATES"):
            if attach is None:
                raise ValueError(f"{path}: malformed VTK file: {key} before POINT_DATA/CELL_DATA")
            name = tk.next(f"{key} name")
            if key == "SCALARS":
                tk.next("SCALARS data type")
                ncomp = 1
                if tk.peek() is not None and tk.peek().isdigit():
                    ncomp = tk.int("SCALARS components")
                if tk.peek() is not None and tk.peek().upper() == "LOOKUP_TABLE":
                    tk.next("LOOKUP_TABLE")
                    tk.next("lookup table name")
            elif key == "COLOR_SCALARS":
                ncomp = tk.int("COLOR_SCALARS components")
            elif key == "TEXTURE_COORDINATES":
                ncomp = tk.int("TEXTURE_COORDINATES dimension")
                tk.next("data type")
            else:
                tk.next(f"{key} data type")
                ncomp = 9 if key == "TENSORS" else 3
            vals = tk.floats(ncomp * n_attach, f"{key} {name}")
            out[f"{attach}_data"][name] = vals if ncomp == 1 else vals.reshape(n_attach, ncomp)
        elif key == "FIELD":
            if attach is None:
                raise ValueError(f"{path}: malformed VTK file: FIELD before POINT_DATA/CELL_DATA")
            tk.next("FIELD name")
            n_arrays = tk.int("FIELD array count")
            for _ in range(n_arrays):
                name = tk.next("FIELD array name")
                ncomp = tk.int(f"{name} components")
                ntup = tk.int(f"{name} tuples")
                tk.next(f"{name} data type")
                vals = tk.floats(ncomp * ntup, f"FIELD array {name}")
                out[f"{attach}_data"][name] = vals if ncomp == 1 else vals.reshape(ntup, ncomp)
        elif key == "LOOKUP_TABLE":  # a colour table: name, size, 4*size floats
            tk.next("LOOKUP_TABLE name")
            n = tk.int("LOOKUP_TABLE size")
            tk.floats(4 * n, "LOOKUP_TABLE")
        elif key == "METADATA":  # skip to the blank-line-terminated block: rare, skip its tokens
            while tk.more() and tk.peek().upper() not in _SECTION:
                tk.next("METADATA")
        else:
            raise ValueError(f"{path}: malformed VTK file: unknown section {key!r}")
    if n_points is None:
        raise ValueError(f"{path}: truncated or malformed VTK file (no POINTS section)")
    for attach, n_expected in (("point", n_points), ("cell", n_cells)):
        for name, arr in out[f"{attach}_data"].items():
            if len(arr) != n_expected:
                raise ValueError(f"{path}: malformed VTK file: {attach} field {name!r} has {len(arr)} "
                                 f"values for {n_expected} {attach}s")
    return out


# --------------------------------------------------------------------------- bodies
def _split_field(name: str, arr: np.ndarray) -> dict:
    if arr.ndim == 1:
        return {name: arr}
    if arr.shape[1] == 3:
        return {f"{name}_{c}": arr[:, k] for k, c in enumerate("xyz")}
    return {f"{name}_{k}": arr[:, k] for k in range(arr.shape[1])}


def _closed_surface_volume(points: np.ndarray, tris: np.ndarray, path: Path, body) -> tuple[float, np.ndarray]:
    """Volume and centroid of the closed triangulated surface ``tris`` (divergence theorem).

    Checks closedness (every undirected edge in exactly two triangles) and orients the
    triangles consistently (breadth-first over shared edges) before summing.
    """
    if len(tris) < 4:
        raise ValueError(f"{path}: body {body}: open surface ({len(tris)} triangles cannot close a volume)")
    # undirected edges
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    tri_of_edge = np.tile(np.arange(len(tris)), 3)
    ekey = np.sort(e, axis=1)
    uniq, inv, counts = np.unique(ekey, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    if np.any(counts != 2):
        bad = uniq[counts != 2][0]
        raise ValueError(f"{path}: body {body}: open surface: edge between points {bad[0]} and {bad[1]} "
                         f"is shared by {counts[counts != 2][0]} triangle(s), not 2")
    # pairs of triangles sharing an edge, and whether their orientations agree
    order = np.argsort(inv, kind="stable")
    t_a, t_b = tri_of_edge[order[0::2]], tri_of_edge[order[1::2]]
    same_dir = np.all(e[order[0::2]] == e[order[1::2]], axis=1)  # same directed edge -> opposite orientation
    n = len(tris)
    graph = coo_matrix((np.ones(len(t_a)), (t_a, t_b)), shape=(n, n))
    ncomp, _ = connected_components(graph, directed=False)
    if ncomp != 1:
        raise ValueError(f"{path}: body {body}: surface is made of {ncomp} disconnected pieces")
    flip = np.zeros(n, dtype=bool)
    if np.any(same_dir):
        # need to propagate orientation: BFS order with predecessors
        nbr_flip = {}
        for a, b, s in zip(t_a, t_b, same_dir):
            nbr_flip[(a, b)] = s
            nbr_flip[(b, a)] = s
        bfs, pred = breadth_first_order(graph, 0, directed=False, return_predecessors=True)
        for t in bfs[1:]:
            p = pred[t]
            flip[t] = flip[p] ^ nbr_flip[(p, t)]
        for a, b, s in zip(t_a, t_b, same_dir):
            if (flip[a] ^ flip[b]) != s:
                raise ValueError(f"{path}: body {body}: non-orientable surface")
    v = points[tris]
    v = np.where(flip[:, None, None], v[:, [0, 2, 1]], v)
    # translate to a local origin to limit round-off
    origin = points[tris[0, 0]]
    v = v - origin
    cross = np.cross(v[:, 1], v[:, 2])
    six_vol = np.einsum("ij,ij->i", v[:, 0], cross)
    vol6 = math.fsum(six_vol)
    if vol6 == 0.0:
        raise ValueError(f"{path}: body {body}: surface encloses zero volume")
    centroid = (six_vol[:, None] * (v[:, 0] + v[:, 1] + v[:, 2])).sum(axis=0) / (4.0 * vol6) + origin
    return abs(vol6) / 6.0, centroid


def _polydata_bodies(mesh: dict, path: Path) -> pd.DataFrame:
    pts = mesh["points"]
    polys = mesh["polygons"]
    ncell_before = len(mesh["vertices"]) + len(mesh["lines"])
    if polys:
        # fan-triangulate polygons, remembering the cell each triangle came from
        tris, cell_of = [], []
        for c, p in enumerate(polys):
            if len(p) < 3:
                raise ValueError(f"{path}: polygon {c} has {len(p)} points")
            for k in range(1, len(p) - 1):
                tris.append((p[0], p[k], p[k + 1]))
                cell_of.append(c)
        tris = np.asarray(tris, dtype=np.int64)
        cell_of = np.asarray(cell_of)
        cdata = {k: np.asarray(v)[ncell_before:][cell_of] if len(v) == ncell_before + len(polys)
                 else np.asarray(v)[cell_of] for k, v in mesh["cell_data"].items()}
        id_name = next((k for k in ID_FIELDS if k in cdata), None)
        if id_name is not None:
            ids = cdata[id_name]
            if not np.all(np.isfinite(ids)) or not np.all(ids == np.round(ids)):
                raise ValueError(f"{path}: cell field {id_name!r} holds non-integer body ids")
            labels = ids.astype(np.int64)
        else:  # bodies = connected components of the mesh (bodies share no points)
            n = len(pts)
            a = np.concatenate([tris[:, 0], tris[:, 1]])
            b = np.concatenate([tris[:, 1], tris[:, 2]])
            g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
            _, comp = connected_components(g, directed=False)
            labels = comp[tris[:, 0]]
            # number components in order of first appearance
            _, first = np.unique(labels, return_index=True)
            remap = {lab: k for k, lab in enumerate(labels[np.sort(first)])}
            labels = np.array([remap[x] for x in labels])
        rows = []
        for body in pd.unique(labels):
            sel = labels == body
            vol, cen = _closed_surface_volume(pts, tris[sel], path, int(body))
            row = {"id": int(body), "volume_m3": vol, "x_m": cen[0], "y_m": cen[1], "z_m": cen[2],
                   "shape": "polyhedron"}
            for name, arr in cdata.items():
                if name in ID_FIELDS:
                    continue
                for k, v in _split_field(name, arr[sel]).items():
                    # a field named like a computed column (e.g. the scenes' volume_m3, d_eq_m, written
                    # with %g) is kept beside it as <name>_field; the geometry's values come first
                    row[f"{k}_field" if k in _COMPUTED else k] = float(v[0])
            rows.append(row)
        return pd.DataFrame(rows)
    # spheres: one point per body, radius in point data
    pdata = mesh["point_data"]
    if "radius" not in pdata:
        raise ValueError(f"{path}: POLYDATA with neither polygons nor a 'radius' point field: no bodies to read")
    r = np.asarray(pdata["radius"], dtype=float)
    if np.any(~np.isfinite(r)) or np.any(r <= 0):
        k = int(np.flatnonzero(~(np.isfinite(r) & (r > 0)))[0])
        raise ValueError(f"{path}: sphere {k} has radius {r[k]!r}")
    id_name = next((k for k in ID_FIELDS if k in pdata), None)
    ids = np.asarray(pdata[id_name]).astype(np.int64) if id_name else np.arange(len(r))
    df = pd.DataFrame({"id": ids, "volume_m3": 4.0 / 3.0 * math.pi * r ** 3, "radius_m": r,
                       "x_m": pts[:, 0], "y_m": pts[:, 1], "z_m": pts[:, 2]})
    for name, arr in pdata.items():
        if name in ID_FIELDS or name == "radius":
            continue
        for k, v in _split_field(name, np.asarray(arr)).items():
            df[f"{k}_field" if k in _COMPUTED else k] = v
    df["shape"] = "sphere"
    return df


def _meshio_bodies(path: Path) -> pd.DataFrame:
    """Other formats through meshio: polyhedra as triangle cells grouped by a cell ``id`` field."""
    import meshio
    try:
        m = meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio 5.3 calls sys.exit on some read errors
        raise ValueError(f"{path}: cannot read as a mesh file: {exc}") from None
    tri_blocks = [(i, c) for i, c in enumerate(m.cells) if c.type == "triangle"]
    mesh = dict(points=np.asarray(m.points, float), polygons=[], vertices=[], lines=[],
                point_data={k: np.asarray(v) for k, v in m.point_data.items()}, cell_data={})
    for i, c in tri_blocks:
        mesh["polygons"].extend(np.asarray(c.data))
    for k, blocks in m.cell_data.items():
        mesh["cell_data"][k] = np.concatenate([np.asarray(blocks[i]) for i, _ in tri_blocks]) if tri_blocks else np.zeros(0)
    return _polydata_bodies(mesh, path)


def read_vtk_bodies(path) -> pd.DataFrame:
    """Bodies (id, volume_m3, d_eq_m, centroid, per-body fields) of one VTK file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path {str(path)!r} is not a file")
    head = path.read_bytes()[:1024]
    if head.lstrip().startswith(b"# vtk DataFile"):
        lines = head.split(b"\n")
        dataset = next((ln.split()[1].upper() for ln in lines[3:] if ln.strip().upper().startswith(b"DATASET")
                        and len(ln.split()) > 1), b"POLYDATA")
        if len(lines) > 2 and lines[2].strip().upper() == b"ASCII" and dataset == b"POLYDATA":
            df = _polydata_bodies(parse_legacy_vtk(path), path)
        else:  # binary legacy files and other datasets (e.g. UNSTRUCTURED_GRID): meshio
            df = _meshio_bodies(path)
    elif path.suffix.lower() in (".vtu", ".vtp", ".vtk"):
        if path.suffix.lower() == ".vtk":
            raise ValueError(f"{path}: not a legacy VTK file (first line must start with '# vtk DataFile')")
        df = _meshio_bodies(path)
    else:
        raise ValueError(f"{path}: not a VTK file (expected a legacy .vtk, .vtu or .vtp file)")
    # The geometry's volume is always kept (volume_geometry_m3). When the file carries the
    # body's own volume as a field (the scenes write the registry's volume_m3), that is the
    # body's volume: a fragment clipped against its neighbours on insertion keeps its mass
    # and registry volume while its YADE shape is smaller (up to 44 % for 2 mm fragments).
    df["volume_geometry_m3"] = df["volume_m3"]
    if "volume_m3_field" in df.columns:
        fv = df["volume_m3_field"].astype(float)
        ok = np.isfinite(fv) & (fv > 0)
        df["volume_m3"] = np.where(ok, fv, df["volume_geometry_m3"])
        df = df.drop(columns="volume_m3_field")
    df["d_eq_m"] = d_eq_from_volume(df["volume_m3"].to_numpy())
    df = df.drop(columns=[c for c in ("d_eq_m_field",) if c in df.columns])
    df["source_file"] = str(path)
    return df


# --------------------------------------------------------------------------- .pvd series
def read_pvd(path) -> pd.DataFrame:
    """The datasets of a ParaView ``.pvd`` collection: columns ``time_s``, ``part``, ``file`` (absolute)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ValueError(f"{path}: not a readable .pvd collection: {exc}") from None
    rows = []
    for ds in root.iter("DataSet"):
        f = ds.get("file")
        if f is None:
            raise ValueError(f"{path}: DataSet without a 'file' attribute")
        try:
            t = float(ds.get("timestep", "nan"))
        except ValueError:
            raise ValueError(f"{path}: DataSet timestep {ds.get('timestep')!r} is not a number") from None
        rows.append(dict(time_s=t, part=ds.get("part", "0"), file=str((path.parent / f).resolve())))
    if not rows:
        raise ValueError(f"{path}: .pvd collection lists no DataSet")
    return pd.DataFrame(rows)


def _read_pvd_at(path: Path, time, density_kg_per_m3) -> pd.DataFrame:
    series = read_pvd(path)
    times = np.sort(series["time_s"].unique())
    if time is None:
        t = times[-1]
    else:
        time = float(time)
        if not np.isfinite(time):
            raise ValueError(f"time={time!r} is not finite")
        tol = 1e-9 * max(1.0, abs(times).max())
        earlier = times[times <= time + tol]
        if len(earlier) == 0:
            raise ValueError(f"time={time!r} s is before the first snapshot of {path} ({times[0]!r} s)")
        t = earlier[-1]
    files = series.loc[series["time_s"] == t, "file"]
    frames = [read_vtk_bodies(f) for f in files]
    df = pd.concat(frames, ignore_index=True)
    df["time_s"] = t
    return df


# --------------------------------------------------------------------------- run directories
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
    df = pd.read_csv(p)
    missing = {"class_upper_m", "mass_kg"} - set(df.columns)
    if missing:
        raise ValueError(f"{p}: missing column(s) {sorted(missing)} (have {list(df.columns)})")
    keys = ["class_lower_m", "class_upper_m"] if "class_lower_m" in df.columns else ["class_upper_m"]
    df = df[keys + ["mass_kg"]].astype(float)
    if not (np.all(np.isfinite(df.to_numpy())) and (df[keys] > 0).all().all() and (df["mass_kg"] >= 0).all()):
        raise ValueError(f"{p}: class bounds must be finite and > 0, mass_kg finite and >= 0")
    return df.groupby(keys, as_index=False)["mass_kg"].sum()


def _last_vtk_snapshot(vtk_dir: Path, density, time) -> pd.DataFrame:
    # the scenes write rocks.pvd (rock polyhedra) and spheres.pvd (bed, ball, sphere rocks):
    # a run's bodies are its rocks; other directories: every .pvd merged
    pvds = [vtk_dir / "rocks.pvd"] if (vtk_dir / "rocks.pvd").exists() else sorted(vtk_dir.glob("*.pvd"))
    if pvds:
        return pd.concat([_read_pvd_at(p, time, density) for p in pvds], ignore_index=True)
    files = sorted(vtk_dir.glob("*.vtk"))
    if not files:
        raise ValueError(f"{vtk_dir}: no .pvd and no .vtk files")
    # group by the trailing snapshot number (VTKExporter names: base-polyhedra-00000012.vtk)
    num = [int(m.group(1)) if (m := re.search(r"(\d+)\.vtk$", f.name)) else -1 for f in files]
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
    if "mass_kg" not in df.columns:
        df["mass_kg"] = vol * density if density else np.nan
    elif density:
        df["mass_kg"] = df["mass_kg"].astype(float).fillna(vol * density)
    if "id" not in df.columns:
        df.insert(0, "id", np.arange(len(df)))
    front = ["id", "volume_m3", "mass_kg", "d_eq_m"]
    return df[front + [c for c in df.columns if c not in front]].reset_index(drop=True)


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
            try:
                df = pd.read_csv(csv)
            except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
                raise ValueError(f"{csv}: not a readable CSV: {exc}") from None
            return _finish(df, density, csv)
        vtk_dir = p / "vtk" if (p / "vtk").is_dir() else p
        return _finish(_last_vtk_snapshot(vtk_dir, density, time), density, vtk_dir)
    if p.suffix.lower() == ".pvd":
        return _finish(_read_pvd_at(p, time, density_kg_per_m3), density_kg_per_m3, p)
    if time is not None:
        raise ValueError(f"time={time!r} applies to a .pvd series or a run directory, not to the single file {p}")
    return _finish(read_vtk_bodies(p), density_kg_per_m3, p)
