"""Run one scene in YADE: :func:`run_scene` prepares the run directory, launches YADE, records run.json.

A run counts as completed only if YADE exited with code 0 AND the scene wrote its
completion marker (``run.rundir``). Re-running into a completed directory with the same
inputs does nothing (``skipped``) unless ``force``; different inputs there are refused; a
directory holding anything of anyone else's is refused before anything is written
(``run.outdir``).
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import subprocess
import time
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..core.atomic_io import write_json_atomic, write_text_atomic
from ..core.outpaths import usable_dir
from ..core.paths import REPO_ROOT
from ..scene import kind as kinds
from ..scene.identity import LATER_FIELDS, spec_identity
from ..scene.specs import scene_from_dict
from . import engines
from .bedcache import default_cache_dir, install_bed
from .launcher import launch, yade_env
from .retry import SCENE_CRASH_RETRIES, check_retries, relaunch_scene

#: YADE's exit on these signals means it was stopped from outside (a stopped sweep, a user), not a failure
STOP_SIGNALS = (signal.SIGKILL, signal.SIGTERM, signal.SIGHUP, signal.SIGINT)
from .outdir import claim, our_entries
from .rundir import (COMPLETION_MARKER, FAILURE_MARKER, LOG_TXT, PARAMS_JSON, SCENE_OUTPUTS, check_outputs,
                     check_recorded_outputs, is_kept, read_marker, read_run_json, write_run_json)
from .rundir import clear as _clear


@dataclass
class RunResult:
    """Outcome of :func:`run_scene`. ``status``: "completed", "cut" (finished, stopped by the time
    guard), "failed" or "skipped"."""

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
        return self.status in ("completed", "cut", "skipped")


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


def prepare_run_dir(spec, run_dir, params: dict | None = None, *, bed_cache_dir=None, yade_cmd: str = "yade",
                    progress=None, repo_root=None, env: dict | None = None, monitors=()) -> dict | None:
    """Write the inputs of a run: ``bed.npz`` (a kind with a settled bed: settled once, cached, by YADE
    with ``yade_cmd``), ``params.json``, each monitor's config file and the engine's input (``scene.py``
    for YADE). Returns the bed's metadata (None without a bed).

    Raises RuntimeError when the bed cannot be settled. Used by :func:`run_scene` and by the
    yade-batch export, so both write the same files.
    """
    repo_root = Path(repo_root) if repo_root else REPO_ROOT
    run_dir = Path(run_dir)
    params = params if params is not None else spec.to_params(repo_root)
    bed = None
    if kinds.get(spec.kind).settled_bed:
        bed = install_bed(params["bed"], params["material"], run_dir, bed_cache_dir, yade_cmd, progress, repo_root,
                          env if env is not None else yade_env(1))
    write_json_atomic(run_dir / PARAMS_JSON, params)
    for m in monitors:
        write_json_atomic(run_dir / m["config_file"], m.get("config", {}))
    engine = engines.get(spec.engine)
    write_text_atomic(run_dir / engine.input_name, engine.write_input(params, repo_root, monitors))
    return bed


def run_scene(spec, out_dir, force: bool = False, timeout_s: float | None = None, progress=None,
              threads: int = 1, yade_cmd: str = "yade", bed_cache_dir=None, repo_root=None,
              crash_retries: int = SCENE_CRASH_RETRIES, monitors=()) -> RunResult:
    """Run ``spec`` (a spec of any registered scene kind) in its engine (``run.engines``) in the run
    directory ``out_dir``.

    Bad input raises ValueError before anything is written, and so does a directory that holds
    anything of anyone else's (``run/outdir.claim``): a re-run replaces only the files of ours.
    A completed run there is kept (``skipped``, same inputs) or refused (other inputs) unless
    ``force``. ``progress`` (callable taking one str) receives the scene's progress lines.
    ``timeout_s`` kills YADE (and records a failed run) after that many seconds of wall time (per
    attempt). A YADE process that crashes is relaunched up to ``crash_retries`` times (the one
    retry policy, ``run.retry``); each crashed attempt's log is kept as ``log.crash-N.txt`` and
    listed under ``crashes`` in run.json. An interrupt (Ctrl-C, SIGTERM, SIGHUP) kills YADE's
    process group and leaves run.json "interrupted" before it propagates. ``monitors``: hooks
    for scene.py (``scene.scriptgen.scene_script``), each with its ``config`` written to its
    ``config_file``. ``yade_cmd``: the YADE program (bed settling, and the scene when the engine is
    YADE). Returns a :class:`RunResult`.
    """
    spec.validate()
    engine = engines.get(spec.engine)
    if engine.check is not None:
        engine.check(spec, monitors)
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    if timeout_s is not None and not (timeout_s > 0):
        raise ValueError(f"timeout_s must be positive, got {timeout_s!r}")
    check_retries(crash_retries)
    repo_root = Path(repo_root) if repo_root else REPO_ROOT
    params = spec.to_params(repo_root)
    usable_dir(out_dir, "out_dir")   # links followed; a broken link, a loop, a name too long: one line
    run_dir = Path(out_dir).resolve()
    extra = tuple(m["config_file"] for m in monitors)
    claim(run_dir, "out_dir", force=force, extra=extra, keep_check=False)
    if not force and is_kept(run_dir):
        return _kept(spec, run_dir)
    if kinds.get(spec.kind).settled_bed:   # the settled-bed cache: one line before anything is written
        usable_dir(bed_cache_dir if bed_cache_dir is not None else default_cache_dir(),
                   "bed cache" if bed_cache_dir is not None else "bed cache (ROCKFRAG_BED_CACHE or ~/.cache/rockfrag/beds)")
    command = engine.command(engine.input_name, threads, yade_cmd)
    if shutil.which(command[0]) is None:
        raise ValueError(f"{'yade_cmd' if command[0] == yade_cmd else 'the engine program'} {command[0]!r} is not on "
                         "PATH: install it (YADE: bash .ci/setup, or apt-get install yade) or put its directory on PATH")
    run_dir.mkdir(parents=True, exist_ok=True)
    _clear(run_dir, our_entries(run_dir, extra))

    info = {"status": "running", "scene": spec.kind, "spec": spec.to_dict(), "seed": int(spec.seed),
            "threads": threads, "rockfrag_version": __version__, "git_commit": git_commit(repo_root),
            "host": platform.node(), "pid": os.getpid(), "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "exit_code": None, "command": command, "engine": engine.name}
    if extra:
        info["monitor_files"] = list(extra)
    t0 = time.time()
    write_run_json(run_dir, info)
    try:
        return _prepare_and_run(spec, run_dir, params, info, t0, timeout_s, progress, yade_cmd, bed_cache_dir,
                                repo_root, crash_retries, monitors, threads)
    except BaseException as exc:   # an interrupt or an error after run.json said "running": never leave it so
        _interrupted(run_dir, info, t0, exc)
        raise


def _engine(info: dict):
    """The engine a run.json names (YADE for a record from before the field)."""
    try:
        return engines.get(info.get("engine", engines.YADE.name))
    except ValueError:
        return engines.YADE


def _same_spec(old: dict | None, spec) -> bool:
    """Whether a run.json's ``spec`` is ``spec``. A field it lacks, added since, had the value of
    ``identity.LATER_FIELDS`` (no coarser base, one tile, YADE), whatever its default is now; a default that
    resolves to a value (the base's grain) is that value."""
    if not isinstance(old, dict):
        return False
    fields = {f.name for f in dataclasses.fields(spec)}
    old = {**{k: v for k, v in LATER_FIELDS.items() if k in fields}, **old}
    try:
        return spec_identity(scene_from_dict(old)) == spec_identity(spec)
    except (ValueError, TypeError):
        return False


def _kept(spec, run_dir: Path) -> RunResult:
    """The completed run in ``run_dir``, kept: skipped when it has ``spec``'s inputs and its outputs
    match their record; else ValueError saying why it is not replaced."""
    old = read_run_json(run_dir)
    if old is None:
        raise ValueError(f"out_dir {str(run_dir)!r} holds a completed run whose run.json cannot be read; use force "
                         "(--force) to run it again or choose another directory")
    if not _same_spec(old.get("spec"), spec):
        raise ValueError(f"out_dir {str(run_dir)!r} holds a completed run with different inputs; "
                         "use force (--force) to overwrite it or choose another directory")
    bad = check_outputs(run_dir)
    if bad:
        raise ValueError(f"out_dir {str(run_dir)!r} holds a completed run whose outputs do not match its "
                         f"completion record: {run_dir / bad}; use force (--force) to run it again")
    return RunResult("skipped", run_dir, old.get("exit_code"), 0.0, "already completed (use force to re-run)",
                     old.get("steps"), old.get("sim_time_s"), old)


def _interrupted(run_dir: Path, info: dict, t0: float, exc: BaseException) -> None:
    """Record in run.json that the run did not end: "interrupted" by a signal (Ctrl-C, SIGTERM,
    SIGHUP), or "failed" with ``exc`` (a full disk, say)."""
    info = dict(info)
    info.update(status="interrupted" if isinstance(exc, KeyboardInterrupt) else "failed", wall_s=time.time() - t0, finished_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                message=(str(exc) or type(exc).__name__) if isinstance(exc, KeyboardInterrupt)
                else f"{type(exc).__name__}: {exc}")
    try:
        write_run_json(run_dir, info)
    except (OSError, ValueError):   # a full disk: the exception on its way says more than this record could
        pass


def _prepare_and_run(spec, run_dir: Path, params: dict, info: dict, t0: float, timeout_s, progress, yade_cmd,
                     bed_cache_dir, repo_root, crash_retries: int, monitors, threads: int) -> RunResult:
    """The run once run.json says "running": its inputs, then the engine (relaunched after a crash, ``run.retry``)."""
    env = engines.get(spec.engine).env(threads)
    try:
        bed = prepare_run_dir(spec, run_dir, params, bed_cache_dir=bed_cache_dir, yade_cmd=yade_cmd,
                              progress=progress, repo_root=repo_root, env=yade_env(threads), monitors=monitors)
    except RuntimeError as exc:
        return _finish(run_dir, info, t0, None, f"bed settling failed: {exc}")
    if bed is not None:
        info["bed"] = bed
    write_run_json(run_dir, info)

    crashes = []
    while True:
        res = launch(info["command"], run_dir, run_dir / LOG_TXT, env=env, timeout_s=timeout_s, progress=progress)
        rc, timed_out = res.exit_code, res.timed_out
        if not relaunch_scene(res, len(crashes), crash_retries):
            break
        kept = run_dir / f"log.crash-{len(crashes) + 1}.txt"
        os.replace(run_dir / LOG_TXT, kept)
        crashes.append({"exit_code": rc, "log": kept.name})
        info["crashes"] = crashes
        write_run_json(run_dir, info)
        if progress:
            progress(f"YADE died on signal {-rc}; relaunching ({len(crashes)}/{crash_retries})")
        _clear(run_dir, SCENE_OUTPUTS)
    message = ""
    if timed_out:
        message = f"timed out after {timeout_s} s (killed)"
    return _finish(run_dir, info, t0, rc, message)


def _finish(run_dir: Path, info: dict, t0: float, rc, message: str) -> RunResult:
    marker = run_dir / COMPLETION_MARKER
    failed = run_dir / FAILURE_MARKER
    info = dict(info)
    info["exit_code"] = rc
    info["wall_s"] = time.time() - t0
    info["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    done = read_marker(run_dir) or {}   # absent, not JSON or not a JSON object: no marker
    bad = check_recorded_outputs(run_dir, done) if rc == 0 and done.get("status") == "completed" else None
    if bad and not message:
        message = f"invalid output: {bad}"
    if rc == 0 and done.get("status") == "completed" and not message:
        status, message = "completed", "completed"
        if done.get("cut"):      # finished cleanly, but the time guard stopped it (yade_scripts/run_end.py)
            status = "cut"
            message = (f"cut: still going at the time guard max_time_s = {done.get('sim_time_s', float('nan')):.4g} s "
                       f"(not at rest; {done.get('summary', {}).get('end_counts')})")
    elif rc is not None and -rc in STOP_SIGNALS and not message:   # killed from outside (a stopped sweep):
        status = "interrupted"                                     # it did not end, and may run again
        message = f"{_engine(info).title} was stopped by {signal.Signals(-rc).name} from outside this run"
        if marker.is_file():
            marker.unlink()
    else:
        status = "failed"
        if not message:
            if failed.is_file():
                try:
                    err = json.loads(failed.read_text())
                    message = str(err.get("error", "scene failed")) if isinstance(err, dict) else "scene failed"
                except (OSError, ValueError):
                    message = "scene failed (unreadable failed.json)"
            elif rc == 0:
                message = f"{_engine(info).title} exited with code 0 but the scene wrote no completion marker"
            else:
                message = f"{_engine(info).title} exited with code {rc}"
                detail = _engine(info).failure_detail
                err = detail(run_dir) if detail is not None else None
                if err:
                    message += f": {err}"
        if marker.is_file():   # never leave a marker that looks valid on a failed run
            marker.unlink()
    info["status"] = status
    info["message"] = message
    for key in ("steps", "sim_time_s", "dt_s", "versions", "summary", "timestep", "loop", "cpu_s"):
        if key in done:
            info[key] = done[key]
    if isinstance(done.get("versions"), dict):
        eng = _engine(info).name
        info["engine_version"] = done["versions"].get(eng)
        if eng == engines.YADE.name:
            info["yade_version"] = done["versions"].get("yade")
            info["numpy_version_in_yade"] = done["versions"].get("numpy")
        else:
            info["numpy_version_in_engine"] = done["versions"].get("numpy")
    if "threads" in done:
        info["threads_in_yade"] = done["threads"]
    write_run_json(run_dir, info)
    return RunResult(status, run_dir, rc, info["wall_s"], message, info.get("steps"), info.get("sim_time_s"), info)
