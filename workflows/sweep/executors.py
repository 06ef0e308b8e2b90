"""Where sweep points run: a local pool (default) or a Dask distributed cluster.

Both executors run a task function on task dicts: for a sweep
:func:`workflows.sweep.driver.run_point`, which starts one single-threaded YADE
process (``-j1``) through ``workflows.run.runner.run_scene``; for a calibration
campaign ``workflows.run.campaign.run_chunk``. A worker only waits for its YADE process, so
the local pool is a pool of threads: ``workers`` threads keep ``workers``
YADE processes busy, one per core by default (``os.cpu_count()``). Parallelism
comes from running scenes side by side, not from YADE's OpenMP threads (``-j2``
halves throughput on a busy machine; docs/sweeps.md).

:class:`DaskExecutor` sends the same tasks to a Dask scheduler (``--scheduler
ADDRESS``, e.g. one started by dask-jobqueue on SLURM/PBS, see docs/sweeps.md)
or to a :class:`distributed.LocalCluster` of ``n`` single-threaded worker
processes (``--dask-local N``). A point's result depends only on its spec and
seed, so the run directories are the same whichever executor ran them.
"""
from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from typing import Iterable, Iterator


def kill_descendants() -> int:
    """SIGKILL every descendant process of this one (YADE runs, Dask workers); return how many."""
    import psutil  # a dependency of distributed

    try:
        kids = psutil.Process().children(recursive=True)
    except psutil.Error:
        return 0
    own = os.getpgrp()
    for k in kids:
        try:
            pgid = os.getpgid(k.pid)
            if pgid != own and pgid > 1:
                os.killpg(pgid, signal.SIGKILL)
            else:
                k.kill()
        except (ProcessLookupError, PermissionError, psutil.Error):
            pass
    # wait until they are dead, without reaping them (psutil.wait_procs would: a killed YADE's own Popen
    # then finds no child to wait for and reports exit code 0, and its run is booked "failed", not "interrupted")
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.05)
    return len(kids)


def _alive(proc) -> bool:
    import psutil

    try:
        return proc.status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


#: how often the local pool's wait wakes to let the main thread run a signal handler (s). Python runs
#: handlers in the main thread only, between bytecodes; a signal the kernel hands to another thread (a
#: worker reading its YADE process's output) does not wake a main thread blocked in a lock wait, which
#: then stopped only when a run finished (a stopped study went on for 8 min; twice in CI a SIGTERM took
#: effect only after the run in flight had completed). tests/host/test_executor_stop.py
WAKE_S = 0.25


class LocalExecutor:
    """Run points on this machine, ``workers`` at a time (default: one per core)."""

    kind = "local"

    def __init__(self, workers: int | None = None):
        if workers is None:
            workers = os.cpu_count() or 1
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        self.stop_event = threading.Event()
        self._pool: ThreadPoolExecutor | None = None
        self._inflight: set = set()

    @property
    def n_slots(self) -> int:
        return self.workers

    def describe(self) -> str:
        return f"local, {self.workers} worker(s), one single-threaded YADE process each"

    def run(self, tasks: Iterable[dict], sweep_dir: str, task_fn) -> Iterator[dict]:
        """Yield ``task_fn(task, sweep_dir, stop_event)`` of each task as it finishes (completion order)."""
        tasks = list(tasks)
        self._pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="rockfrag-sweep")
        self._inflight = pending = set()
        it = iter(tasks)
        try:
            # keep exactly `workers` tasks in flight so that an abort leaves no queue behind
            for _ in range(self.workers):
                t = next(it, None)
                if t is None:
                    break
                pending.add(self._pool.submit(task_fn, t, str(sweep_dir), self.stop_event))
            while pending:
                done, _ = wait(pending, timeout=WAKE_S, return_when=FIRST_COMPLETED)
                for f in done:
                    pending.discard(f)
                    yield f.result()
                    t = next(it, None)
                    if t is not None and not self.stop_event.is_set():
                        pending.add(self._pool.submit(task_fn, t, str(sweep_dir), self.stop_event))
        except BaseException:
            self.abort()
            raise
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Stop now: mark the in-flight points interrupted and kill their YADE processes.

        The stop flag is set first, so a worker whose YADE process dies from
        the kill leaves its lock file behind (the next sweep sees the point as
        interrupted and re-runs it). Killing repeats until every in-flight
        task has returned, in case one was just starting its YADE process.
        """
        self.stop_event.set()
        deadline = time.monotonic() + 60.0
        while True:
            kill_descendants()
            if all(f.done() for f in self._inflight) or time.monotonic() > deadline:
                break
            time.sleep(0.2)

    def close(self) -> None:
        pass


class DaskExecutor:
    """Run points on a Dask distributed cluster.

    ``scheduler``: address of a running scheduler (``tcp://host:8786``), e.g.
    from dask-jobqueue's ``SLURMCluster``/``PBSCluster``; the workers must
    see the sweep directory at the same path (a shared filesystem) and have
    rockfrag and YADE installed. ``local_workers``: start a
    :class:`distributed.LocalCluster` of that many single-threaded worker
    processes instead.
    """

    kind = "dask"

    def __init__(self, scheduler: str | None = None, local_workers: int | None = None):
        from dask.distributed import Client, LocalCluster

        if (scheduler is None) == (local_workers is None):
            raise ValueError("DaskExecutor: give exactly one of scheduler (an address) or local_workers (a count)")
        self.cluster = None
        if scheduler is not None:
            check_scheduler_address(scheduler)
            self.address = scheduler
            try:
                self.client = Client(scheduler, timeout="30s")
            except (OSError, TimeoutError) as exc:   # nobody there: the option, not a traceback
                raise ValueError(f"--scheduler {scheduler!r}: no Dask scheduler answered ({type(exc).__name__}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else 'no reply'})") from None
        else:
            if not isinstance(local_workers, int) or isinstance(local_workers, bool) or local_workers < 1:
                raise ValueError(f"local_workers must be an integer >= 1, got {local_workers!r}")
            self.cluster = LocalCluster(n_workers=local_workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=40)
            self.client = Client(self.cluster)
            self.address = self.cluster.scheduler_address
        self._futures = []

    @property
    def n_slots(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def describe(self) -> str:
        where = "LocalCluster" if self.cluster is not None else "scheduler"
        return f"dask {where} {self.address}, {self.n_slots} worker thread(s)"

    def run(self, tasks: Iterable[dict], sweep_dir: str, task_fn) -> Iterator[dict]:
        """Yield ``task_fn(task, sweep_dir, None)`` of each task as it finishes (``task_fn`` must be
        importable on the workers: a module-level function)."""
        from dask.distributed import as_completed

        self._futures = [
            self.client.submit(task_fn, t, str(sweep_dir), None, key=f"rockfrag-{t['name']}", pure=False)
            for t in tasks
        ]
        for fut in as_completed(self._futures):
            try:
                yield fut.result()
            except Exception as exc:  # the worker died (e.g. killed by the batch system)
                name = fut.key.removeprefix("rockfrag-") if isinstance(fut.key, str) else str(fut.key)
                yield {"name": name, "status": "failed", "message": f"dask task lost: {type(exc).__name__}: {exc}"}

    def abort(self) -> None:
        try:
            self.client.cancel(self._futures, force=True)
        except Exception:
            pass
        if self.cluster is not None:  # our own worker processes and their YADE children
            kill_descendants()
        self.close()

    def close(self) -> None:
        try:
            self.client.close()
        except Exception:
            pass
        if self.cluster is not None:
            try:
                self.cluster.close()
            except Exception:
                pass


def check_scheduler_address(address) -> None:
    """ValueError naming --scheduler unless ``address`` is a Dask address: [SCHEME://]HOST:PORT with a
    scheme Dask knows (tcp, tls, ws, wss, ucx, inproc)."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends

    if not isinstance(address, str) or not address.strip():
        raise ValueError(f"--scheduler must be an address like tcp://host:8786, got {address!r}")
    try:
        scheme, loc = parse_address(address)
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r} (Dask knows {', '.join(sorted(backends))})")
        if scheme != "inproc":
            parse_host_port(loc)
    except ValueError as exc:
        raise ValueError(f"--scheduler {address!r} is not a Dask scheduler address like tcp://host:8786: {exc}") from None


def make_executor(workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None):
    """The executor the CLI options ask for (``--workers``, ``--scheduler``, ``--dask-local``)."""
    if scheduler is not None and dask_local is not None:
        raise ValueError("give either --scheduler or --dask-local, not both")
    if scheduler is not None or dask_local is not None:
        if workers is not None:
            raise ValueError("--workers applies to local execution; with Dask the cluster's workers decide")
        return DaskExecutor(scheduler=scheduler, local_workers=dask_local)
    return LocalExecutor(workers)
