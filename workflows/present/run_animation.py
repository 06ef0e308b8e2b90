"""An impact you can watch: the VTK series of a run as a GIF (or MP4) animation, one frame per VTK step.

Every frame is a picture of :mod:`workflows.present.run_pictures` (same framing for the whole
series: the stage is widened to hold every rock body of every step), with the physical
time in the top right corner and a bar along the image's bottom edge showing how far the
run is (time / end time). Frames play at ``fps`` frames per second: the steps are about
evenly spaced in physical time (``vtk_frames`` over ``max_time_s``), so the playback is a
uniform slow motion; the corner says the true time. GIF is written with Pillow; MP4 needs
the ``imageio-ffmpeg`` package.
"""
from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..core.atomic_io import write_bytes_atomic
from ..run.rundir import FIGURES_DIR
from .render_scene import check_color_by, load_snapshots, make_stage, series_times
from .run_pictures import RendererCache, compose, run_label, time_text

FORMATS = (".gif", ".mp4")


def _encode(frames: list, suffix: str, fps: float) -> bytes:
    import imageio.v2 as imageio

    buf = io.BytesIO()
    if suffix == ".gif":
        imageio.mimwrite(buf, frames, format="GIF", duration=1000.0 / fps, loop=0)
        return buf.getvalue()
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise ValueError("an MP4 animation needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                         "or write a .gif") from None
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "a.mp4"
        # even sizes for yuv420p
        h, w = (frames[0].shape[0] // 2) * 2, (frames[0].shape[1] // 2) * 2
        imageio.mimwrite(path, [f[:h, :w] for f in frames], fps=fps, macro_block_size=1)
        return path.read_bytes()


def render_animation(run_dir, out_path=None, fps: float = 8.0, color_by: str = "generation", width_px: int = 640,
                     progress: bool = True, cache: RendererCache | None = None) -> Path:
    """Write the animation of a run's VTK series to ``out_path`` (default RUN_DIR/figures/impact.gif);
    returns the path. One frame per VTK step; a progress bar on stderr while rendering."""
    check_color_by(color_by)
    run_dir = Path(run_dir)
    out_path = Path(out_path) if out_path else run_dir / FIGURES_DIR / "impact.gif"
    suffix = out_path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"animation file {str(out_path)!r}: the name must end in {' or '.join(FORMATS)}")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be > 0, got {fps!r}")
    times = series_times(run_dir)
    snaps = load_snapshots(run_dir, times)
    stage = make_stage(run_dir, snaps)
    label = run_label(run_dir)
    own = cache is None
    cache = cache or RendererCache()
    frames = []
    try:
        r = cache.get(stage, width_px, color_by, label.d_min_m)
        t_end = float(times[-1]) or 1.0
        bar = tqdm(snaps, desc=f"rendering {run_dir.name}", unit="frame", disable=not progress, file=sys.stderr)
        for k, snap in enumerate(bar, start=1):
            # "VTK step k/N" also keeps two steps of the same picture apart (a GIF writer merges equal frames)
            img = compose(r.render(snap), stage, label, snap, f"VTK step {k}/{len(snaps)}", color_by, r.norm,
                          progress=snap.time_s / t_end, corner_text=time_text(snap.time_s))
            frames.append(np.asarray(img))
    finally:
        if own:
            cache.close()
    return write_bytes_atomic(out_path, _encode(frames, suffix, fps))
