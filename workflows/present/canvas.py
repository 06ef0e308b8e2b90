"""The one place that sets matplotlib's Agg backend and saves figures.

Figures are written next to their final name and renamed into place (``os.replace``),
so a reader never sees half a PNG.
"""
from __future__ import annotations

import os
from pathlib import Path

import matplotlib


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display: runs on a headless machine)."""
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, stem, formats=("png", "svg"), dpi: int = 150) -> list[Path]:
    """Write ``stem.<ext>`` for each format (default PNG at 150 dpi and SVG) atomically; the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in formats:
        final = stem.with_name(f"{stem.name}.{ext}")
        tmp = stem.with_name(f".{stem.name}.tmp{os.getpid()}.{ext}")
        with matplotlib.rc_context({"svg.fonttype": "none"}):  # SVG text stays text (searchable, editable)
            fig.savefig(tmp, format=ext, dpi=dpi)
        os.replace(tmp, final)
        out.append(final)
    return out
