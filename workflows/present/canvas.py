"""The one place that sets matplotlib's Agg backend and saves figures.

Figures are written next to their final name and renamed into place (``os.replace``),
so a reader never sees half a PNG; only a regular file is ever replaced (``core/atomic_io.py``).
"""
from __future__ import annotations

import os
from pathlib import Path

import matplotlib

from ..core.atomic_io import replace_into
from ..core.nodes import require_writable_target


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
    finals = [stem.with_name(f"{stem.name}.{ext}") for ext in formats]
    for final in finals:   # before any is drawn: nothing but a regular file is ever replaced
        require_writable_target(final)
    for ext, final in zip(formats, finals):
        tmp = stem.with_name(f".{stem.name}.tmp{os.getpid()}.{ext}")
        try:
            with matplotlib.rc_context({"svg.fonttype": "none"}):  # SVG text stays text (searchable, editable)
                fig.savefig(tmp, format=ext, dpi=dpi)
            replace_into(tmp, final)
        finally:
            if tmp.exists():   # a full disk: no half-written figure left
                tmp.unlink()
        out.append(final)
    return out
