"""A point completed by another sweep process after this one planned it is not run again.

Two processes on one sweep directory (a second `rockfrag sweep` or `rockfrag accuracy --knob ...`)
plan their to-do lists at start; before this check, the slower one re-ran (force=True) points the
other had completed meanwhile, and a kill during that re-run lost the completed result.
"""
import json

from analysis_fixtures import seal_run
from workflows.studies.accuracy import quick_study, settings
from workflows.sweep.driver import run_point


def test_completed_point_is_not_rerun(tmp_path):
    task = settings(quick_study())[0].point.to_dict()
    run_dir = tmp_path / "runs" / task["name"]
    run_dir.mkdir(parents=True)
    (run_dir / "run.json").write_text(json.dumps({"status": "completed", "wall_s": 12.0}))
    (run_dir / "params.json").write_text("{}")
    (run_dir / "fragments.csv").write_text("id,volume_m3,mass_kg,d_eq_m\n1,0.5,1350.0,0.98\n")
    (run_dir / "energy.csv").write_text("step,ke_rock_j\n0,1.0\n")
    seal_run(run_dir)
    before = {p.name: p.stat().st_mtime_ns for p in run_dir.iterdir()}
    out = run_point(task, str(tmp_path))
    assert out["status"] == "completed" and "another sweep process" in out["message"]
    assert {p.name: p.stat().st_mtime_ns for p in run_dir.iterdir()} == before   # nothing rewritten
