"""Contact sheets: the final states of a grid of runs, one sheet per lithology, rows by h, columns by D.

Each cell is a small off-screen picture of the run's last VTK step (:mod:`workflows.present.render_scene`,
framed on the run's own D, so the block has the same size in every column; a scale bar
in metres in each cell) with its Br and l = h/D under it. Where a grid point has several
runs (seeds), the one with the lowest seed is drawn and the cell says which. The sheet
makes the trend of Br with l visible beside the fitted curve (the study report puts it
next to ``br_vs_l``).
"""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
from PIL import Image, ImageDraw

from .render_scene import check_color_by, load_snapshots, make_stage
from ..scene.kind import format_length
from .run_pictures import INK, MUTED, RendererCache, _font, _nice_length, save_png

CELL_W, CELL_H = 280, 210
LABEL_H, ROW_HEAD_W, COL_HEAD_H, TITLE_H, FOOT_H, GAP = 36, 100, 28, 44, 26, 8


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in str(name))


def _cell(cache: RendererCache, run_dir: Path, color_by: str, d_min_m) -> Image.Image:
    first, snap = load_snapshots(run_dir, ["first", None])
    stage = make_stage(run_dir, [first, snap], aspect=CELL_W / CELL_H)
    r = cache.get(stage, CELL_W, color_by, d_min_m)
    img = Image.fromarray(r.render(snap))
    d = ImageDraw.Draw(img)
    m_per_px = stage.metres_per_pixel(CELL_W)
    length = _nice_length(0.3 * CELL_W * m_per_px)
    px = int(round(length / m_per_px))
    d.rectangle([8, CELL_H - 14, 8 + px, CELL_H - 10], fill=INK)
    d.text((12 + px, CELL_H - 20), format_length(length), fill=INK, font=_font(11))
    return img


def contact_sheets(breakage: pd.DataFrame, out_dir, base_dir=None, color_by: str = "generation") -> list[Path]:
    """Write ``contact_sheet_<lithology>.png`` into ``out_dir`` for the runs of ``breakage``
    (rows of breakage.csv: lithology, D_m, h_m, l, Br, seed, run_dir; ``run_dir`` relative
    to ``base_dir`` when not absolute); returns the paths. Runs without a VTK series are
    left blank with a note."""
    check_color_by(color_by)
    out_dir, base_dir = Path(out_dir), Path(base_dir) if base_dir is not None else None
    missing = {"lithology", "D_m", "h_m", "Br", "run_dir"} - set(breakage.columns)
    if missing:
        raise ValueError(f"contact sheet: the breakage table lacks column(s) {sorted(missing)}")
    paths = []
    cache = RendererCache()
    try:
        for lith, rows in breakage.groupby("lithology", sort=True):
            paths.append(_sheet(rows, lith, out_dir, base_dir, color_by, cache))
    finally:
        cache.close()
    return paths


def _sheet(rows: pd.DataFrame, lith: str, out_dir: Path, base_dir, color_by: str, cache: RendererCache) -> Path:
    rows = rows.assign(_seed=pd.to_numeric(rows.get("seed", 0), errors="coerce").fillna(0))
    heights, sizes = sorted(rows["h_m"].unique()), sorted(rows["D_m"].unique())
    W = ROW_HEAD_W + len(sizes) * (CELL_W + GAP)
    H = TITLE_H + COL_HEAD_H + len(heights) * (CELL_H + LABEL_H + GAP) + FOOT_H
    sheet = Image.new("RGB", (W, H), "white")
    d = ImageDraw.Draw(sheet)
    d.text((10, 8), f"{lith}: final states, coloured by {color_by}", fill=INK, font=_font(18, bold=True))
    for j, D in enumerate(sizes):
        d.text((ROW_HEAD_W + j * (CELL_W + GAP) + CELL_W // 2 - 30, TITLE_H + 4), f"D = {format_length(D)}", fill=INK,
               font=_font(15, bold=True))
    several_seeds = False
    for i, h in enumerate(heights):
        y = TITLE_H + COL_HEAD_H + i * (CELL_H + LABEL_H + GAP)
        d.text((8, y + CELL_H // 2 - 10), f"h = {h:g} m", fill=INK, font=_font(15, bold=True))
        for j, D in enumerate(sizes):
            x = ROW_HEAD_W + j * (CELL_W + GAP)
            point = rows[(rows["h_m"] == h) & (rows["D_m"] == D)].sort_values("_seed")
            if point.empty:
                continue
            several_seeds |= len(point) > 1
            run = point.iloc[0]
            run_dir = Path(run["run_dir"])
            if not run_dir.is_absolute() and base_dir is not None:
                run_dir = base_dir / run_dir
            try:
                sheet.paste(_cell(cache, run_dir, color_by, None), (x, y))
            except ValueError as exc:
                d.rectangle([x, y, x + CELL_W, y + CELL_H], outline=MUTED)
                d.text((x + 8, y + 8), f"no picture:\n{str(exc)[:80]}", fill=MUTED, font=_font(11))
            br = float(run["Br"])
            seed = f", seed {int(run['_seed'])}" + (f" of {len(point)}" if len(point) > 1 else "")
            l_text = f"l = {float(run['l']):g}, " if "l" in run and math.isfinite(float(run["l"])) else ""
            d.text((x + 4, y + CELL_H + 4), f"Br = {br:.3f}" if math.isfinite(br) else "Br: n/a", fill=INK,
                   font=_font(14, bold=True))
            d.text((x + 4, y + CELL_H + 21), f"{l_text}{len(point)} run(s){seed}", fill=MUTED, font=_font(12))
    foot = "one picture per (h, D): the run of lowest seed" if several_seeds else "one run per (h, D)"
    d.text((10, H - FOOT_H + 4), f"{foot}; each cell framed on its own D, scale bar in the cell; fines not drawn",
           fill=MUTED, font=_font(12))
    return save_png(sheet, out_dir / f"contact_sheet_{_safe(lith)}.png")
