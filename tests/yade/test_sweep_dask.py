"""The same sweep on a Dask LocalCluster gives the same results as local execution.

Two tiny drop-weight points are run once by the local pool and once by a Dask
LocalCluster of two single-threaded workers, into separate directories; the
run directories get the same names, and the outputs that carry physics
(``fragments.csv``, ``energy.csv``) and the analysis table (``breakage.csv``,
less its run_dir column) are identical.
"""
from __future__ import annotations

import pandas as pd
import pytest

from workflows import sweep_state as st
from workflows.executors import DaskExecutor, LocalExecutor
from workflows.sweep import sweep_from_dict
from workflows.sweep_run import run_sweep

pytestmark = pytest.mark.yade


def test_dask_local_cluster_matches_local(tmp_path):
    sweep = sweep_from_dict({
        "sweep": {"name": "dw", "scene": "drop-weight", "lithologies": ["limestone"], "timeout_s": 300},
        "grid": {"particle_size_m": [0.02], "velocity_m_per_s": [1.5, 2.5]},
        "replicates": {"seeds": [3]},
    })
    names = [p.name for p in sweep.points()]
    local = run_sweep(sweep, tmp_path / "local", executor=LocalExecutor(2), progress=False)
    dask = run_sweep(sweep, tmp_path / "dask", executor=DaskExecutor(local_workers=2), progress=False)
    assert sorted(local.completed) == sorted(dask.completed) == sorted(names)
    assert dask.executor.startswith("dask LocalCluster")
    for n in names:
        for f in ("fragments.csv", "energy.csv"):
            a = (st.runs_dir(tmp_path / "local") / n / f).read_bytes()
            b = (st.runs_dir(tmp_path / "dask") / n / f).read_bytes()
            assert a == b, f"{n}/{f} differs between local and Dask"
    from workflows.analysis import analyze

    ra = analyze(local.run_dirs(), tmp_path / "an_local", figures=False)
    rb = analyze(dask.run_dirs(), tmp_path / "an_dask", figures=False)
    ba = pd.read_csv(tmp_path / "an_local" / "breakage.csv").drop(columns=["run_dir"])
    bb = pd.read_csv(tmp_path / "an_dask" / "breakage.csv").drop(columns=["run_dir"])
    assert len(ba) == 2
    pd.testing.assert_frame_equal(ba.sort_values("h_m").reset_index(drop=True),
                                  bb.sort_values("h_m").reset_index(drop=True))
    assert ra.breakage.shape == rb.breakage.shape
