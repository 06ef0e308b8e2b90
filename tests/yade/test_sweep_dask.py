"""The same sweep on a Dask LocalCluster gives the same results as local execution.

Two tiny rockfall points are run once by the local pool and once by a Dask
LocalCluster of two single-threaded workers, into separate directories. The run
directories get the same names and byte-identical inputs (``params.json``,
``scene.py``); the analysis table ``breakage.csv`` (less its run_dir column) is the
same. The result tables (``fragments.csv``, ``energy.csv``) hold the same bytes: runs
repeat bit for bit whichever process starts them (docs/scenes.md, "Repeatability").
"""
from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from workflows.sweep import state as st
from workflows.sweep.executors import DaskExecutor, LocalExecutor
from workflows.sweep.sweepfile import sweep_from_dict
from workflows.sweep.driver import run_sweep

from sweep_checks import assert_same_run  # tests/yade/sweep_checks.py (tests/yade is on sys.path)


@pytest.mark.slow
def test_dask_local_cluster_matches_local(tmp_path):
    sweep = sweep_from_dict({
        "sweep": {"name": "rf", "scene": "rockfall", "lithologies": ["limestone"], "timeout_s": 300},
        "grid": {"block_size_m": [0.2], "height_m": [1.5, 4.0]},
        "replicates": {"seeds": [3]},
        "fidelity": {"bed_size_ratio": 4.0, "bed_extent_factor": 2.0, "bed_depth_factor": 0.5, "bed_base_depth_factor": 0.0, "max_time_s": 0.01,
                     "end_criterion": "max_time"},
    })
    names = [p.name for p in sweep.points()]
    local = run_sweep(sweep, tmp_path / "local", executor=LocalExecutor(2), progress=False)
    dask = run_sweep(sweep, tmp_path / "dask", executor=DaskExecutor(local_workers=2), progress=False)
    assert sorted(local.completed) == sorted(dask.completed) == sorted(names)
    assert dask.executor.startswith("dask LocalCluster")
    # the scale-out path: `rockfrag sweep --scheduler ADDRESS` against a running scheduler
    # (here a LocalCluster; on SLURM/PBS the address of a dask-jobqueue cluster), with one
    # point added to the sweep: only that one runs, on the cluster's worker
    from dask.distributed import LocalCluster

    f = tmp_path / "rf.toml"
    f.write_text(sweep.source_text.replace("height_m = [1.5, 4.0]", "height_m = [1.5, 4.0, 2.5]"))
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        more = subprocess.run([sys.executable, "-m", "workflows.cli", "sweep", str(f), "--out", str(tmp_path / "dask"),
                               "--scheduler", cluster.scheduler_address, "--no-progress"],
                              capture_output=True, text=True, timeout=300)
    assert more.returncode == 0, more.stdout + more.stderr
    assert f"dask scheduler {cluster.scheduler_address}" in more.stdout
    assert "run now: 1 (1 completed, 0 failed)" in more.stdout and "already complete: 2" in more.stdout
    for n in names:
        assert_same_run(st.runs_dir(tmp_path / "local") / n, st.runs_dir(tmp_path / "dask") / n)
    from workflows.present.analysis_outputs import analyze

    analyze(local.run_dirs(), tmp_path / "an_local", figures=False, n_boot=20)
    analyze(dask.run_dirs(), tmp_path / "an_dask", figures=False, n_boot=20)
    ba = pd.read_csv(tmp_path / "an_local" / "breakage.csv").drop(columns=["run_dir"])
    bb = pd.read_csv(tmp_path / "an_dask" / "breakage.csv").drop(columns=["run_dir"])
    assert len(ba) == 2
    pd.testing.assert_frame_equal(ba.sort_values("h_m").reset_index(drop=True),
                                  bb.sort_values("h_m").reset_index(drop=True), check_exact=False, rtol=1e-9)
