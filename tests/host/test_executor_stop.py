"""The local pool stops at a signal even when the kernel hands it to a worker thread.

Python runs signal handlers in the main thread only. A main thread blocked in a lock wait is woken
by a signal delivered to it, but not by one delivered to another thread (here forced by blocking
SIGTERM in the main thread after the worker started, as the kernel may choose any thread that does
not block it): the pool's wait must wake by itself, or the stop waits for the run in flight (a
stopped study went on for 8 minutes; twice in CI a sweep's SIGTERM took effect only after the run
in flight had completed).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

SCRIPT = textwrap.dedent("""\
    import signal, sys, threading, time
    from workflows.sweep.executors import LocalExecutor

    class Stop(Exception):
        pass

    def task(t, sweep_dir, stop_event):
        if t["n"] == 0:
            return t["n"]
        stop_event.wait(60)          # the run in flight: 60 s unless the pool is stopped
        return t["n"]

    def raise_stop(signum, frame):
        raise Stop()

    signal.signal(signal.SIGTERM, raise_stop)
    ex = LocalExecutor(workers=1)
    t0 = time.monotonic()
    try:
        for out in ex.run([{"n": 0}, {"n": 1}], ".", task):
            if out == 0:   # the worker thread exists; from now on only it can take the signal
                signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM])
                print("ready", flush=True)
    except Stop:
        print(f"stopped after {time.monotonic() - t0:.2f} s", flush=True)
        sys.exit(3)
    print("not stopped", flush=True)
    """)


def test_a_signal_taken_by_a_worker_thread_stops_the_pool_at_once(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[2])})
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.5)                 # the main thread is waiting on the run in flight
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out = proc.communicate(timeout=90)[0]
    took_s = time.monotonic() - t0
    assert proc.returncode == 3, out
    assert took_s < 5.0, (took_s, out)   # at once, not after the 60 s run in flight
