"""Resume bookkeeping of a sweep directory: which points are done, failed, interrupted.

Layout of a sweep directory ``DIR``::

    DIR/sweep.toml        the sweep file as last run (provenance)
    DIR/sweep.json        manifest: the sweep, every point with its status
    DIR/points.csv        the same, one row per point
    DIR/runs/<name>/      one run directory per point (workflows.run)
    DIR/.sweep/locks/     one lock file per point while it runs
    DIR/.sweep/procs/     one lock file per sweep process working on DIR (held while it lives)

The truth about a run is its own directory: ``run.json`` with status
``completed`` and the outputs present means done (automan's rule: an info
file written at start and rewritten at the end). The lock file adds what
``run.json`` cannot say on its own: whether the process that started the run
is still alive. A worker holds an ``flock`` on ``locks/<name>.lock`` while the
run goes on and deletes the file when the run has ended normally, so

* a lock file held by a live process: the point is running (elsewhere);
* a lock file nobody holds: the sweep was killed during that run -> interrupted;
* ``run.json`` saying ``running`` with no lock holder: interrupted as well.

Orphaned YADE processes of an interrupted run (their sweep was SIGKILLed) are
found by their working directory and killed before the point is re-run.
"""
from __future__ import annotations

import csv
import errno
import fcntl
import io
import json
import os
import signal
import socket
import time
from pathlib import Path

from ..core.atomic_io import write_text_atomic
from ..run.rundir import KEPT_STATUSES, check_outputs, read_run_json
from ..scene import kind as kinds

#: point states
MISSING, COMPLETED, FAILED, INVALID, INTERRUPTED, RUNNING = (
    "missing", "completed", "failed", "invalid", "interrupted", "running")
#: a finished run the time guard stopped (:func:`result_state`; the sweep's own bookkeeping says COMPLETED)
CUT = "cut"

def runs_dir(sweep_dir) -> Path:
    return Path(sweep_dir) / "runs"


def locks_dir(sweep_dir) -> Path:
    return Path(sweep_dir) / ".sweep" / "locks"


def procs_dir(sweep_dir) -> Path:
    return Path(sweep_dir) / ".sweep" / "procs"


class PointLock:
    """An exclusive, non-blocking ``flock`` on ``locks/<name>.lock``.

    The file holds the holder's host and pid. :meth:`release` with
    ``remove=True`` (the run ended normally) deletes the file; a file left
    behind and no longer held marks an interrupted run.
    """

    def __init__(self, sweep_dir, name: str, directory=None):
        self.path = (Path(directory) if directory is not None else locks_dir(sweep_dir)) / f"{name}.lock"
        self.fd: int | None = None

    def acquire(self, patience_s: float = 1.0) -> bool:
        """Take the lock; False if another process holds it for longer than ``patience_s``.

        The patience covers :func:`lock_state`, which takes the lock for an
        instant to probe it (``rockfrag sweep --list`` on a live sweep).
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + patience_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                try:  # the holder may have removed the file meanwhile: lock the file at the path
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if same:
                    break
                os.close(fd)
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
                continue
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    os.close(fd)
                    raise
                if time.monotonic() >= deadline:
                    os.close(fd)
                    return False
                time.sleep(0.02)
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"host": socket.gethostname(), "pid": os.getpid(),
                                 "started": time.time()}).encode())
        os.fsync(fd)
        self.fd = fd
        return True

    def release(self, remove: bool) -> None:
        if self.fd is None:
            return
        if remove:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = None


def sweep_presence(sweep_dir) -> PointLock:
    """The lock this process holds on ``procs/<pid>.lock`` while it works on ``sweep_dir`` (acquired)."""
    lock = PointLock(sweep_dir, str(os.getpid()), directory=procs_dir(sweep_dir))
    lock.acquire()
    return lock


def other_sweeps_active(sweep_dir) -> bool:
    """True if another live process holds a presence lock on ``sweep_dir`` (stale ones are removed)."""
    found = False
    for f in procs_dir(sweep_dir).glob("*.lock"):
        if f.stem == str(os.getpid()):
            continue
        state = lock_state(sweep_dir, f.stem, directory=procs_dir(sweep_dir))
        if state == "held":
            found = True
        elif state == "stale":
            clear_stale_lock(sweep_dir, f.stem, directory=procs_dir(sweep_dir))
    return found


def lock_state(sweep_dir, name: str, directory=None) -> str | None:
    """None (no lock file), ``"held"`` (a live process runs the point) or ``"stale"``."""
    path = (Path(directory) if directory is not None else locks_dir(sweep_dir)) / f"{name}.lock"
    try:
        fd = os.open(path, os.O_RDWR)
    except FileNotFoundError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return "held"
        fcntl.flock(fd, fcntl.LOCK_UN)
        return "stale"
    finally:
        os.close(fd)


def clear_stale_lock(sweep_dir, name: str, directory=None) -> None:
    try:
        os.unlink((Path(directory) if directory is not None else locks_dir(sweep_dir)) / f"{name}.lock")
    except FileNotFoundError:
        pass


def processes_in(run_dir) -> list[int]:
    """Pids of live processes (on this host) whose working directory is ``run_dir`` or below."""
    target = os.path.realpath(run_dir)
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            cwd = os.readlink(f"/proc/{entry}/cwd")
        except OSError:
            continue
        if cwd == target or cwd.startswith(target + os.sep):
            pids.append(int(entry))
    return pids


def kill_processes(pids) -> None:
    """SIGKILL each pid's process group (or the pid if it shares ours) and wait briefly."""
    own = os.getpgrp()
    for pid in pids:
        try:
            pgid = os.getpgid(pid)
            if pgid != own and pgid > 1:
                os.killpg(pgid, signal.SIGKILL)
            else:
                os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(os.path.exists(f"/proc/{p}") and not _zombie(p) for p in pids):
        time.sleep(0.05)


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def point_state(sweep_dir, name: str) -> tuple[str, str]:
    """(state, reason) of the point ``name`` in ``sweep_dir``; see the module docstring."""
    return _point_state(sweep_dir, name)[:2]


def result_state(sweep_dir, name: str) -> tuple[str, str]:
    """(state, reason) of the point ``name`` as a result: :func:`point_state`, except that a run
    the time guard stopped (run.json ``status = "cut"``) is :data:`CUT`, not :data:`COMPLETED`.
    The sweep counts a cut run as finished (it is not run again); an analysis counts it apart and
    rests nothing on it (issue 24: no published result rests on a cut run)."""
    state, reason, status = _point_state(sweep_dir, name)
    if state == COMPLETED and status == "cut":
        return CUT, "stopped by the time guard before the run's end"
    return state, reason


def _point_state(sweep_dir, name: str) -> tuple[str, str, str | None]:
    """(state, reason, run.json's status) of the point ``name``: one read of its run directory."""
    run_dir = runs_dir(sweep_dir) / name
    lock = lock_state(sweep_dir, name)
    if lock == "held":
        return RUNNING, "held by a live sweep process", None
    info = read_run_json(run_dir)
    status = (info or {}).get("status")
    if status in KEPT_STATUSES:      # completed, or cut by the time guard: finished either way
        bad = check_outputs(run_dir)
        if bad is None:
            return COMPLETED, "", status
        if lock == "stale":
            return INTERRUPTED, f"sweep stopped while writing outputs ({bad})", status
        return INVALID, bad, status
    if lock == "stale":
        return INTERRUPTED, "the sweep that ran it was stopped during the run", status
    if info is None:
        if run_dir.exists() and any(run_dir.iterdir()):
            return INTERRUPTED, "run directory without a readable run.json", status
        return MISSING, "", status
    if status == "failed":
        return FAILED, str(info.get("message") or info.get("error") or f"exit code {info.get('exit_code')}"), status
    # "running" (or anything else) with no live lock holder: interrupted
    return INTERRUPTED, f"run.json says {status!r} but no sweep process holds it", status


# ----------------------------------------------------------------------------- manifest

def manifest_columns(axes) -> tuple:
    """The columns of points.csv: the point, its scene kind's grid ``axes``, its state."""
    return ("name", "scene", "lithology", *axes, "seed", "params_hash", "timeout_s", "status", "wall_s",
            "exit_code", "message", "run_dir")


def write_manifest(sweep_dir, sweep, rows: dict) -> None:
    """Write ``sweep.json`` and ``points.csv`` (atomically) from ``rows``: name -> point record."""
    sweep_dir = Path(sweep_dir)
    points = []
    for p in sweep.points():
        r = rows.get(p.name, {})
        rec = {
            "name": p.name, "scene": p.kind, "lithology": p.lithology, **p.axes, "seed": p.seed,
            "params_hash": p.params_hash, "timeout_s": p.timeout_s, "fidelity": p.fidelity,
            "status": r.get("status", MISSING), "wall_s": r.get("wall_s"),
            "exit_code": r.get("exit_code"), "message": r.get("message", ""),
            "run_dir": f"runs/{p.name}",
        }
        points.append(rec)
    counts = {}
    for rec in points:
        counts[rec["status"]] = counts.get(rec["status"], 0) + 1
    manifest = {
        "sweep": sweep.to_dict(),
        "updated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "n_points": len(points),
        "counts": counts,
        "points": points,
    }
    write_text_atomic(sweep_dir / "sweep.json", json.dumps(manifest, indent=1, default=str) + "\n")
    buf = io.StringIO()
    columns = manifest_columns(kinds.get(sweep.kind).axes)
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for rec in points:
        w.writerow({k: ("" if rec.get(k) is None else rec.get(k, "")) for k in columns})
    write_text_atomic(sweep_dir / "points.csv", buf.getvalue())
