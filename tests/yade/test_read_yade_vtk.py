"""read_fragments on VTK files written by YADE's own yade.export.VTKExporter (real `yade -x -n`).

Polyhedra of known volume (cube, box, regular tetrahedron) built with
polyhedra_utils.polyhedra(mat, v=...), plus spheres, exported with and without an `id`
field. VTKExporter writes coordinates with %g (6 significant digits); these bodies are
placed so that every exported coordinate is exact, so the volumes must be exact (1e-9).
An irregular body is also exported: its volume can only match YADE's to the %g rounding.
"""
import json
import math
import textwrap

import numpy as np
import pytest

from workflows.analysis.reading import read_fragments
from workflows.run.launcher import launch, log_tail, yade_command, yade_env


SCRIPT = textwrap.dedent("""
    import json
    from yade import polyhedra_utils, export
    mat = PolyhedraMat(density=2700, young=1e9)
    O.materials.append(mat)
    cube = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    box = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.25, 0.25) for z in (-1, 1)]
    tet = [(0.5, 0.5, 0.5), (0.5, -0.5, -0.5), (-0.5, 0.5, -0.5), (-0.5, -0.5, 0.5)]
    rock = [(0.31, 0.02, 0.11), (-0.27, 0.13, 0.05), (0.03, 0.29, -0.17), (0.07, -0.33, 0.02),
            (-0.05, -0.04, 0.36), (0.12, 0.08, -0.31), (-0.21, -0.19, -0.14), (0.18, 0.21, 0.2)]
    info = []
    for k, v in enumerate([cube, box, tet, rock]):
        b = polyhedra_utils.polyhedra(mat, v=v)
        if k < 3:
            b.state.pos = (3 * k, 1, 2)
        i = O.bodies.append(b)
        info.append(dict(id=i, kind="polyhedron", volume_yade=b.shape.GetVolume(), mass=b.state.mass))
    for r, c in ((0.25, (0, 0, 5)), (0.125, (1, 0, 5))):
        i = O.bodies.append(sphere(c, r))
        info.append(dict(id=i, kind="sphere", radius=r))
    export.VTKExporter("withid").exportPolyhedra(what=dict(id="b.id", mass="b.state.mass"))
    export.VTKExporter("withid").exportSpheres(what=dict(id="b.id"))
    export.VTKExporter("bare").exportPolyhedra()
    export.VTKExporter("bare").exportSpheres()
    json.dump(info, open("bodies.json", "w"))
""")

EXACT = {0: 1.0, 1: 1.0, 2: 1.0 / 3.0}  # cube 1 m, box 1 x 0.5 x 2 m, tetrahedron 8/3 (0.5)^3


@pytest.fixture(scope="module")
def yade_vtk(tmp_path_factory):
    d = tmp_path_factory.mktemp("yade_vtk")
    (d / "scene.py").write_text(SCRIPT)
    res = launch(yade_command("scene.py"), d, d / "log.txt", env=yade_env(1), timeout_s=180)
    assert res.exit_code == 0, log_tail(d / "log.txt")
    assert (d / "bodies.json").exists(), log_tail(d / "log.txt")
    return d, json.loads((d / "bodies.json").read_text())


def test_polyhedra_with_id_field(yade_vtk):
    d, info = yade_vtk
    df = read_fragments(d / "withid-polyhedra-00000000.vtk").set_index("id")
    yade_vol = {b["id"]: b["volume_yade"] for b in info if b["kind"] == "polyhedron"}
    assert sorted(df.index) == sorted(yade_vol)
    for i, v in EXACT.items():
        assert df.loc[i, "volume_m3"] == pytest.approx(v, rel=1e-9)
        assert df.loc[i, "volume_m3"] == pytest.approx(yade_vol[i], rel=1e-9)
        assert df.loc[i, "d_eq_m"] == pytest.approx((6 * v / math.pi) ** (1 / 3), rel=1e-9)
    # the irregular body: exact up to the %g rounding of its exported coordinates
    assert df.loc[3, "volume_m3"] == pytest.approx(yade_vol[3], rel=1e-4)
    # per-body cell field (one value per triangle in the file) comes back once per body
    np.testing.assert_allclose(df.loc[[0, 1, 2], "mass"], 2700 * np.array([1.0, 1.0, 1 / 3]), rtol=1e-5)
    np.testing.assert_allclose(df.loc[[0, 1, 2], ["x_m", "y_m", "z_m"]].to_numpy(float),
                               [[0, 1, 2], [3, 1, 2], [6, 1, 2]], atol=1e-12)


def test_polyhedra_without_fields(yade_vtk):
    d, _ = yade_vtk
    df = read_fragments(d / "bare-polyhedra-00000000.vtk", density_kg_per_m3=2700.0)
    assert list(df["id"]) == [0, 1, 2, 3]  # by connectivity, in file order = YADE ids here
    for i, v in EXACT.items():
        assert df.loc[i, "volume_m3"] == pytest.approx(v, rel=1e-9)
        assert df.loc[i, "mass_kg"] == pytest.approx(2700 * v, rel=1e-9)


@pytest.mark.parametrize("stem, ids", [("withid", [4, 5]), ("bare", [0, 1])])
def test_spheres(yade_vtk, stem, ids):
    d, _ = yade_vtk
    df = read_fragments(d / f"{stem}-spheres-00000000.vtk")
    assert list(df["id"]) == ids
    np.testing.assert_allclose(df["volume_m3"], 4 / 3 * math.pi * np.array([0.25, 0.125]) ** 3, rtol=1e-9)
    np.testing.assert_allclose(df["d_eq_m"], [0.5, 0.25], rtol=1e-9)


def test_bad_yade_files(yade_vtk, tmp_path):
    d, _ = yade_vtk
    src = (d / "withid-polyhedra-00000000.vtk").read_text()
    # not VTK: the scene script itself
    with pytest.raises(ValueError, match="scene.py: not a VTK file"):
        read_fragments(d / "scene.py")
    # truncated in the middle of the triangles
    t = tmp_path / "truncated.vtk"
    t.write_text(src[: src.index("POLYGONS") + 200])
    with pytest.raises(ValueError, match="truncated.vtk: truncated VTK file"):
        read_fragments(t)
    # open surface: drop the first triangle of body 1 (the box), fixing the counts
    lines = src.split("\n")
    k = next(i for i, ln in enumerate(lines) if ln.startswith("POLYGONS"))
    n = int(lines[k].split()[1])
    ids = lines[lines.index("LOOKUP_TABLE default") + 1:][:n]
    j = ids.index("1")
    del lines[k + 1 + j]
    lines[k] = f"POLYGONS {n - 1} {4 * (n - 1)}"
    c = lines.index(f"CELL_DATA {n}")
    lines[c] = f"CELL_DATA {n - 1}"
    # remove the matching value of every cell field (id and mass)
    for start in [i for i, ln in enumerate(lines) if ln == "LOOKUP_TABLE default"][::-1]:
        del lines[start + 1 + j]
    o = tmp_path / "open.vtk"
    o.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"open.vtk: body 1: open surface"):
        read_fragments(o)
