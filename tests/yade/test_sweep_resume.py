"""Sweeps on real YADE: killed part-way and resumed with no completed run repeated; a failing
point (forced time-out) is recorded with its log while the others finish.

The scenes are tiny rockfalls (a 0.2 m block on 88 spheres of D/4, 0.01 s simulated,
breakage off: a few seconds each). ``rockfrag sweep`` runs as a subprocess, so it can be
sent SIGTERM and SIGKILL like a user's terminal or a batch system would.
"""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from workflows.sweep import state as st
from workflows.sweep.sweepfile import load_sweep


ROCKFRAG = [sys.executable, "-m", "workflows.cli"]


def _sweep_file(tmp_path: Path, heights, extra: str = "") -> Path:
    f = tmp_path / "rf.toml"
    f.write_text(textwrap.dedent(f"""\
        [sweep]
        name = "rf"
        scene = "rockfall"
        lithologies = ["limestone"]
        timeout_s = 300
        [grid]
        block_size_m = [0.2]
        height_m = {list(heights)!r}
        [replicates]
        seeds = [1]
        [fidelity]
        bed_size_ratio = 4.0
        bed_extent_factor = 2.0
        bed_depth_factor = 0.5
        bed_base_depth_factor = 0.0
        max_time_s = 0.01
        end_criterion = "max_time"
        """) + extra)
    return f


def _start(sweep_file, out, *more):
    return subprocess.Popen(ROCKFRAG + ["sweep", str(sweep_file), "--out", str(out), "--no-progress", *more],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _completed(out, names) -> list[str]:
    return [n for n in names if st.point_state(out, n)[0] == st.COMPLETED]


def _wait_for_completed(proc, out, names, n, timeout_s=240) -> list[str]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        done = _completed(out, names)
        if len(done) >= n:
            return done
        if proc.poll() is not None:
            pytest.fail(f"sweep exited early ({proc.returncode}):\n{proc.stdout.read()}")
        time.sleep(0.1)
    proc.kill()
    pytest.fail("no run completed in time")


def _wait_for_lock(out, names, timeout_s=60):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(st.lock_state(out, n) == "held" for n in names):
            return
        time.sleep(0.05)
    pytest.fail("no point started")


def _stamp(out, name):
    p = st.runs_dir(out) / name / "run.json"
    return p.stat().st_mtime_ns, p.read_bytes()


def _points_csv(out) -> dict:
    with open(Path(out) / "points.csv", newline="") as fh:
        return {r["name"]: r for r in csv.DictReader(fh)}


def _no_processes_left(out, names):
    for n in names:
        assert st.processes_in(st.runs_dir(out) / n) == [], f"a process is still running in {n}"


@pytest.mark.slow
def test_killed_sweep_resumes_without_repeating_completed_runs(tmp_path):
    # the point in flight at the SIGTERM (the second, with one worker) simulates 10 times longer, so that
    # it cannot finish between the lock seen here and the stop on a loaded machine (seen once in CI)
    sf = _sweep_file(tmp_path, [1.0, 2.0, 3.0, 4.0], extra=textwrap.dedent("""\
        [[override]]
        match = { height_m = 2.0 }
        fidelity = { max_time_s = 0.1 }
        """))
    names = [p.name for p in load_sweep(sf).points()]
    out = tmp_path / "out"

    # 1. SIGTERM (a user's kill, a batch system's stop) after the first run completed. What is true
    # whenever the signal lands (an observer starved on a loaded machine may send it late, after the
    # next point finished too, as in two CI runs): every point booked completed ended by itself (exit
    # code 0, outputs valid), the one in flight is interrupted, and nothing after it was started
    proc = _start(sf, out, "--workers", "1")
    t_start = time.monotonic()
    first = _wait_for_completed(proc, out, names, 1)
    t_first = time.monotonic()
    _wait_for_lock(out, set(names) - set(first))  # the next point is in flight
    t_signal = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    text = proc.communicate(timeout=60)[0]
    assert proc.returncode == 128 + signal.SIGTERM, text   # 143: stopped by SIGTERM (docs/architecture.md)
    _no_processes_left(out, names)  # the in-flight YADE process was killed with the sweep
    rows = _points_csv(out)
    seen = (f"first completion seen at {t_first - t_start:.1f} s, a lock at {t_signal - t_start:.1f} s "
            f"(the signal); rows {rows}; output {text}")
    done = [n for n in names if rows[n]["status"] == "completed"]
    in_flight = [n for n in names if rows[n]["status"] == "interrupted"]
    assert set(first) <= set(done) and len(in_flight) == 1, seen
    assert names.index(in_flight[0]) == len(done), seen      # points run in order, one at a time
    assert all(rows[n]["status"] == "missing" for n in names[len(done) + 1:]), seen
    for n in done:   # a killed run is never booked completed
        info = json.loads((st.runs_dir(out) / n / "run.json").read_text())
        assert info["status"] == "completed" and info["exit_code"] == 0, (n, info, seen)
    killed = json.loads((st.runs_dir(out) / in_flight[0] / "run.json").read_text())
    assert killed["status"] == "interrupted", (killed, seen)
    first = done
    stamps = {n: _stamp(out, n) for n in first}

    # 2. SIGKILL (no clean-up at all) after one more run completed: its YADE child is orphaned
    proc = _start(sf, out, "--workers", "1")
    second = _wait_for_completed(proc, out, names, len(first) + 1)
    assert in_flight[0] in second  # the interrupted point was run again first
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert all(_stamp(out, n) == stamps[n] for n in first)
    stamps.update({n: _stamp(out, n) for n in second if n not in stamps})
    t_kill = time.time_ns()

    # 3. resume to the end with two workers
    proc = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"already complete: {len(second)}" in proc.stdout
    assert _completed(out, names) == names
    for n, s in stamps.items():  # no completed run was repeated
        assert _stamp(out, n) == s, f"{n} was run again"
    for n in set(names) - set(stamps):
        assert _stamp(out, n)[0] > t_kill
    _no_processes_left(out, names)
    assert not any(st.locks_dir(out).iterdir())  # every lock released normally
    m = json.loads((out / "sweep.json").read_text())
    assert m["counts"] == {"completed": len(names)}

    # 4. once more: nothing to do
    proc = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "run now: 0" in proc.stdout, proc.stdout


def test_timed_out_point_is_recorded_with_its_log_and_the_others_finish(tmp_path):
    sf = _sweep_file(tmp_path, [1.0, 2.0], extra=textwrap.dedent("""\
        [[override]]
        match = { height_m = 2.0 }
        timeout_s = 1
        """))
    pts = load_sweep(sf).points()
    ok, bad = pts[0].name, pts[1].name
    assert pts[1].timeout_s == 1.0
    out = tmp_path / "out"
    proc = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert f"FAILED {bad}" in proc.stdout
    rows = _points_csv(out)
    assert rows[ok]["status"] == "completed"
    assert rows[bad]["status"] == "failed" and rows[bad]["message"], rows[bad]
    bad_dir = st.runs_dir(out) / bad
    info = json.loads((bad_dir / "run.json").read_text())
    assert info["status"] == "failed"
    assert (bad_dir / "log.txt").is_file()
    assert float(rows[bad]["wall_s"]) < 30  # killed at its limit, not run to the end
    _no_processes_left(out, [ok, bad])
    before = _stamp(out, bad)

    # failed points are not re-run by default ...
    proc = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "run now: 0" in proc.stdout, proc.stdout
    assert "--retry-failed" in proc.stdout
    assert _stamp(out, bad) == before
    # ... but with --retry-failed (it times out again: the limit is part of the sweep)
    proc = subprocess.run(ROCKFRAG + ["sweep", str(sf), "--out", str(out), "--no-progress", "--retry-failed"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "run now: 1 (0 completed, 1 failed)" in proc.stdout, proc.stdout
    assert _stamp(out, bad) != before
    assert _points_csv(out)[ok]["status"] == "completed"
