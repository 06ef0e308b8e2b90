"""The VTK series of a real run: every body of every file carries id, parent_id, generation,
mass_kg and d_eq_m (polyhedra as cell data, spheres as point data), and vtk/run.pvd lists
both series at the physical time. A tiny rockfall whose block breaks into sphere fragments,
so that one run has a polyhedron (the block), sphere rocks and bed spheres; and one with clump
fragments, written as their cells."""
import math
import shutil

import numpy as np
import pandas as pd
import pytest

from workflows.analysis.reading import read_fragments, read_pvd, read_vtk_bodies, read_vtk_mesh
from workflows.run.rundir import read_run_json
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

FIELDS = ("id", "parent_id", "generation", "mass_kg", "d_eq_m", "volume_m3")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_enabled=True, min_fragment_size_m=0.03,
                        fragment_representation="sphere", bed_size_ratio=4.0, bed_extent_factor=2.0,
                        bed_depth_factor=0.5, bed_base_depth_factor=0.0, max_time_s=0.02, vtk_frames=10,
                        end_criterion="max_time")
    res = run_scene(spec, tmp_path_factory.mktemp("series") / "run", timeout_s=300)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return res.run_dir


def test_every_file_carries_the_body_fields(run):
    files = sorted((run / "vtk").glob("scene-*.vtp"))
    assert any("polyhedra" in f.name for f in files) and any("spheres" in f.name for f in files)
    for f in files:
        mesh = read_vtk_mesh(f)
        data = mesh.cell_data if "polyhedra" in f.name else mesh.point_data
        missing = [k for k in FIELDS if k not in data]
        assert not missing, (f.name, missing)


def test_sphere_fragments_have_their_family_and_the_bed_has_none(run):
    frags = pd.read_csv(run / "fragments.csv")
    assert (frags["generation"] >= 1).all(), "the block did not break"
    last = read_pvd(run / "vtk" / "spheres.pvd")["file"].iloc[-1]
    s = read_vtk_bodies(last)
    rocks, bed = s[s["generation"] >= 0], s[s["generation"] < 0]
    assert len(bed) > 50 and (bed["parent_id"] == -1).all()
    np.testing.assert_allclose(bed["d_eq_m_field"] if "d_eq_m_field" in bed else bed["d_eq_m"], 2 * bed["radius_m"],
                               rtol=1e-5)
    np.testing.assert_allclose(bed["mass_kg"], 2710.0 * 4 / 3 * math.pi * bed["radius_m"] ** 3, rtol=1e-5)
    m = rocks.merge(frags, on="id", suffixes=("_vtk", "_csv"))
    assert len(m) == len(frags) == len(rocks)
    assert (m["parent_id_vtk"] == m["parent_id_csv"]).all() and (m["generation_vtk"] == m["generation_csv"]).all()
    np.testing.assert_allclose(m["mass_kg_vtk"], m["mass_kg_csv"], rtol=1e-5)  # %g in the file
    np.testing.assert_allclose(m["d_eq_m_vtk"], m["d_eq_m_csv"], rtol=1e-5)


def test_the_block_polyhedron_volume_agrees_with_its_field(run):
    first = read_pvd(run / "vtk" / "rocks.pvd")["file"].iloc[0]
    b = read_vtk_bodies(first)
    assert len(b) == 1 and b["generation"].iloc[0] == 0 and b["parent_id"].iloc[0] == -1
    assert abs(b["volume_field_rel_diff"].iloc[0]) < 1e-4  # %g coordinates and field
    assert b["mass_kg"].iloc[0] == pytest.approx(2710.0 * math.pi / 6 * 0.3 ** 3, rel=1e-5)


def test_run_pvd_lists_both_series_at_physical_time(run):
    both, rocks, spheres = (read_pvd(run / "vtk" / n) for n in ("run.pvd", "rocks.pvd", "spheres.pvd"))
    assert len(both) == len(rocks) + len(spheres)
    assert set(both.loc[both["file"].str.contains("polyhedra"), "part"]) == {0}
    assert set(both.loc[both["file"].str.contains("spheres"), "part"]) == {1}
    times = np.sort(both["time_s"].unique())
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    assert times[-1] == pytest.approx(read_run_json(run)["sim_time_s"], rel=1e-9)  # the last frame is the end
    # the run directory without fragments.csv: the last snapshot's rocks (sphere fragments here)
    vtk_rocks = read_fragments(run / "vtk" / "run.pvd")
    assert (vtk_rocks["time_s"] == times[-1]).all()
    no_csv = run.parent / "no_csv"
    shutil.copytree(run, no_csv)
    (no_csv / "fragments.csv").unlink()
    df = read_fragments(no_csv)
    assert sorted(df["id"]) == sorted(pd.read_csv(run / "fragments.csv")["id"])


@pytest.fixture(scope="module")
def clump_run(tmp_path_factory):
    """The same tiny rockfall with clump fragments (the rockfall's default representation)."""
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_enabled=True, min_fragment_size_m=0.03,
                        fragment_representation="clump", size_law="vogel_peukert", bed_size_ratio=4.0,
                        bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, max_time_s=0.02, vtk_frames=4,
                        end_criterion="max_time")
    res = run_scene(spec, tmp_path_factory.mktemp("clumps") / "run", timeout_s=300)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return res.run_dir


def test_clump_fragments_are_written_as_their_cells(clump_run):
    """A clump fragment is drawn as its clipped Laguerre cell (a closed, outward surface) with its
    registry fields; its contact spheres are not in the series: the last snapshot's rocks are
    exactly the bodies of fragments.csv, with their volumes."""
    frags = pd.read_csv(clump_run / "fragments.csv")
    assert len(frags) >= 5 and (frags["generation"] >= 1).all(), "the block did not break into clumps"
    df = read_fragments(clump_run / "vtk" / "run.pvd")       # the last snapshot: rocks and bed
    assert (df.loc[df["shape"] == "sphere", "generation"] < 0).all()    # no contact sphere, only the bed
    df = df[df["generation"] >= 0]
    assert (df["shape"] == "polyhedron").all() and sorted(df["id"]) == sorted(frags["id"])
    m = df.merge(frags, on="id", suffixes=("_vtk", "_csv"))
    np.testing.assert_allclose(m["volume_m3_vtk"], m["volume_m3_csv"], rtol=1e-5)
    # the cell's own geometry: its volume is the fragment's (clipped cells keep their registry volume)
    geo = m["volume_geometry_m3"] / m["volume_m3_csv"]
    # a piece keeps at least crush_fraction (0.5) of its cell at each replacement that clipped it: its
    # parent's cell was already clipped once for a piece of generation 2 (a refinement, refining.py)
    floor = 0.5 ** m["generation_csv"].clip(lower=1)
    assert (geo > floor).all() and (geo < 1.0 + 1e-6).all(), geo.describe()
    # cells away from the contacts are not clipped (measured: 3e-6 below, all alike); breaking while pressed
    # into the bed (the default event rule), the block's cells next to its many bed contacts are clipped:
    # measured 7 of 17 unclipped
    unclipped = np.abs(geo - 1) < 1e-5
    assert unclipped.mean() > 0.25 and (geo[~unclipped] < 1.0 - 1e-3).all()
