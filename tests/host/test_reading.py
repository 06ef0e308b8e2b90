"""read_fragments on run directories, .pvd series and VTK files built here (YADE's own files: tests/yade)."""
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import ConvexHull

from workflows.analysis.reading import read_fragments
from workflows.analysis.reading import parse_legacy_vtk, read_fines


def _box(lx, ly, lz, c=(0, 0, 0)):
    v = np.array([(x, y, z) for x in (-lx / 2, lx / 2) for y in (-ly / 2, ly / 2) for z in (-lz / 2, lz / 2)]) + c
    return v, _hull_tris(v)


def _hull_tris(v):
    """Outward-oriented triangles of the convex hull of v."""
    h = ConvexHull(v)
    tris = []
    for s, eq in zip(h.simplices, h.equations):
        a, b, c = v[s]
        if np.dot(np.cross(b - a, c - a), eq[:3]) < 0:
            s = s[[0, 2, 1]]
        tris.append(s)
    return np.array(tris)


def write_polyhedra_vtk(path, bodies, fields=True, extra=None):
    """A file in the layout of yade.export.VTKExporter.exportPolyhedra: (vertices, triangles, id) per body."""
    pts, polys, ids = [], [], []
    off = 0
    for v, t, bid in bodies:
        pts += [tuple(p) for p in v]
        polys += [tuple(off + np.asarray(x)) for x in t]
        ids += [bid] * len(t)
        off += len(v)
    out = ["# vtk DataFile Version 3.0.", "comment", "ASCII", "", "DATASET POLYDATA", f"POINTS {len(pts)} double"]
    out += ["%.17g %.17g %.17g" % p for p in pts]
    out += ["", f"POLYGONS {len(polys)} {4 * len(polys)}"] + ["3 %d %d %d" % p for p in polys]
    if fields:
        out += ["", f"CELL_DATA {len(polys)}", "SCALARS id double 1", "LOOKUP_TABLE default"] + [f"{i}" for i in ids]
        for name, per_body in (extra or {}).items():
            out += ["", f"SCALARS {name} double 1", "LOOKUP_TABLE default"]
            for (v, t, bid) in bodies:
                out += [f"{per_body[bid]}"] * len(t)
    path.write_text("\n".join(out) + "\n")
    return path


def write_spheres_vtk(path, centres, radii, ids=None):
    out = ["# vtk DataFile Version 3.0.", "comment", "ASCII", "", "DATASET POLYDATA", f"POINTS {len(radii)} double"]
    out += ["%g %g %g" % tuple(c) for c in centres]
    out += ["", f"POINT_DATA {len(radii)}", "SCALARS radius double 1", "LOOKUP_TABLE default"] + [f"{r}" for r in radii]
    if ids is not None:
        out += ["", "SCALARS id double 1", "LOOKUP_TABLE default"] + [f"{i}" for i in ids]
    path.write_text("\n".join(out) + "\n")
    return path


def _bodies():
    rng = np.random.default_rng(0)
    cube, ct = _box(1.0, 1.0, 1.0, c=(5, 0, 0))
    box, bt = _box(0.5, 0.25, 2.0, c=(0, 3, 1))
    pts = rng.normal(size=(30, 3))
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    rock, rt = pts * 0.3 + (0, 0, 4), _hull_tris(pts * 0.3 + (0, 0, 4))
    return [(cube, ct, 7), (box, bt, 9), (rock, rt, 12)], [1.0, 0.25, ConvexHull(rock).volume]


def test_polyhedra_volumes_ids_and_fields(tmp_path):
    bodies, vols = _bodies()
    f = write_polyhedra_vtk(tmp_path / "p.vtk", bodies, extra={"generation": {7: 0, 9: 1, 12: 2}})
    df = read_fragments(f, density_kg_per_m3=2000.0)
    assert list(df["id"]) == [7, 9, 12]
    np.testing.assert_allclose(df["volume_m3"], vols, rtol=1e-12)
    np.testing.assert_allclose(df["d_eq_m"], np.cbrt(6 * np.array(vols) / math.pi), rtol=1e-12)
    np.testing.assert_allclose(df["mass_kg"], 2000.0 * np.array(vols), rtol=1e-12)
    assert list(df["generation"]) == [0, 1, 2]
    np.testing.assert_allclose(df.loc[0, ["x_m", "y_m", "z_m"]].astype(float), [5, 0, 0], atol=1e-12)


def test_polyhedra_without_fields_grouped_by_connectivity(tmp_path):
    bodies, vols = _bodies()
    df = read_fragments(write_polyhedra_vtk(tmp_path / "p.vtk", bodies, fields=False))
    assert list(df["id"]) == [0, 1, 2]
    np.testing.assert_allclose(df["volume_m3"], vols, rtol=1e-12)
    assert df["mass_kg"].isna().all()  # no density known


def test_inconsistently_oriented_triangles_are_reoriented(tmp_path):
    v, t = _box(1.0, 2.0, 3.0)
    t = t.copy()
    t[::3] = t[::3][:, [0, 2, 1]]  # flip every third triangle
    df = read_fragments(write_polyhedra_vtk(tmp_path / "p.vtk", [(v, t, 1)]))
    assert df["volume_m3"].iloc[0] == pytest.approx(6.0, rel=1e-12)


def test_open_surface_names_file_and_body(tmp_path):
    bodies, _ = _bodies()
    v, t, bid = bodies[1]
    bodies[1] = (v, t[:-1], bid)  # drop one triangle of body 9
    f = write_polyhedra_vtk(tmp_path / "open.vtk", bodies)
    with pytest.raises(ValueError, match=r"open\.vtk: body 9: open surface"):
        read_fragments(f)


def test_spheres(tmp_path):
    f = write_spheres_vtk(tmp_path / "s.vtk", [(0, 0, 0), (1, 2, 3)], [0.25, 0.125], ids=[4, 5])
    df = read_fragments(f)
    assert list(df["id"]) == [4, 5]
    np.testing.assert_allclose(df["volume_m3"], 4 / 3 * math.pi * np.array([0.25, 0.125]) ** 3, rtol=1e-12)
    np.testing.assert_allclose(df["d_eq_m"], [0.5, 0.25], rtol=1e-12)


def test_not_vtk_and_truncated(tmp_path):
    bad = tmp_path / "notes.vtk"
    bad.write_text("hello\nworld\n")
    with pytest.raises(ValueError, match="notes.vtk: not a legacy VTK file"):
        read_fragments(bad)
    txt = tmp_path / "a.txt"
    txt.write_text("x")
    with pytest.raises(ValueError, match="a.txt: not a VTK file"):
        read_fragments(txt)
    bodies, _ = _bodies()
    good = write_polyhedra_vtk(tmp_path / "g.vtk", bodies).read_text()
    for cut in (0.3, 0.6, 0.97):
        t = tmp_path / f"trunc{int(cut * 100)}.vtk"
        t.write_text(good[: int(len(good) * cut)].rsplit("\n", 1)[0] + "\n")
        with pytest.raises(ValueError, match=f"trunc{int(cut * 100)}.vtk: .*truncated|trunc{int(cut * 100)}.vtk: .*has"):
            read_fragments(t)
    with pytest.raises(ValueError, match="does not exist"):
        read_fragments(tmp_path / "missing.vtk")


def test_binary_garbage_is_not_vtk(tmp_path):
    f = tmp_path / "x.vtk"
    f.write_bytes(bytes(range(256)))
    with pytest.raises(ValueError, match="not a legacy VTK file"):
        read_fragments(f)


def _pvd(path, entries):
    ds = "\n".join(f'    <DataSet timestep="{t}" part="{p}" file="{f}"/>' for t, p, f in entries)
    path.write_text(f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n{ds}\n'
                    "  </Collection>\n</VTKFile>\n")
    return path


def test_pvd_series_last_and_chosen_time(tmp_path):
    vtk = tmp_path / "vtk"
    vtk.mkdir()
    v, t = _box(1, 1, 1)
    write_polyhedra_vtk(vtk / "rock-polyhedra-00000000.vtk", [(v, t, 0)])
    halves = [(_box(0.5, 1, 1, c=(-0.25, 0, 0))[0], t, 1), (_box(0.5, 1, 1, c=(0.25, 0, 0))[0], t, 2)]
    write_polyhedra_vtk(vtk / "rock-polyhedra-00000001.vtk", halves)
    write_spheres_vtk(vtk / "rock-spheres-00000001.vtk", [(0, 0, 3)], [0.1], ids=[3])
    pvd = _pvd(vtk / "rock.pvd", [(0.0, 0, "rock-polyhedra-00000000.vtk"), (0.5, 0, "rock-polyhedra-00000001.vtk"),
                                  (0.5, 1, "rock-spheres-00000001.vtk")])
    last = read_fragments(pvd)
    assert sorted(last["id"]) == [1, 2, 3] and (last["time_s"] == 0.5).all()
    first = read_fragments(pvd, time=0.2)
    assert list(first["id"]) == [0] and first["volume_m3"].iloc[0] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="before the first snapshot"):
        read_fragments(pvd, time=-1.0)
    # a run directory without fragments.csv falls back to the last VTK snapshot
    (tmp_path / "params.json").write_text(json.dumps({"material": {"density_kg_per_m3": 2500.0}}))
    df = read_fragments(tmp_path)
    assert sorted(df["id"]) == [1, 2, 3]
    np.testing.assert_allclose(df.sort_values("id")["mass_kg"].iloc[:2], [1250.0, 1250.0])


def test_run_directory_prefers_fragments_csv(tmp_path):
    (tmp_path / "params.json").write_text(json.dumps({"material": {"density_kg_per_m3": 2710.0}}))
    pd.DataFrame(dict(id=[1, 2], parent_id=[0, 0], generation=[1, 1], volume_m3=[0.2, 0.3], mass_kg=[542.0, 813.0],
                      d_eq_m=np.cbrt(6 * np.array([0.2, 0.3]) / math.pi), x_m=[0, 1], y_m=[0, 0], z_m=[0, 0],
                      vx_m_per_s=[0, 0], vy_m_per_s=[0, 0], vz_m_per_s=[1, 2])).to_csv(tmp_path / "fragments.csv",
                                                                                      index=False)
    df = read_fragments(tmp_path)
    assert list(df.columns[:4]) == ["id", "volume_m3", "mass_kg", "d_eq_m"]
    assert list(df["vz_m_per_s"]) == [1, 2] and list(df["generation"]) == [1, 1]


def test_fines_are_summed_by_class(tmp_path):
    pd.DataFrame(dict(event=[0, 0, 1], time_s=[0.1, 0.1, 0.2], parent_id=[1, 1, 2], class_upper_m=[0.01, 0.02, 0.01],
                      mass_kg=[1.0, 2.0, 0.5])).to_csv(tmp_path / "fines.csv", index=False)
    f = read_fines(tmp_path)
    assert list(f["class_upper_m"]) == [0.01, 0.02] and list(f["mass_kg"]) == [1.5, 2.0]
    (tmp_path / "fines.csv").write_text("event,mass\n0,1\n")
    with pytest.raises(ValueError, match="class_upper_m"):
        read_fines(tmp_path)


def test_parser_reads_field_and_vectors(tmp_path):
    f = tmp_path / "v.vtk"
    f.write_text("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 2 float\n0 0 0 1 1 1\n"
                 "POINT_DATA 2\nSCALARS radius float\nLOOKUP_TABLE default\n0.1 0.2\nVECTORS vel float\n1 2 3 4 5 6\n"
                 "FIELD FieldData 1\nmass 1 2 double\n5 6\n")
    m = parse_legacy_vtk(f)
    assert m["point_data"]["vel"].shape == (2, 3) and list(m["point_data"]["mass"]) == [5, 6]
    df = read_fragments(f)
    assert list(df["vel_z"]) == [3, 6] and list(df["mass_kg"].isna()) == [True, True]


@pytest.mark.parametrize("name, binary", [("ug.vtk", False), ("ug.vtk", True), ("ug.vtu", True)])
def test_other_formats_through_meshio(tmp_path, name, binary):
    import meshio
    v, t = _box(1.0, 2.0, 3.0)
    f = tmp_path / name
    meshio.Mesh(v, [("triangle", t)], cell_data={"id": [np.full(len(t), 5.0)]}).write(f, binary=binary)
    df = read_fragments(f)
    assert list(df["id"]) == [5] and df["volume_m3"].iloc[0] == pytest.approx(6.0, rel=1e-12)


def test_volume_field_is_the_body_volume_geometry_kept(tmp_path):
    """The scenes write the registry volume as a field; a clipped fragment's shape is smaller."""
    bodies, vols = _bodies()
    f = write_polyhedra_vtk(tmp_path / "p.vtk", bodies, extra={"volume_m3": {7: 1.25, 9: 0.25, 12: 0.2}})
    df = read_fragments(f)
    np.testing.assert_allclose(df["volume_m3"], [1.25, 0.25, 0.2])
    np.testing.assert_allclose(df["volume_geometry_m3"], vols, rtol=1e-12)
    np.testing.assert_allclose(df["d_eq_m"], np.cbrt(6 * np.array([1.25, 0.25, 0.2]) / math.pi))
    assert "volume_m3_field" not in df.columns
