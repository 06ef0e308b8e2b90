"""Run a sweep into a directory, resuming what an earlier run left.

:func:`run_sweep` looks at every point's run directory (see
:mod:`workflows.sweep.state`), sends the points that are missing or
interrupted (and, with ``retry_failed``, the failed ones) to an executor
(:mod:`workflows.sweep.executors`), shows a progress bar (done, failed, ETA), and
rewrites the manifest (``sweep.json``, ``points.csv``) after every finished
point, so a sweep killed at any moment loses no completed run.

:func:`run_point` is the task an executor runs for one point: it takes the
point's lock, kills orphaned YADE processes left in its directory by a
killed sweep, calls ``workflows.run.runner.run_scene`` with the point's time
limit, checks the outputs, and returns an outcome dict. It never raises: a
crash, a time-out or invalid output is an outcome with status ``failed``.
"""
from __future__ import annotations

import fcntl
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import wait
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from ..core.atomic_io import write_text_atomic
from ..core.signals import Interrupted
from ..run.rundir import KEPT_STATUSES, check_outputs, read_run_json
from ..run.runner import run_scene
from . import state as st
from .executors import WAKE_S, LocalExecutor
from .sweepfile import Sweep, SweepPoint


class SweepInterrupted(Interrupted):
    """The sweep got SIGTERM/SIGINT (``signum``); in-flight points are left as interrupted."""


def run_point(task: dict, sweep_dir: str, stop_event: threading.Event | None = None) -> dict:
    """Run one point (``SweepPoint.to_dict()``) into ``sweep_dir/runs/<name>``; return its outcome.

    Outcome keys: name, status (completed/failed/running), wall_s, exit_code,
    message, run_dir.
    """
    point = SweepPoint.from_dict(task)
    run_dir = st.runs_dir(sweep_dir) / point.name
    out = {"name": point.name, "status": "failed", "wall_s": None, "exit_code": None,
           "message": "", "run_dir": str(run_dir)}
    lock = st.PointLock(sweep_dir, point.name)
    if not lock.acquire():
        out.update(status=st.RUNNING, message="another sweep process is running this point")
        return out
    ended_normally = False
    t0 = time.monotonic()
    try:
        # another sweep process (a second `rockfrag sweep`/`accuracy` on the same directory) may have
        # completed this point since this one planned it: never run a completed point again
        info = read_run_json(run_dir)
        if (info or {}).get("status") in KEPT_STATUSES and check_outputs(run_dir) is None:
            out.update(status=info["status"], message="completed by another sweep process", wall_s=0.0,
                       elsewhere=True)
            return out
        orphans = st.processes_in(run_dir)
        if orphans:
            st.kill_processes(orphans)
        spec = point.make_spec()
        res = run_scene(spec, run_dir, force=True, timeout_s=point.timeout_s, monitors=point.monitors)
        out.update(status=res.status, wall_s=getattr(res, "wall_s", None),
                   exit_code=getattr(res, "exit_code", None), message=getattr(res, "message", "") or "")
        if res.status in KEPT_STATUSES:
            bad = check_outputs(run_dir)
            if bad:
                out.update(status="failed", message=f"invalid output: {bad}")
        elif res.status == "skipped":  # run_scene found it complete (cannot happen with force=True)
            out["status"] = "completed" if check_outputs(run_dir) is None else "failed"
        if out["status"] == "failed" and not out["message"]:
            out["message"] = f"exit code {out['exit_code']}; see {run_dir / 'log.txt'}"
    except Exception as exc:  # a bug or a bad spec must not stop the sweep
        out.update(status="failed", message=f"{type(exc).__name__}: {exc}")
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
            write_text_atomic(run_dir / "sweep_error.log", traceback.format_exc())
        except OSError:
            pass
    finally:
        if out["wall_s"] is None:
            out["wall_s"] = time.monotonic() - t0
        ended_normally = stop_event is None or not stop_event.is_set()
        lock.release(remove=ended_normally)
    if not ended_normally:
        out.update(status=st.INTERRUPTED, message="stopped with the sweep")
    return out


@dataclass
class SweepResult:
    """What one :func:`run_sweep` call did."""

    sweep: Sweep
    out_dir: Path
    n_points: int
    ran: list = field(default_factory=list)  # names run in this call
    completed_now: list = field(default_factory=list)
    failed_now: list = field(default_factory=list)  # (name, message)
    already_completed: list = field(default_factory=list)
    skipped_failed: list = field(default_factory=list)  # (name, message): failed before, not retried
    #: completed by another sweep process on the same directory while this one ran
    completed_elsewhere: list = field(default_factory=list)
    #: (name, message): failed in another sweep process while this one waited for it
    failed_elsewhere: list = field(default_factory=list)
    #: still running in another process when this call returned (only when stopped before that)
    running_elsewhere: list = field(default_factory=list)
    wall_s: float = 0.0
    executor: str = ""

    @property
    def completed(self) -> list:
        """All points whose run is complete (before, now, or now by another sweep process)."""
        return self.already_completed + self.completed_now + self.completed_elsewhere

    @property
    def failed(self) -> list:
        return self.failed_now + self.skipped_failed + self.failed_elsewhere

    def run_dirs(self, completed_only: bool = True) -> list[Path]:
        names = self.completed if completed_only else [p.name for p in self.sweep.points()]
        return [st.runs_dir(self.out_dir) / n for n in names]

    def summary_lines(self) -> list[str]:
        lines = [
            f"sweep {self.sweep.name!r}: {self.n_points} points in {self.out_dir}",
            f"  run now: {len(self.ran)} ({len(self.completed_now)} completed, {len(self.failed_now)} failed)"
            f" in {self.wall_s:.0f} s [{self.executor}]",
            f"  already complete: {len(self.already_completed)}",
        ]
        if self.completed_elsewhere or self.failed_elsewhere:
            lines.append(f"  run by another sweep process on this directory: {len(self.completed_elsewhere)} "
                         f"completed, {len(self.failed_elsewhere)} failed")
        if self.skipped_failed:
            lines.append(f"  failed before and not retried (use --retry-failed): {len(self.skipped_failed)}")
        if self.running_elsewhere:
            lines.append(f"  running in another process: {len(self.running_elsewhere)}")
        for name, msg in self.failed:
            lines.append(f"  FAILED {name}: {msg}")
        return lines


def _point_row(sweep_dir, name: str, status: str, message: str = "") -> dict:
    info = read_run_json(st.runs_dir(sweep_dir) / name) or {}
    if not message and status == st.COMPLETED:
        message = str(info.get("message") or "")
    return {"status": status, "message": message, "wall_s": info.get("wall_s"),
            "exit_code": info.get("exit_code")}


def plan(sweep: Sweep, out_dir, retry_failed: bool = False) -> tuple[list, dict, dict]:
    """(points to run, manifest rows, states) for ``sweep`` in ``out_dir``."""
    todo, rows, states = [], {}, {}
    for p in sweep.points():
        state, reason = st.point_state(out_dir, p.name)
        states[p.name] = (state, reason)
        if state == st.COMPLETED:
            rows[p.name] = _point_row(out_dir, p.name, st.COMPLETED)
        elif state in (st.FAILED, st.INVALID):
            if state == st.INVALID:  # completed, but its tables are not what the scene wrote
                reason = f"invalid output: runs/{p.name}/{reason}"
            rows[p.name] = _point_row(out_dir, p.name, state, reason)
            if retry_failed:
                todo.append(p)
        elif state == st.RUNNING:
            rows[p.name] = {"status": st.RUNNING, "message": reason}
        else:  # missing or interrupted
            rows[p.name] = {"status": state, "message": reason}
            todo.append(p)
            if state == st.INTERRUPTED:  # YADE orphans of a killed sweep stop burning cores now
                orphans = st.processes_in(st.runs_dir(out_dir) / p.name)
                if orphans:
                    st.kill_processes(orphans)
    return todo, rows, states


class _Signals:
    """Turn SIGTERM (and SIGINT) into SweepInterrupted in the main thread, for a clean stop."""

    def __enter__(self):
        self.old = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self.old[sig] = signal.signal(sig, self._raise)
        return self

    @staticmethod
    def _raise(signum, frame):
        raise SweepInterrupted(signum)

    def __exit__(self, *exc):
        for sig, h in self.old.items():
            signal.signal(sig, h)
        return False


def run_sweep(sweep: Sweep, out_dir, *, executor=None, retry_failed: bool = False,
              progress: bool = True, stream=None, after_run=None, poll_s: float = 1.0) -> SweepResult:
    """Run the missing points of ``sweep`` into ``out_dir`` (see the module docstring).

    ``executor``: a :class:`workflows.sweep.executors.LocalExecutor` (default, one
    worker per core) or :class:`~workflows.sweep.executors.DaskExecutor`.
    ``after_run``: called with the directory of each run completed now; it may return a
    ``concurrent.futures.Future`` (work left running beside the sweep, e.g. the pictures
    of a layer above, which passes the hook in), waited for before returning; its errors
    are printed, never raised.
    Another sweep process on the same directory: the points it runs are waited for (polled
    every ``poll_s`` s) and counted as run by it, a point it left interrupted is run here, and
    the manifest is written from the run directories under a lock, so each process's last
    manifest is right.
    On SIGTERM/SIGINT the in-flight YADE processes are killed, their points
    stay "interrupted" (re-run next time), and :class:`SweepInterrupted` is raised.
    """
    stream = stream or sys.stderr
    out_dir = Path(out_dir)
    st.runs_dir(out_dir).mkdir(parents=True, exist_ok=True)
    presence = st.sweep_presence(out_dir)   # other sweep processes see this one (manifest refresh)
    try:
        return _run_sweep(sweep, out_dir, executor, retry_failed, progress, stream, after_run, poll_s)
    finally:
        presence.release(remove=True)


def _book_planned(points, states: dict, rows: dict, retry_failed: bool, res: SweepResult) -> list:
    """Book the points that will not run now (complete, failed before and not retried); return those
    another sweep process is running (settled at the end)."""
    waiting = []
    for p in points:
        state, _ = states[p.name]
        if state == st.COMPLETED:
            res.already_completed.append(p.name)
        elif state in (st.FAILED, st.INVALID) and not retry_failed:
            res.skipped_failed.append((p.name, rows[p.name]["message"]))
        elif state == st.RUNNING:
            waiting.append(p.name)
    return waiting


def _book_outcome(outcome: dict, res: SweepResult, waiting: list) -> None:
    """Book one executor outcome: completed by another process, now running there, or run here."""
    name, status = outcome["name"], outcome["status"]
    if outcome.get("elsewhere"):
        res.completed_elsewhere.append(name)
    elif status == st.RUNNING:
        waiting.append(name)
    else:
        res.ran.append(name)
        if status in KEPT_STATUSES:      # a cut run is finished too (analysis counts it apart)
            res.completed_now.append(name)
        else:
            res.failed_now.append((name, outcome.get("message", "")))


def _run_sweep(sweep: Sweep, out_dir: Path, executor, retry_failed, progress, stream, after_run,
               poll_s) -> SweepResult:
    if sweep.source_text:
        write_text_atomic(out_dir / "sweep.toml", sweep.source_text)
    points = sweep.points()
    todo, rows, states = plan(sweep, out_dir, retry_failed)
    res = SweepResult(sweep=sweep, out_dir=out_dir, n_points=len(points))
    seen = {"others": False}   # another sweep process was seen on the directory (sticky)
    waiting = _book_planned(points, states, rows, retry_failed, res)   # points another sweep process is running
    n_interrupted = sum(1 for s, _ in states.values() if s == st.INTERRUPTED)
    _write_manifest(out_dir, sweep, rows, waiting, seen)

    executor = executor or LocalExecutor()
    res.executor = executor.describe()
    print(f"sweep {sweep.name!r}: {len(points)} points; {len(res.already_completed)} complete, "
          f"{len(todo)} to run ({n_interrupted} interrupted before)"
          + (f", {len(res.skipped_failed)} failed before (not retried)" if res.skipped_failed else "")
          + (f", {len(waiting)} running in another sweep process" if waiting else "")
          + f"; {res.executor}", file=stream)
    t0 = time.monotonic()
    if not todo and not waiting:
        executor.close()
        return res
    bar = None
    if progress and todo:
        bar = tqdm(total=len(todo), unit="run", desc=sweep.name, file=stream, dynamic_ncols=True,
                   mininterval=1.0 if stream.isatty() else 30.0)
        bar.set_postfix(done=0, failed=0, refresh=False)
    by_name = {p.name: p for p in points}
    followups = []
    batch = list(todo)
    try:
        with _Signals():
            while batch or waiting:
                for outcome in (executor.run([p.to_dict() for p in batch], str(out_dir), run_point) if batch else ()):
                    name, status = outcome["name"], outcome["status"]
                    assert name in by_name
                    _book_outcome(outcome, res, waiting)
                    if status in KEPT_STATUSES and after_run is not None and not outcome.get("elsewhere"):
                        _after_run(after_run, outcome["run_dir"], followups, stream)
                    rows[name] = ({k: outcome.get(k) for k in ("status", "wall_s", "exit_code", "message")}
                                  if not outcome.get("elsewhere") else _point_row(out_dir, name, st.COMPLETED))
                    _write_manifest(out_dir, sweep, rows, waiting, seen)
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix(done=len(res.completed_now), failed=len(res.failed_now), refresh=False)
                        if status not in KEPT_STATUSES + (st.RUNNING,):
                            bar.write(f"failed: {name}: {outcome.get('message', '')}", file=stream)
                batch = []
                if waiting:
                    print(f"waiting for {len(waiting)} point(s) another sweep process is running", file=stream)
                    batch = [by_name[n] for n in _settle_elsewhere(out_dir, sweep, rows, waiting, res, poll_s, seen)]
    except BaseException:
        executor.abort()
        # in-flight points are interrupted: say so in the manifest, then re-raise
        for p in todo:
            if p.name not in res.ran:
                state, reason = st.point_state(out_dir, p.name)
                rows[p.name] = {"status": state if state != st.FAILED else st.INTERRUPTED,
                                "message": "stopped with the sweep" if state != st.MISSING else ""}
        res.running_elsewhere = list(waiting)
        _write_manifest(out_dir, sweep, rows, waiting, seen)
        raise
    finally:
        if bar is not None:
            bar.close()
        executor.close()
        _wait_followups(followups, stream)
        res.wall_s = time.monotonic() - t0
    _write_manifest(out_dir, sweep, rows, [p.name for p in points if rows.get(p.name, {}).get("status") != st.COMPLETED],
                    seen)
    return res


def _settle_elsewhere(out_dir, sweep, rows: dict, waiting: list, res: SweepResult, poll_s: float, seen: dict) -> list:
    """Wait until no point of ``waiting`` is running in another process; book each as completed or
    failed there. Returns (and removes from ``waiting``) the points that process left interrupted
    or missing, which this one runs next."""
    rerun = []
    while waiting:
        for name in list(waiting):
            state, reason = st.point_state(out_dir, name)
            if state == st.RUNNING:
                continue
            waiting.remove(name)
            if state == st.COMPLETED:
                res.completed_elsewhere.append(name)
                rows[name] = _point_row(out_dir, name, st.COMPLETED)
            elif state in (st.FAILED, st.INVALID):
                msg = f"failed in another sweep process: {reason}"
                res.failed_elsewhere.append((name, msg))
                rows[name] = _point_row(out_dir, name, state, msg)
            else:   # the other process was stopped: this one runs the point
                rerun.append(name)
        _write_manifest(out_dir, sweep, rows, waiting, seen)
        if rerun:
            return rerun
        if waiting:
            time.sleep(poll_s)
    return rerun


def _write_manifest(out_dir, sweep, rows: dict, refresh, seen: dict) -> None:
    """The manifest from ``rows``, the points of ``refresh`` re-read from their run directories first
    (and, once another sweep process was seen on the directory, every point not completed), all
    under the sweep directory's manifest lock: a write never rests on an older picture than the last."""
    lock_path = st.locks_dir(out_dir).parent / "manifest.lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            refresh = set(refresh)
            seen["others"] = seen["others"] or st.other_sweeps_active(out_dir)
            if seen["others"]:
                refresh |= {n for n, r in rows.items() if r.get("status") != st.COMPLETED}
            for name in sorted(refresh):
                state, reason = st.point_state(out_dir, name)
                if state == st.INVALID:
                    reason = f"invalid output: runs/{name}/{reason}"
                rows[name] = _point_row(out_dir, name, state, reason)
            st.write_manifest(out_dir, sweep, rows)
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _after_run(hook, run_dir, followups: list, stream) -> None:
    try:
        fut = hook(Path(run_dir))
    except Exception as exc:  # a picture must not stop the sweep
        print(f"warning: after-run step for {run_dir}: {type(exc).__name__}: {exc}", file=stream)
        return
    if fut is not None and hasattr(fut, "result"):
        followups.append((run_dir, fut))


def _wait_followups(followups: list, stream) -> None:
    for run_dir, fut in followups:
        try:
            while not wait([fut], timeout=WAKE_S).done:   # woken every WAKE_S s: a signal's handler runs
                pass
            fut.result()
        except Exception as exc:
            print(f"warning: after-run step for {run_dir}: {type(exc).__name__}: {exc}", file=stream)
