"""Pictures and animations of a small real run (YADE, breakage into polyhedra), rendered off-screen.

The PNGs must exist, have the size the layout gives, and not be blank (pixel variance of
the 3D image); final differs from initial and colouring by size from colouring by
generation; the animation has one frame per VTK step; a frame at a chosen time is the
step at or before it; a contact sheet of the run is written; bad options are refused; a run
written as the older series (legacy .vtk without mass_kg) renders with the same masses.
"""
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import pyvista as pv
from PIL import Image

from workflows.analysis.analyze import analyze_run
from workflows.analysis.reading import read_pvd
from workflows.present.contact_sheet import CELL_H, CELL_W, COL_HEAD_H, LABEL_H, TITLE_H, contact_sheets
from workflows.present.render_scene import load_snapshot, series_times
from workflows.present.run_animation import render_animation
from workflows.present.run_figures import SWEEP_PICTURE_COLORS, SWEEP_PICTURE_WIDTH_PX, RunFigureWriter
from workflows.present.run_pictures import KEY_BAND_PX, TITLE_BAND_PX, render_frame, render_run_pictures
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

WIDTH = 640


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, breakage_enabled=True, min_fragment_size_m=0.06,
                        bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, max_time_s=0.02, vtk_frames=16,
                        end_criterion="max_time")
    res = run_scene(spec, tmp_path_factory.mktemp("render") / "run", timeout_s=300)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return res.run_dir


def _scene_pixels(path, width=WIDTH):
    img = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    height = round(width * 3 / 4)
    assert img.shape == (TITLE_BAND_PX + height + KEY_BAND_PX, width, 3), img.shape
    return img[TITLE_BAND_PX:TITLE_BAND_PX + height]


def test_final_and_initial_pictures(run):
    out = render_run_pictures(run, width_px=WIDTH)
    assert set(out) == {"initial", "final"}
    assert out["final"] == run / "figures" / "final.png" and out["initial"] == run / "figures" / "initial.png"
    final, initial = _scene_pixels(out["final"]), _scene_pixels(out["initial"])
    for px in (final, initial):
        assert px.std() > 20.0                    # not blank: a white picture has 0
        assert (px.sum(axis=2) < 600).mean() > 0.05  # a few percent of the pixels are not background
    assert np.abs(final - initial).mean() > 1.0   # the block broke and the bed moved
    by_size = _scene_pixels(render_run_pictures(run, width_px=WIDTH, color_by="size")["final"])
    assert np.abs(by_size - final).mean() > 0.1


def test_sweep_pictures_are_smaller_palette_pngs_of_the_same_scene(run, tmp_path):
    """The sweep's hook draws 640 px in a 256-colour palette; the scene is the one drawn in full colour."""
    copy = tmp_path / "run"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("figures"))
    writer = RunFigureWriter()
    try:
        got = writer.render(copy)
    finally:
        writer.close()
    assert sorted(Path(p).name for p in got["figures"]) == ["final.png", "initial.png"]
    with Image.open(copy / "figures" / "final.png") as im:
        assert im.mode == "P" and im.size[0] == SWEEP_PICTURE_WIDTH_PX
        assert len(im.getcolors(maxcolors=SWEEP_PICTURE_COLORS)) <= SWEEP_PICTURE_COLORS
    palette = _scene_pixels(copy / "figures" / "final.png", SWEEP_PICTURE_WIDTH_PX)
    full = _scene_pixels(render_run_pictures(copy, width_px=SWEEP_PICTURE_WIDTH_PX)["final"], SWEEP_PICTURE_WIDTH_PX)
    assert palette.std() > 20.0
    assert np.abs(palette - full).mean() < 3.0   # the palette changes shades, not what is drawn


def test_animation_has_one_frame_per_vtk_step(run, tmp_path):
    steps = series_times(run)
    assert len(steps) == read_pvd(run / "vtk" / "run.pvd")["time_s"].nunique() >= 3
    gif = render_animation(run, tmp_path / "impact.gif", progress=False, width_px=320)
    with Image.open(gif) as im:
        assert im.n_frames == len(steps)
        assert im.size == (320, TITLE_BAND_PX + 240 + KEY_BAND_PX)
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"), dtype=float)
    assert first.std() > 20.0 and np.abs(first - last).mean() > 1.0
    with pytest.raises(ValueError, match=r"impact\.avi.*must end in \.gif or \.mp4"):
        render_animation(run, tmp_path / "impact.avi", progress=False)


def test_frame_at_a_chosen_time(run, tmp_path):
    steps = series_times(run)
    k = len(steps) // 2
    assert 0 < k < len(steps) - 1
    mid = 0.5 * (steps[k] + steps[k + 1])        # between two steps: the earlier one is drawn
    a = _scene_pixels(render_frame(run, tmp_path / "mid.png", time=mid, width_px=WIDTH))
    b = _scene_pixels(render_frame(run, tmp_path / "step_k.png", time=steps[k], width_px=WIDTH))
    np.testing.assert_array_equal(a, b)
    last = _scene_pixels(render_frame(run, tmp_path / "last.png", width_px=WIDTH))
    assert np.abs(a - last).mean() > 0.5
    with pytest.raises(ValueError, match="before the first snapshot"):
        render_frame(run, tmp_path / "x.png", time=-1.0)
    with pytest.raises(ValueError, match="color_by must be one of 'generation', 'size', got 'colour'"):
        render_frame(run, tmp_path / "x.png", color_by="colour")


def test_contact_sheet_of_a_one_point_grid(run, tmp_path):
    row = analyze_run(run)[0]
    row["run_dir"] = str(run)
    paths = contact_sheets(pd.DataFrame([row]), tmp_path)
    assert paths == [tmp_path / "contact_sheet_limestone.png"]
    with Image.open(paths[0]) as im:
        assert im.size[1] >= TITLE_H + COL_HEAD_H + CELL_H + LABEL_H and im.size[0] >= CELL_W
        px = np.asarray(im.convert("RGB"), dtype=float)
    cell = px[TITLE_H + COL_HEAD_H:TITLE_H + COL_HEAD_H + CELL_H]
    assert cell.std() > 20.0


#: the per-body fields of the series written before they carried mass_kg (legacy .vtk, rocks.pvd + spheres.pvd)
OLD_FIELDS = {"polyhedra": ("id", "parent_id", "generation", "volume_m3", "d_eq_m", "speed_m_per_s"),
              "spheres": ("radius", "id", "velocity")}


def _as_older_series(run, old):
    """A copy of ``run`` whose vtk/ is what the scenes wrote before: legacy ASCII .vtk files
    with only OLD_FIELDS, listed in rocks.pvd (polyhedra) and spheres.pvd, no run.pvd."""
    shutil.copytree(run, old, ignore=shutil.ignore_patterns("vtk", "figures"))
    (old / "vtk").mkdir()
    entries = {"polyhedra": [], "spheres": []}
    for _, ds in read_pvd(run / "vtk" / "run.pvd").iterrows():
        mesh = pv.read(ds["file"])
        kind = "polyhedra" if mesh.GetNumberOfPolys() else "spheres"
        data = mesh.cell_data if kind == "polyhedra" else mesh.point_data
        for name in list(data.keys()):
            if name not in OLD_FIELDS[kind]:
                del data[name]
        name = Path(ds["file"]).with_suffix(".vtk").name
        mesh.save(old / "vtk" / name, binary=False)
        entries[kind].append(f'    <DataSet timestep="{ds["time_s"]!r}" group="" part="0" file="{name}"/>')
    for pvd, kind in (("rocks.pvd", "polyhedra"), ("spheres.pvd", "spheres")):
        (old / "vtk" / pvd).write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                                       "  <Collection>\n" + "\n".join(entries[kind]) + "\n  </Collection>\n</VTKFile>\n")
    return old


def test_a_run_of_the_older_legacy_series_renders(run, tmp_path):
    old = _as_older_series(run, tmp_path / "old")
    assert not (old / "vtk" / "run.pvd").exists() and len(list((old / "vtk").glob("*.vtk"))) > 4
    np.testing.assert_allclose(series_times(old), series_times(run), rtol=1e-12)
    # the masses the pictures use: volume_m3 times the run's density where the file has no mass_kg
    new, was = load_snapshot(run).rock_table(), load_snapshot(old).rock_table()
    assert len(was) == len(new) > 1  # the block broke (into polyhedra: no sphere fragments to lose)
    merged = new.merge(was, on="id", suffixes=("", "_old"))
    np.testing.assert_allclose(merged["mass_kg_old"], merged["mass_kg"], rtol=1e-9)
    np.testing.assert_array_equal(merged["generation_old"], merged["generation"])
    out = render_run_pictures(old, width_px=WIDTH)
    assert _scene_pixels(out["final"]).std() > 20.0


def test_render_command(run, tmp_path, capsys):
    from workflows.cli import main

    assert main(["render", str(run), "--quiet", "--width", "200", "--fps", "4"]) == 0
    gif = run / "figures" / "impact.gif"
    assert f"animation: {gif}" in capsys.readouterr().out
    with Image.open(gif) as im:
        assert im.n_frames == len(series_times(run))
    assert main(["render", str(run), "--time", "0.001", "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").stat().st_size > 1000
    assert main(["render", str(tmp_path / "nowhere")]) == 2
    assert "RUN_DIR" in capsys.readouterr().err
    assert main(["render", str(tmp_path)]) == 2
    assert "no run.pvd" in capsys.readouterr().err


def test_rockfrag_run_writes_the_pictures_unless_told_not_to(tmp_path, capsys):
    from workflows.cli import main

    tiny = ["--set", "bed_size_ratio=4.0", "--set", "bed_extent_factor=2.0", "--set", "bed_depth_factor=0.5", "--set", "bed_base_depth_factor=0",
            "--set", "max_time_s=0.004", "--set", 'end_criterion="max_time"', "--quiet"]
    base = ["run", "rockfall", "--lithology", "limestone", "--block-size", "0.2", "--height", "1", "--seed", "1"]
    assert main(base + ["--out", str(tmp_path / "a")] + tiny) == 0
    assert f"figures: {tmp_path / 'a' / 'figures' / 'initial.png'}" in capsys.readouterr().out
    assert (tmp_path / "a" / "figures" / "final.png").stat().st_size > 1000
    assert main(base + ["--out", str(tmp_path / "b"), "--no-figures"] + tiny) == 0
    assert not (tmp_path / "b" / "figures").exists()
