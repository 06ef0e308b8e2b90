"""SIGTERM and SIGHUP as an exception in the main thread, so that every command stops the way
Ctrl-C stops it: the launcher kills the engine's process group, the runner marks its run
"interrupted" in run.json, and the command exits with one line (``cli/main.py``).

:class:`Interrupted` is a KeyboardInterrupt, so every ``except BaseException`` clean-up already
written for Ctrl-C (the launcher, the sweep driver) runs for these signals too.
"""
from __future__ import annotations

import contextlib
import signal
import threading

#: the signals turned into :class:`Interrupted` (SIGINT is Python's KeyboardInterrupt already)
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """The process got SIGTERM or SIGHUP (``signum``)."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        super().__init__(f"stopped by {signal.Signals(self.signum).name}")


def _raise(signum, frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def stop_on_signals(signals=STOP_SIGNALS):
    """Within the block, the ``signals`` raise :class:`Interrupted` in the main thread (outside the
    main thread nothing changes: Python delivers signals to it only)."""
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in signals:
            old[sig] = signal.signal(sig, _raise)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
