"""VTK XML PolyData files (``.vtp``), written with the standard library and numpy (no VTK needed).

Why not ``yade.export.VTKExporter``: its legacy ``.vtk`` files cannot be opened through a
``.pvd`` collection in ParaView (ParaView 5.11's PVD reader: "Could not determine the
data type for the first dataset"), and it writes coordinates with ``%g`` (6 digits).
Here every array is binary (little-endian, base64, a UInt64 byte count in front: VTK's
"inline binary" format), so coordinates and fields keep full double precision.

:func:`polydata_bytes` returns the file's content; points are (n, 3), ``polys`` a list of
index lists (one per polygon), ``verts=True`` gives each point a vertex cell (spheres:
ParaView then shows them without a glyph filter); ``point_data``/``cell_data`` map a name
to n values or (n, 3) vectors; integer arrays are written as Int64.
Pure stdlib + numpy: importable and testable on either interpreter.
"""
from __future__ import annotations

import base64

import numpy as np

_TYPES = {np.dtype("<f8"): "Float64", np.dtype("<i8"): "Int64"}


def _array(values, name: str | None = None) -> str:
    a = np.asarray(values)
    a = a.astype("<i8") if np.issubdtype(a.dtype, np.integer) or a.dtype == bool else a.astype("<f8")
    ncomp = 1 if a.ndim == 1 else a.shape[1]
    raw = np.ascontiguousarray(a).tobytes()
    data = base64.b64encode(np.array([len(raw)], dtype="<u8").tobytes() + raw).decode("ascii")
    nm = f' Name="{name}"' if name else ""
    return (f'<DataArray type="{_TYPES[a.dtype]}"{nm} NumberOfComponents="{ncomp}" format="binary">'
            f"{data}</DataArray>")


def _cells(tag: str, cells) -> str:
    conn = np.concatenate([np.asarray(c, dtype="<i8") for c in cells]) if cells else np.zeros(0, "<i8")
    offsets = np.cumsum([len(c) for c in cells], dtype="<i8") if cells else np.zeros(0, "<i8")
    return f"<{tag}>{_array(conn, 'connectivity')}{_array(offsets, 'offsets')}</{tag}>"


def polydata_bytes(points, polys=None, verts: bool = False, point_data=None, cell_data=None) -> bytes:
    """The bytes of a ``.vtp`` file holding ``points`` and their polygons or vertices with data."""
    pts = np.asarray(points, dtype="<f8").reshape(-1, 3)
    n = len(pts)
    polys = list(polys or [])
    vert_cells = [[i] for i in range(n)] if verts else []
    n_cells = len(polys) + len(vert_cells)
    for kind, data, count in (("point", point_data, n), ("cell", cell_data, n_cells)):
        for name, v in (data or {}).items():
            if len(v) != count:
                raise ValueError(f"{kind} field {name!r} has {len(v)} values for {count} {kind}s")
    parts = ['<?xml version="1.0"?>',
             '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
             "<PolyData>",
             f'<Piece NumberOfPoints="{n}" NumberOfVerts="{len(vert_cells)}" NumberOfLines="0" '
             f'NumberOfStrips="0" NumberOfPolys="{len(polys)}">',
             f"<Points>{_array(pts)}</Points>"]
    if vert_cells:
        parts.append(_cells("Verts", vert_cells))
    if polys:
        parts.append(_cells("Polys", polys))
    for tag, data in (("PointData", point_data), ("CellData", cell_data)):
        if data:
            parts.append(f"<{tag}>" + "".join(_array(v, k) for k, v in data.items()) + f"</{tag}>")
    parts += ["</Piece>", "</PolyData>", "</VTKFile>", ""]
    return "\n".join(parts).encode("ascii")
