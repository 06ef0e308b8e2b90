"""Run one scene in YADE: the run directory, launching ``yade``, ``run.json``.

:func:`run_scene` writes ``params.json`` and ``scene.py`` into the run directory, starts
``yade -j<threads> -x -n scene.py`` there (log to ``log.txt``), and records ``run.json``:
written as ``running`` at the start and rewritten at the end (atomically) as
``completed`` or ``failed``. A run counts as completed only if YADE exited with code 0
AND the scene wrote its completion marker ``completed.json`` (the last file it writes).
Re-running into a completed directory with the same inputs does nothing (``skipped``)
unless ``force``; different inputs in a completed directory are refused.
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .atomic_io import write_json_atomic, write_text_atomic
from . import __version__
from .bedcache import install_bed
from .scriptgen import REPO_ROOT, scene_script

#: files and directories a run writes (removed before a forced re-run)
#: what YADE writes in a run directory (cleared before every attempt)
SCENE_OUTPUTS = ("fragments.csv", "energy.csv", "completed.json", "failed.json", "ledger.csv", "fines.csv",
                 "events.csv", "breakage.json", "vtk")
RUN_OUTPUTS = ("params.json", "scene.py", "log.txt", "run.json", "bed.npz") + SCENE_OUTPUTS
#: signals on which YADE 2023.02a dies at random (heap corruption in its CGAL polyhedra
#: intersection: "malloc(): unaligned fastbin chunk detected"; see docs/scenes.md); a run
#: killed by one of these is relaunched, up to ``crash_retries`` times
CRASH_SIGNALS = (signal.SIGABRT, signal.SIGSEGV)
PROGRESS_PREFIX = "rockfrag-progress:"


@dataclass
class RunResult:
    """Outcome of :func:`run_scene`. ``status``: "completed", "failed" or "skipped"."""

    status: str
    run_dir: Path
    exit_code: int | None = None
    wall_s: float = 0.0
    message: str = ""
    steps: int | None = None
    sim_time_s: float | None = None
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status in ("completed", "skipped")


def git_commit(repo_root: Path = REPO_ROOT) -> str | None:
    """HEAD commit of the repository (with "+dirty" if tracked files changed), or None."""
    try:
        head = subprocess.run(["git", "-C", str(repo_root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo_root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (head + ("+dirty" if dirty else "")) or None
    except (OSError, subprocess.SubprocessError):
        return None


def yade_env(threads: int) -> dict:
    """Environment for YADE: no host-venv Python paths, OpenMP threads fixed."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["OMP_NUM_THREADS"] = str(threads)
    return env


def read_run_json(run_dir) -> dict | None:
    p = Path(run_dir) / "run.json"
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def is_completed(run_dir) -> bool:
    """True if ``run_dir`` holds a completed run (run.json says so and the marker exists)."""
    info = read_run_json(run_dir)
    return bool(info and info.get("status") == "completed" and (Path(run_dir) / "completed.json").is_file())


def run_scene(spec, out_dir, force: bool = False, timeout_s: float | None = None, progress=None,
              threads: int = 1, yade_cmd: str = "yade", bed_cache_dir=None, repo_root=None,
              crash_retries: int = 2) -> RunResult:
    """Run ``spec`` (a DropWeightSpec or RockfallSpec) in the run directory ``out_dir``.

    Bad input raises ValueError before anything is written. ``progress`` (callable taking
    one str) receives the scene's progress lines. ``timeout_s`` kills YADE (and records a
    failed run) after that many seconds of wall time (per attempt). A YADE process that
    dies on one of :data:`CRASH_SIGNALS` is relaunched up to ``crash_retries`` times; each
    crashed attempt's log is kept as ``log.crash-N.txt`` and listed under ``crashes`` in
    run.json. Returns a :class:`RunResult`.
    """
    spec.validate()
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    if timeout_s is not None and not (timeout_s > 0):
        raise ValueError(f"timeout_s must be positive, got {timeout_s!r}")
    if not isinstance(crash_retries, int) or crash_retries < 0:
        raise ValueError(f"crash_retries must be a non-negative integer, got {crash_retries!r}")
    repo_root = Path(repo_root) if repo_root else REPO_ROOT
    params = spec.to_params(repo_root)
    run_dir = Path(out_dir).resolve()
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"out_dir {str(run_dir)!r} exists and is not a directory")
    if is_completed(run_dir) and not force:
        old = read_run_json(run_dir) or {}
        if old.get("spec") != spec.to_dict():
            raise ValueError(f"out_dir {str(run_dir)!r} holds a completed run with different inputs; "
                             "use force (--force) to overwrite it or choose another directory")
        return RunResult("skipped", run_dir, old.get("exit_code"), 0.0, "already completed (use force to re-run)",
                         old.get("steps"), old.get("sim_time_s"), old)
    run_dir.mkdir(parents=True, exist_ok=True)
    _clear(run_dir, RUN_OUTPUTS + tuple(p.name for p in run_dir.glob("log.crash-*.txt")))

    info = {"status": "running", "scene": spec.kind, "spec": spec.to_dict(), "seed": int(spec.seed),
            "threads": threads, "rockfrag_version": __version__, "git_commit": git_commit(repo_root),
            "host": platform.node(), "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "exit_code": None,
            "command": [yade_cmd, f"-j{threads}", "-x", "-n", "scene.py"]}
    t0 = time.time()
    env = yade_env(threads)
    write_json_atomic(run_dir / "run.json", info)
    if spec.kind == "rockfall":
        try:
            info["bed"] = install_bed(params["bed"], params["material"], run_dir, bed_cache_dir, yade_cmd, progress,
                                      repo_root, env)
        except RuntimeError as exc:
            return _finish(run_dir, info, t0, None, f"bed settling failed: {exc}")
    write_json_atomic(run_dir / "params.json", params)
    write_text_atomic(run_dir / "scene.py", scene_script(params, repo_root))
    write_json_atomic(run_dir / "run.json", info)

    crashes = []
    while True:
        rc, timed_out = _launch(info["command"], run_dir, env, timeout_s, progress)
        if timed_out or rc is None or -rc not in CRASH_SIGNALS or len(crashes) >= crash_retries:
            break
        kept = run_dir / f"log.crash-{len(crashes) + 1}.txt"
        os.replace(run_dir / "log.txt", kept)
        crashes.append({"exit_code": rc, "log": kept.name})
        info["crashes"] = crashes
        write_json_atomic(run_dir / "run.json", info)
        if progress:
            progress(f"YADE died on signal {-rc}; relaunching ({len(crashes)}/{crash_retries})")
        _clear(run_dir, SCENE_OUTPUTS)
    message = ""
    if timed_out:
        message = f"timed out after {timeout_s} s (killed)"
    return _finish(run_dir, info, t0, rc, message)


def _clear(run_dir: Path, names) -> None:
    for name in names:
        p = run_dir / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()


def _launch(cmd, run_dir: Path, env: dict, timeout_s, progress) -> tuple[int | None, bool]:
    timed_out = threading.Event()
    with open(run_dir / "log.txt", "w") as log:
        proc = subprocess.Popen(cmd, cwd=run_dir, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, errors="replace", bufsize=1, start_new_session=True)

        def kill():
            timed_out.set()
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

        timer = threading.Timer(timeout_s, kill) if timeout_s else None
        if timer:
            timer.start()
        try:
            for line in proc.stdout:
                log.write(line)
                if line.startswith(PROGRESS_PREFIX):
                    log.flush()
                    if progress:
                        progress(line[len(PROGRESS_PREFIX):].strip())
            rc = proc.wait()
        except BaseException:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise
        finally:
            if timer:
                timer.cancel()
    return rc, timed_out.is_set()


def _finish(run_dir: Path, info: dict, t0: float, rc, message: str) -> RunResult:
    marker = run_dir / "completed.json"
    failed = run_dir / "failed.json"
    info = dict(info)
    info["exit_code"] = rc
    info["wall_s"] = time.time() - t0
    info["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    done = {}
    if marker.is_file():
        try:
            done = json.loads(marker.read_text())
        except json.JSONDecodeError:
            done = {}
    if rc == 0 and done.get("status") == "completed" and not message:
        status = "completed"
        message = "completed"
    else:
        status = "failed"
        if not message:
            if failed.is_file():
                try:
                    message = json.loads(failed.read_text()).get("error", "scene failed")
                except json.JSONDecodeError:
                    message = "scene failed (unreadable failed.json)"
            elif rc == 0:
                message = "YADE exited with code 0 but the scene wrote no completion marker"
            else:
                message = f"YADE exited with code {rc}"
        if marker.is_file():   # never leave a marker that looks valid on a failed run
            marker.unlink()
    info["status"] = status
    info["message"] = message
    for key in ("steps", "sim_time_s", "dt_s", "versions", "summary", "timestep", "loop", "cpu_s"):
        if key in done:
            info[key] = done[key]
    if "versions" in done:
        info["yade_version"] = done["versions"].get("yade")
        info["numpy_version_in_yade"] = done["versions"].get("numpy")
    if "threads" in done:
        info["threads_in_yade"] = done["threads"]
    write_json_atomic(run_dir / "run.json", info)
    return RunResult(status, run_dir, rc, info["wall_s"], message, info.get("steps"), info.get("sim_time_s"), info)
