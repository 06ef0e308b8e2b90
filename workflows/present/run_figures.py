"""The pictures a sweep (or ``rockfrag run``) writes into each completed run directory.

:class:`RunFigureWriter` is the ``after_run`` hook of the sweep driver: called with a run
directory, it queues ``figures/initial.png`` and ``figures/final.png`` on its own
rendering thread and returns at once (a Future of ``{"figures": [paths], "figures_s":
seconds}``), so the sweep starts its next run meanwhile; the driver waits for the
pictures before it returns. VTK is used from that one thread only, which keeps one
off-screen window for the whole sweep (its shaders are compiled once). The writer
pickles without its thread and window.
"""
from __future__ import annotations

import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

from .run_pictures import RendererCache, render_run_pictures


#: a sweep's run pictures: 640 px wide as the animations, in a 256-colour palette (``rockfrag run``
#: draws 800 px in full colour): the software renderer and the PNG encoder cost in proportion to
#: the pixels and the bytes, and a sweep's runs can be cheaper than their pictures
#: (docs/pictures.md, Cost)
SWEEP_PICTURE_WIDTH_PX, SWEEP_PICTURE_COLORS = 640, 256


class RunFigureWriter:
    """Callable hook: the initial and final pictures of a run directory, rendered in one thread."""

    def __init__(self, color_by: str = "generation", width_px: int = SWEEP_PICTURE_WIDTH_PX,
                 palette_colors: int | None = SWEEP_PICTURE_COLORS):
        self.color_by, self.width_px, self.palette_colors = color_by, int(width_px), palette_colors
        self._lock = threading.Lock()
        self._pool: ThreadPoolExecutor | None = None
        self._cache: RendererCache | None = None
        self.total_s = 0.0      # wall time spent in pictures by this process (for benchmarks)
        self.n_runs = 0

    def _render(self, run_dir: Path) -> list:
        if self._cache is None:
            self._cache = RendererCache()
        out = render_run_pictures(run_dir, color_by=self.color_by, width_px=self.width_px, cache=self._cache,
                                  palette_colors=self.palette_colors)
        return [str(p) for p in out.values()]

    def _timed(self, run_dir: Path) -> dict:
        t0 = time.perf_counter()
        paths = self._render(run_dir)
        dt = time.perf_counter() - t0
        with self._lock:
            self.total_s += dt
            self.n_runs += 1
        return {"figures": paths, "figures_s": dt}

    def submit(self, run_dir) -> Future:
        """Queue the pictures of ``run_dir`` on the rendering thread; returns the Future of
        {"figures": [paths], "figures_s": seconds of rendering}."""
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rockfrag-render")
            pool = self._pool
        return pool.submit(self._timed, Path(run_dir))

    __call__ = submit  # the sweep's after_run hook: the sweep goes on while the pictures are drawn

    def render(self, run_dir) -> dict:
        """The pictures of ``run_dir``, waited for."""
        return self.submit(run_dir).result()

    def close(self) -> None:
        """Close the off-screen window and stop the rendering thread."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            if self._cache is not None:
                pool.submit(self._cache.close).result()
                self._cache = None
            pool.shutdown(wait=True)

    def __getstate__(self):
        return {"color_by": self.color_by, "width_px": self.width_px, "palette_colors": self.palette_colors}

    def __setstate__(self, state):
        self.__init__(**state)
