"""Pictures of one run: its final and initial states (``figures/final.png``, ``figures/initial.png``)
and a frame at any time of its VTK series.

A picture is the 3D image of :mod:`workflows.present.render_scene` between two bands drawn with
Pillow (cheap next to the rendering): above, the run (scene, lithology, D, h, seed, Br)
and the state (time, bodies drawn, colouring); below, a scale bar in metres (exact in the
picture plane: the projection is parallel), the colour key (generation, or d_eq on a log
scale) and the fines, which are not bodies and so are not drawn, as a bar of the mass:
bodies drawn | fines | unaccounted (mass balance) against the initial rock mass.
"""
from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from matplotlib import colormaps, font_manager
from PIL import Image, ImageDraw, ImageFont

from ..core.atomic_io import write_bytes_atomic
from ..analysis.reading import fines_mass_kg
from ..run.rundir import FIGURES_DIR, read_params, run_status
from ..scene import kind as kinds
from ..scene.kind import format_length
from .render_scene import (GENERATION_COLORS, SIZE_CMAP, SceneRenderer, Snapshot, Stage, check_color_by,
                           load_snapshots, make_stage)

TITLE_BAND_PX, KEY_BAND_PX = 58, 64
INK, MUTED = (30, 30, 30), (110, 110, 110)
FINES_COLOR, DRAWN_COLOR, MISSING_COLOR = (190, 160, 120), (120, 95, 65), (225, 225, 225)


@lru_cache(maxsize=8)
def _font(size: int, bold: bool = False) -> ImageFont.FreeTypeFont:
    path = font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans", weight="bold" if bold else "normal"))
    return ImageFont.truetype(path, size)


# --------------------------------------------------------------------------- what the title says
@dataclass
class RunLabel:
    """What a picture says about its run (from params.json, breakage.json and the analysis)."""

    title: str               # the scene kind's headline: kind, lithology and the run's axes
    seed: int | None
    br: float | None         # the run's Br (None: not computed, e.g. the run did not complete)
    initial_mass_kg: float | None
    d_min_m: float | None    # smallest fragment made a body (below: fines)
    run_dir: Path | None = None

    def headline(self) -> str:
        seed = f", seed {self.seed}" if self.seed is not None else ""
        br = f", Br = {self.br:.3f}" if self.br is not None and math.isfinite(self.br) else ", Br: n/a"
        return self.title + seed + br


def run_label(run_dir, br: float | None = None) -> RunLabel:
    """The label of a run; ``br`` is computed (workflows.analysis) when not given and the run completed."""
    run_dir = Path(run_dir)
    p = read_params(run_dir)
    if br is None and run_status(run_dir) == "completed":
        from ..analysis.analyze import analyze_run
        try:
            br = float(analyze_run(run_dir)[0]["Br"])
        except (ValueError, KeyError):
            br = None
    m0 = None
    bj = run_dir / "breakage.json"
    if bj.exists():
        m0 = json.loads(bj.read_text()).get("initial_rock_mass_kg")
    brk = p.get("breakage") or {}
    return RunLabel(title=kinds.of_params(p).headline(p), seed=p.get("seed"), br=br, initial_mass_kg=m0,
                    d_min_m=brk.get("min_fragment_size_m") if brk.get("enabled") else None, run_dir=run_dir)


# --------------------------------------------------------------------------- the bands
def _nice_length(max_m: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above ``max_m``."""
    k = math.floor(math.log10(max_m))
    return max(m * 10.0 ** k for m in (1, 2, 5) if m * 10.0 ** k <= max_m)


def _scale_bar(draw, x, y, m_per_px: float, max_px: int):
    length_m = _nice_length(max_px * m_per_px)
    px = int(round(length_m / m_per_px))
    draw.rectangle([x, y, x + px, y + 5], fill=INK)
    for xx in (x, x + px):
        draw.line([xx, y - 4, xx, y + 9], fill=INK, width=2)
    draw.text((x, y + 12), f"{format_length(length_m)} (picture plane)", fill=INK, font=_font(13))
    return px


def _color_key(draw, x, y, width, color_by: str, generations, norm):
    f = _font(13)
    if color_by == "generation":
        draw.text((x, y - 2), "generation", fill=MUTED, font=f)
        xx = x
        for g in sorted(set(int(v) for v in generations)) or [0]:
            col = GENERATION_COLORS[min(max(g, 0), len(GENERATION_COLORS) - 1)]
            draw.rectangle([xx, y + 17, xx + 14, y + 31], fill=col, outline=INK)
            label = f"{g} (block)" if g == 0 else f"{g}"
            draw.text((xx + 18, y + 16), label, fill=INK, font=f)
            xx += 24 + int(draw.textlength(label, font=f)) + 8
            if xx > x + width - 30:
                break
        return
    draw.text((x, y - 2), "d_eq, log scale", fill=MUTED, font=f)
    cmap = colormaps[SIZE_CMAP]
    bar_w = width - 10
    for i in range(bar_w):
        draw.line([x + i, y + 17, x + i, y + 29], fill=tuple(int(255 * c) for c in cmap(i / (bar_w - 1))[:3]))
    draw.rectangle([x, y + 17, x + bar_w, y + 29], outline=INK)
    draw.text((x, y + 32), format_length(norm.vmin), fill=INK, font=f)
    hi = format_length(norm.vmax)
    draw.text((x + bar_w - draw.textlength(hi, font=f), y + 32), hi, fill=INK, font=f)


def _fines_bar(draw, x, y, width, drawn_kg: float, fines_kg: float, m0_kg: float | None, d_min_m):
    f = _font(13)
    total = m0_kg if m0_kg and m0_kg > 0 else drawn_kg + fines_kg
    if not total > 0:
        return
    below = f" < {format_length(d_min_m)}" if d_min_m else ""
    draw.text((x, y - 2), f"fines{below}: {fines_kg / total:.1%}", fill=INK, font=f)
    x1 = x
    for frac, col in ((drawn_kg / total, DRAWN_COLOR), (fines_kg / total, FINES_COLOR)):
        w = int(round(max(0.0, min(frac, 1.0)) * width))
        if w:
            draw.rectangle([x1, y + 17, x1 + w, y + 29], fill=col)
        x1 += w
    draw.rectangle([x, y + 17, x + width, y + 29], outline=INK)
    draw.text((x, y + 32), f"bodies {drawn_kg / total:.1%}; fines not drawn", fill=MUTED, font=f)


def compose(image: np.ndarray, stage: Stage, label: RunLabel, snap: Snapshot, state: str, color_by: str,
            norm, progress: float | None = None, corner_text: str | None = None) -> Image.Image:
    """The picture: title band, the 3D image, key band (scale, colours, fines); a progress bar
    along the image's bottom edge when ``progress`` (0..1) is given, ``corner_text`` in the
    image's top right corner."""
    h, w = image.shape[:2]
    out = Image.new("RGB", (w, TITLE_BAND_PX + h + KEY_BAND_PX), "white")
    out.paste(Image.fromarray(image), (0, TITLE_BAND_PX))
    d = ImageDraw.Draw(out)
    d.text((10, 8), label.headline(), fill=INK, font=_font(17, bold=True))
    rocks = snap.rock_table()
    d.text((10, 33), f"{state}: {len(rocks)} rock bod{'y' if len(rocks) == 1 else 'ies'} drawn, coloured by "
                     f"{'generation' if color_by == 'generation' else 'size'}", fill=MUTED, font=_font(14))
    if progress is not None:
        y = TITLE_BAND_PX + h - 8
        d.rectangle([0, y, w - 1, y + 7], fill=(235, 235, 235))
        d.rectangle([0, y, int(round(max(0.0, min(progress, 1.0)) * (w - 1))), y + 7], fill=(70, 110, 170))
    if corner_text:
        f = _font(20, bold=True)
        d.text((w - 12 - d.textlength(corner_text, font=f), TITLE_BAND_PX + 8), corner_text, fill=INK, font=f)
    y0 = TITLE_BAND_PX + h + 12
    col = w // 3
    _scale_bar(d, 12, y0 + 14, stage.metres_per_pixel(w), col - 40)
    _color_key(d, col, y0, col - 10, color_by, rocks["generation"], norm)
    fines = fines_mass_kg(label.run_dir, snap.time_s) if label.run_dir else 0.0
    _fines_bar(d, 2 * col, y0, col - 14, float(rocks["mass_kg"].sum()), fines, label.initial_mass_kg, label.d_min_m)
    return out


def time_text(t_s: float) -> str:
    return f"t = {t_s * 1000:.2f} ms"


# --------------------------------------------------------------------------- stills
def save_png(img: Image.Image, path, palette_colors: int | None = None) -> Path:
    """``img`` as a PNG at ``path``, written atomically; with ``palette_colors``, reduced to a
    palette of that many colours first (Pillow's fast octree: a third of the encoding time and
    of the file, faint bands in the shading of the bed grains)."""
    if palette_colors:
        img = img.quantize(int(palette_colors), method=Image.Quantize.FASTOCTREE)
    buf = io.BytesIO()
    img.save(buf, format="PNG", compress_level=1)  # zlib level 1: 2x faster than the default, files about 10 % larger
    return write_bytes_atomic(path, buf.getvalue())


class RendererCache:
    """One off-screen renderer per picture width and colouring, re-aimed at each run's stage
    (the first picture of a window pays for its shader compilation; a sweep renders many runs)."""

    def __init__(self):
        self._renderers: dict = {}

    def get(self, stage: Stage, width_px: int, color_by: str, d_min_m) -> SceneRenderer:
        key = (int(width_px), color_by, round(stage.aspect, 6))
        r = self._renderers.get(key)
        if r is None:
            r = self._renderers[key] = SceneRenderer(stage, width_px, color_by, d_min_m=d_min_m)
        else:
            r.retarget(stage, d_min_m)
        return r

    def close(self):
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


def render_frame(run_dir, out_png, time=None, color_by: str = "generation", width_px: int = 800,
                 cache: RendererCache | None = None) -> Path:
    """One picture of the run at its VTK step at or before ``time`` (s; None: the last step),
    framed like the run's initial and final pictures."""
    check_color_by(color_by)
    run_dir = Path(run_dir)
    first, snap, last = load_snapshots(run_dir, ["first", time, None])
    stage = make_stage(run_dir, [first, snap, last])
    label = run_label(run_dir)
    own = cache is None
    cache = cache or RendererCache()
    try:
        r = cache.get(stage, width_px, color_by, label.d_min_m)
        img = compose(r.render(snap), stage, label, snap, f"state at {time_text(snap.time_s)}", color_by, r.norm)
    finally:
        if own:
            cache.close()
    return save_png(img, out_png)


def render_run_pictures(run_dir, color_by: str = "generation", width_px: int = 800,
                        cache: RendererCache | None = None, palette_colors: int | None = None) -> dict:
    """``figures/initial.png`` and ``figures/final.png`` of a run directory (framed alike;
    ``palette_colors``: see :func:`save_png`); returns {"initial": path, "final": path}."""
    check_color_by(color_by)
    run_dir = Path(run_dir)
    first, last = load_snapshots(run_dir, ["first", None])
    stage = make_stage(run_dir, [first, last])
    label = run_label(run_dir)
    own = cache is None
    cache = cache or RendererCache()
    out = {}
    try:
        r = cache.get(stage, width_px, color_by, label.d_min_m)
        for name, snap in (("initial", first), ("final", last)):
            state = f"{name} state, {time_text(snap.time_s)}"
            img = compose(r.render(snap), stage, label, snap, state, color_by, r.norm)
            out[name] = save_png(img, run_dir / FIGURES_DIR / f"{name}.png", palette_colors)
    finally:
        if own:
            cache.close()
    return out
