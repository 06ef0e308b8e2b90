"""The one launcher of YADE processes: every ``yade`` the host starts goes through :func:`launch`.

A launch runs in its own process group (killed as a whole), copies YADE's output into a
log, hands the scene's ``rockfrag-progress:`` lines to a callback, and kills the group on
a wall-time limit or when the output has been silent too long (a hung trial). Relaunch
policies (crash retries, resume) belong to the callers: a launch is one attempt.
"""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

#: signals on which YADE 2023.02a dies at random (heap corruption in its CGAL polyhedra
#: intersection: "malloc(): unaligned fastbin chunk detected"; docs/scenes.md)
CRASH_SIGNALS = (signal.SIGABRT, signal.SIGSEGV)
#: prefix of the progress lines the scenes print (yade_scripts/runtime.py)
PROGRESS_PREFIX = "rockfrag-progress:"


def yade_env(threads: int = 1) -> dict:
    """Environment for YADE: no host-venv Python paths, OpenMP threads fixed."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["OMP_NUM_THREADS"] = str(threads)
    return env


def yade_command(script: str, threads: int = 1, yade_cmd: str = "yade") -> list[str]:
    """``yade -j<threads> -x -n <script>``: batch mode, no GUI, exit at the end."""
    return [yade_cmd, f"-j{threads}", "-x", "-n", str(script)]


@dataclass
class Launch:
    """Outcome of one :func:`launch`. ``exit_code`` is negative when a signal ended YADE."""

    exit_code: int | None
    timed_out: bool = False
    stalled: bool = False
    wall_s: float = 0.0

    @property
    def crashed(self) -> bool:
        """YADE died on one of :data:`CRASH_SIGNALS` (not killed by this launcher)."""
        return (not (self.timed_out or self.stalled) and self.exit_code is not None
                and -self.exit_code in CRASH_SIGNALS)


def launch(cmd, cwd, log_path, *, env: dict | None = None, timeout_s: float | None = None,
           stall_s: float | None = None, progress=None, append_log: bool = False) -> Launch:
    """Run ``cmd`` in ``cwd`` until it exits; its output goes to ``log_path``.

    ``timeout_s``: kill after that many seconds of wall time; ``stall_s``: kill when no
    output line came for that long; ``progress``: callable taking the text of each
    progress line. An exception in the caller's thread (e.g. KeyboardInterrupt) kills the
    process group before it propagates.
    """
    t0 = time.monotonic()
    last_line = [t0]
    killed = {"timeout": False, "stall": False}
    done = threading.Event()
    with open(log_path, "a" if append_log else "w") as log:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, errors="replace", bufsize=1, start_new_session=True)

        def kill_group():
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

        def watchdog():
            while not done.wait(0.5):
                now = time.monotonic()
                if timeout_s and now - t0 > timeout_s:
                    killed["timeout"] = True
                elif stall_s and now - last_line[0] > stall_s:
                    killed["stall"] = True
                else:
                    continue
                kill_group()
                return

        guard = threading.Thread(target=watchdog, daemon=True) if (timeout_s or stall_s) else None
        if guard:
            guard.start()
        try:
            for line in proc.stdout:
                last_line[0] = time.monotonic()
                log.write(line)
                if line.startswith(PROGRESS_PREFIX):
                    log.flush()
                    if progress:
                        progress(line[len(PROGRESS_PREFIX):].strip())
            rc = proc.wait()
        except BaseException:
            kill_group()
            proc.wait()
            raise
        finally:
            done.set()
            if guard:
                guard.join()
    return Launch(rc, killed["timeout"], killed["stall"], time.monotonic() - t0)


def log_tail(log_path, n_chars: int = 2000) -> str:
    """The last ``n_chars`` of a log (for error messages); empty when it cannot be read."""
    try:
        return Path(log_path).read_text(errors="replace")[-n_chars:]
    except OSError:
        return ""
