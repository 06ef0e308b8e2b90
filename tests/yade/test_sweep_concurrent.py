"""Two ``rockfrag sweep`` processes on one directory, started together on real YADE: both exit 0
when every point completed, no point is run twice, each one's summary adds up to the points
(what it ran, what it found complete, what the other ran), and the manifest is right when the
first exits and when the second does.

The scenes are the tiny rockfalls of test_sweep_resume.py (a 0.2 m block on about 90 spheres of
D/4, 0.01 s simulated, breakage off: a few seconds each); one worker per process.
"""
from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from workflows.sweep import state as st
from workflows.sweep.sweepfile import load_sweep

ROCKFRAG = [sys.executable, "-m", "workflows.cli"]


def _manifest(out: Path) -> tuple[dict, dict]:
    m = json.loads((out / "sweep.json").read_text())
    with open(out / "points.csv", newline="") as fh:
        rows = {r["name"]: r["status"] for r in csv.DictReader(fh)}
    return m["counts"], rows


def _summary(text: str) -> tuple[int, int, int]:
    """(run now and completed, already complete, completed by the other process) from a sweep's output."""
    ran = re.search(r"run now: (\d+) \((\d+) completed, (\d+) failed\)", text)
    assert ran and ran.group(1) == ran.group(2) and ran.group(3) == "0", text
    already = int(re.search(r"already complete: (\d+)", text).group(1))
    other = re.search(r"run by another sweep process on this directory: (\d+) completed, (\d+) failed", text)
    return int(ran.group(1)), already, int(other.group(1)) if other else 0


def test_two_sweeps_on_one_directory_both_finish_with_a_right_manifest(tmp_path):
    sf = tmp_path / "cc.toml"
    sf.write_text(textwrap.dedent("""\
        [sweep]
        name = "cc"
        scene = "rockfall"
        lithologies = ["limestone"]
        timeout_s = 300
        [grid]
        block_size_m = [0.2]
        height_m = [1.0, 2.0, 3.0, 4.0]
        [replicates]
        seeds = [1]
        [fidelity]
        bed_size_ratio = 4.0
        bed_extent_factor = 2.0
        bed_depth_factor = 0.5
        bed_base_depth_factor = 0.0
        max_time_s = 0.01
        end_criterion = "max_time"
        """))
    names = sorted(p.name for p in load_sweep(sf).points())
    out = tmp_path / "out"
    cmd = ROCKFRAG + ["sweep", str(sf), "--out", str(out), "--no-progress", "--no-figures", "--workers", "1"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for _ in range(2)]
    deadline = time.monotonic() + 600
    first_manifest = None
    while any(p.poll() is None for p in procs):
        if first_manifest is None and any(p.poll() is not None for p in procs):
            first_manifest = _manifest(out)   # the first to exit left a right manifest
        assert time.monotonic() < deadline, "the sweeps did not finish"
        time.sleep(0.05)
    if first_manifest is None:
        first_manifest = _manifest(out)
    texts = [p.communicate()[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], texts
    summaries = [_summary(t) for t in texts]
    for ran, already, other in summaries:
        assert ran + already + other == len(names), summaries
    assert sum(s[0] for s in summaries) == len(names), summaries   # a fresh directory: each point run once
    all_done = ({"completed": len(names)}, {n: "completed" for n in names})
    assert first_manifest == all_done
    assert _manifest(out) == all_done
    for n in names:
        assert st.point_state(out, n)[0] == st.COMPLETED
        assert "rockfrag-progress" in (st.runs_dir(out) / n / "log.txt").read_text()
    assert not any(st.locks_dir(out).iterdir()) and not any(st.procs_dir(out).iterdir())
