"""``rockfrag export`` of a real tiny rockfall that breaks, in every format, read back with meshio
and pyvista: one exported fragment per row of fragments.csv with its id, mass and generation;
every surface closed and oriented outward; each encloses its body's volume in the last VTK frame
(the triangles of a polyhedron or clump cell, 4/3 pi r^3 of a sphere) to 1e-6 relative.

Two runs: clump fragments (the rockfall's default, written as their cells) and
"polyhedron_above" with spheres below (one YADE polyhedron and sphere fragments)."""
import math

import meshio
import numpy as np
import pandas as pd
import pytest
import pyvista as pv

from workflows.analysis.reading import read_pvd, read_vtk_bodies
from workflows.cli import export as export_cli
from workflows.cli import main
from workflows.present import fragment_meshes
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

REPRESENTATIONS = {"clump": {"fragment_representation": "clump"},
                   "polyhedron+sphere": {"fragment_representation": "polyhedron_above",
                                         "small_fragment_representation": "sphere"}}
VOLUME_RTOL = 1e-6


@pytest.fixture(scope="module", params=list(REPRESENTATIONS))
def run(request, tmp_path_factory):
    """The tiny rockfall of tests/yade/test_vtk_series.py (limestone 0.3 m from 20 m onto a D/4 bed),
    ended by the time guard so that the frame is written while the fragments fly."""
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_enabled=True, min_fragment_size_m=0.03,
                        size_law="vogel_peukert", bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0,
                        max_time_s=0.02, vtk_frames=4, end_criterion="max_time", **REPRESENTATIONS[request.param])
    res = run_scene(spec, tmp_path_factory.mktemp("export") / "run", timeout_s=300)
    assert res.status in ("completed", "cut"), (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    frags = pd.read_csv(res.run_dir / "fragments.csv")
    assert len(frags) >= 5 and (frags["generation"] >= 1).all(), "the block did not break"
    return request.param, res.run_dir


@pytest.fixture(scope="module")
def exported(run, tmp_path_factory):
    """Every format exported through the command line: vtu at its default path, the others at --out."""
    kind, run_dir = run
    out = tmp_path_factory.mktemp("exported")
    paths = {"vtu": run_dir / "export" / "fragments.vtu", "ply": out / "fragments.ply",
             "stl": out / "stl", "obj": out / "obj"}
    for fmt, path in paths.items():
        argv = ["export", str(run_dir), "--format", fmt] + ([] if fmt == "vtu" else ["--out", str(path)])
        assert main(argv) == 0, fmt
    return kind, run_dir, paths


def _frame_volumes(run_dir) -> pd.DataFrame:
    """id -> the geometric volume of each rock body in the last frame of vtk/run.pvd."""
    series = read_pvd(run_dir / "vtk" / "run.pvd")
    last = series[series["time_s"] == series["time_s"].max()]
    bodies = pd.concat([read_vtk_bodies(f) for f in last["file"]], ignore_index=True)
    return bodies[bodies["generation"] >= 0].set_index("id")["volume_geometry_m3"]


def _bodies(mesh: meshio.Mesh, ids=None) -> dict:
    """id -> pv.PolyData of a meshio mesh of triangles (grouped by ``ids`` per triangle, else one body)."""
    assert [c.type for c in mesh.cells] == ["triangle"]
    tris = mesh.cells[0].data
    pts = np.asarray(mesh.points, dtype=float)
    if ids is None:
        return {None: pv.PolyData.from_regular_faces(pts, tris)}
    return {int(i): pv.PolyData.from_regular_faces(pts, tris[ids == i]) for i in np.unique(ids)}


def _read_back(fmt: str, path) -> tuple[pd.DataFrame, dict]:
    """(id, mass_kg, generation, volume_m3 per fragment; id -> surface) as meshio reads the export."""
    if fmt in fragment_meshes.ONE_FILE:
        mesh = meshio.read(path)
        cd = {k: np.asarray(v[0]) for k, v in mesh.cell_data.items()}
        assert set(cd) >= set(fragment_meshes.FIELDS), (fmt, list(cd))
        table = pd.DataFrame(cd)[list(fragment_meshes.FIELDS)].drop_duplicates()
        assert table["id"].is_unique, "one fragment's faces disagree on its values"
        return table.reset_index(drop=True), _bodies(mesh, cd["id"])
    index = pd.read_csv(path / fragment_meshes.INDEX_NAME)
    assert list(index.columns) == list(fragment_meshes.FIELDS) + ["file"]
    assert sorted(p.name for p in path.iterdir()) == sorted(list(index["file"]) + [fragment_meshes.INDEX_NAME])
    surfaces = {int(i): _bodies(meshio.read(path / f))[None] for i, f in zip(index["id"], index["file"])}
    return index.drop(columns="file"), surfaces


def _signed_volume(surf: pv.PolyData) -> float:
    v = np.asarray(surf.points)[surf.regular_faces]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)


@pytest.mark.slow   # the two runs: about 20 and 35 s
@pytest.mark.filterwarnings("ignore:overflow encountered in scalar multiply:RuntimeWarning")  # meshio's STL sniffing
@pytest.mark.parametrize("fmt", ["vtu", "ply", "stl", "obj"])
def test_every_fragment_is_exported_closed_with_its_volume_and_values(exported, fmt):
    kind, run_dir, paths = exported
    frags = pd.read_csv(run_dir / "fragments.csv").set_index("id").sort_index()
    table, surfaces = _read_back(fmt, paths[fmt])
    table = table.set_index("id").sort_index()
    assert len(table) == len(surfaces) == len(frags), (kind, fmt)
    assert list(table.index) == list(frags.index) and sorted(surfaces) == list(frags.index)
    assert (table["generation"] == frags["generation"]).all()
    np.testing.assert_allclose(table["mass_kg"], frags["mass_kg"], rtol=1e-12)
    np.testing.assert_allclose(table["volume_m3"], frags["volume_m3"], rtol=1e-12)
    frame = _frame_volumes(run_dir)
    for body, surf in surfaces.items():
        edges = surf.extract_feature_edges(boundary_edges=True, non_manifold_edges=True, feature_edges=False,
                                           manifold_edges=False)
        assert edges.n_cells == 0, (kind, fmt, body, "open surface")
        assert _signed_volume(surf) > 0, (kind, fmt, body, "faces point inward")
        assert surf.volume == pytest.approx(frame[body], rel=VOLUME_RTOL), (kind, fmt, body)


@pytest.mark.slow
def test_pyvista_reads_every_format(exported):
    """VTK's readers open what CAD and GIS tools get: the vtu with its per-face arrays, the others'
    triangles (VTK's PLY reader keeps no face properties; meshio's does, above)."""
    kind, run_dir, paths = exported
    n_frags = len(pd.read_csv(run_dir / "fragments.csv"))
    vtu = pv.read(paths["vtu"])
    for k in fragment_meshes.FIELDS:
        assert k in vtu.cell_data, k
    assert len(np.unique(vtu.cell_data["id"])) == n_frags
    assert pv.read(paths["ply"]).n_cells == vtu.n_cells
    index = pd.read_csv(paths["stl"] / fragment_meshes.INDEX_NAME)
    for fmt in ("stl", "obj"):
        n = sum(pv.read(paths[fmt] / f.replace(".stl", f".{fmt}")).n_cells for f in index["file"])
        assert n == vtu.n_cells, fmt


def test_the_cli_offers_the_formats_the_writer_has():
    assert export_cli.FORMATS == fragment_meshes.FORMATS
