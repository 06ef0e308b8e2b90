"""An analysis with its figures and report: ``rockfrag analyze`` and the end of ``rockfrag study``.

The tables come from ``analysis.analyze.tabulate`` (breakage.csv, fits.json); this adds
``figures/*.png|svg`` and ``report.md`` (docs/analysis.md).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ..analysis.analyze import AnalysisOptions, AnalysisResult, tabulate
from .figures import make_all_figures
from .report import write_report


def analyze(paths, out_dir, options: AnalysisOptions | None = None, **kwargs) -> AnalysisResult:
    """Analyse run directories (or parents of them) into ``out_dir``: breakage.csv, fits.json,
    ``figures/`` (unless ``options.figures`` is False) and report.md. ``kwargs`` override
    :class:`~workflows.analysis.analyze.AnalysisOptions` fields."""
    if options is None:
        options = AnalysisOptions(**kwargs)
    elif kwargs:
        options = dataclasses.replace(options, **kwargs)
    res = tabulate(paths, out_dir, options)
    out_dir = Path(out_dir)
    figure_paths = []
    if options.figures:
        figure_paths = make_all_figures(res.breakage, res.fits, res.distributions, out_dir / "figures")
    report = write_report(out_dir, res.breakage, res.fits, figure_paths)
    return dataclasses.replace(res, report_path=report, figure_paths=figure_paths)
