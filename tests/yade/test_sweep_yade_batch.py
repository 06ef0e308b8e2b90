"""`rockfrag sweep --export-yade-batch`: YADE's own yade-batch runs the exported table with
the driver, and the result is the same run directory `rockfrag sweep` would have made."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from workflows.sweep import state as st
from workflows.sweep.sweepfile import load_sweep

from sweep_checks import assert_same_run  # tests/yade/sweep_checks.py (tests/yade is on sys.path)


ROCKFRAG = [sys.executable, "-m", "workflows.cli"]


@pytest.mark.slow
def test_exported_table_runs_under_yade_batch_like_rockfrag_sweep(tmp_path):
    sf = tmp_path / "one.toml"
    sf.write_text(textwrap.dedent("""\
        [sweep]
        name = "one"
        scene = "rockfall"
        lithologies = ["ls_sandstone"]
        timeout_s = 300
        [grid]
        block_size_m = [0.2]
        height_m = [2.0]
        [replicates]
        seeds = [4]
        [fidelity]
        bed_size_ratio = 4.0
        bed_extent_factor = 2.0
        bed_depth_factor = 0.5
        bed_base_depth_factor = 0.0
        max_time_s = 0.01
        end_criterion = "max_time"
        """))
    (name,) = [p.name for p in load_sweep(sf).points()]
    ref = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(tmp_path / "ref"), "--no-progress"],
                         capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stdout + ref.stderr

    work = tmp_path / "batch"
    work.mkdir()
    exp = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", "out", "--export-yade-batch", "table.txt"],
                         capture_output=True, text=True, cwd=work, timeout=120)
    assert exp.returncode == 0, exp.stdout + exp.stderr
    table = (work / "table.txt").read_text()
    assert f"'out/runs/{name}'" in table and "'ls_sandstone'" in table  # strings quoted for eval
    assert st.point_state(work / "out", name)[0] == st.INTERRUPTED  # prepared, not run
    run = subprocess.run(["yade-batch", "-j", "1", "--job-threads", "1", "table.txt", "rockfrag_yade_batch.py"],
                         capture_output=True, text=True, cwd=work, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    info = json.loads((st.runs_dir(work / "out") / name / "run.json").read_text())
    assert info["status"] == "completed" and info["runner"] == "yade-batch", info
    # same inputs, same results up to the scene's own run-to-run noise (see test_sweep_dask.py)
    assert_same_run(st.runs_dir(work / "out") / name, st.runs_dir(tmp_path / "ref") / name)
    # rockfrag sees the yade-batch run as its own: nothing left to do
    again = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(work / "out"), "--no-progress"],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 0 and "run now: 0" in again.stdout and "already complete: 1" in again.stdout
