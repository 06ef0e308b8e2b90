"""The study driver on real YADE: sweep, analysis, report, final lines; a second call on the
same directory redoes nothing. (The quick preset itself takes minutes: its sizing is in
docs/sweeps.md; here a few tiny rockfall runs stand in for it through the same code.)"""
from __future__ import annotations

import io

from workflows.analysis.analyze import AnalysisOptions
from workflows.present.run_figures import RunFigureWriter
from workflows.studies.study import load_preset, run_study
from workflows.sweep.executors import LocalExecutor
from workflows.sweep.sweepfile import sweep_from_dict


def test_presets_are_valid_and_the_quick_one_is_small():
    q = load_preset("quick")
    assert q.kind == "rockfall" and len(q.lithologies) >= 2 and len(q.grid["block_size_m"]) == 2
    assert len(q.grid["height_m"]) >= 3 and len(q.seeds) >= 3   # three independent replicates per point
    assert all(p.fidelity.get("breakage_enabled") is True for p in q.points())
    p = load_preset("paper")
    assert len(p.points()) == 3 * 4 * 8 * 3 and all(x.fidelity["breakage_enabled"] for x in p.points())


def test_study_runs_analyses_reports_and_resumes(tmp_path):
    sweep = sweep_from_dict({
        "sweep": {"name": "mini", "scene": "rockfall", "lithologies": ["limestone"], "timeout_s": 300},
        "grid": {"block_size_m": [0.2], "height_m": [1.0, 3.0]},
        "replicates": {"seeds": [1, 2]},
        "fidelity": {"bed_size_ratio": 4.0, "bed_extent_factor": 2.0, "bed_depth_factor": 0.5, "bed_base_depth_factor": 0.0, "max_time_s": 0.01,
                     "end_criterion": "max_time"},
    })
    opts = AnalysisOptions(n_boot=50)
    err = io.StringIO()
    figures = RunFigureWriter(width_px=320)
    r = run_study(tmp_path, sweep=sweep, executor=LocalExecutor(2), progress=False, stream=err,
                  analysis_options=opts, after_run=figures)
    figures.close()
    assert len(r.sweep_result.completed_now) == 4 and not r.sweep_result.failed
    # every run completed now has its pictures (drawn beside the sweep), the report its contact sheet
    assert figures.n_runs == 4 and "warning" not in err.getvalue()
    for d in r.sweep_result.run_dirs():
        assert (d / "figures" / "final.png").stat().st_size > 1000 and (d / "figures" / "initial.png").is_file()
    assert (tmp_path / "figures" / "contact_sheet_limestone.png").is_file()
    assert "figures/contact_sheet_limestone.png" in (tmp_path / "report.md").read_text()
    for f in ("breakage.csv", "fits.json", "report.md", "points.csv", "sweep.json"):
        assert (tmp_path / f).is_file(), f
    text = "\n".join(r.lines)
    assert "run now 4 (4 completed, 0 failed)" in text and "failed: none" in text
    assert "master curve" in text and f"report: {tmp_path / 'report.md'}" in text
    mtime = (tmp_path / "breakage.csv").stat().st_mtime_ns

    r2 = run_study(tmp_path, sweep=sweep, executor=LocalExecutor(2), progress=False, stream=err,
                   analysis_options=opts)
    assert r2.sweep_result.ran == [] and r2.analysis_skipped
    assert "analysis: up to date" in "\n".join(r2.lines)
    assert (tmp_path / "breakage.csv").stat().st_mtime_ns == mtime
