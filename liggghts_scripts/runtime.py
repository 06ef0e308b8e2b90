"""Run-time glue of a LIGGGHTS scene.py: parameters, progress, guards, completion and failure markers.

The same contract as yade_scripts/runtime.py (docs/architecture.md, "Run directory"): a scene's
``main()`` writes its tables and last ``completed.json``, with the record of its tables
(``yade_scripts.output_record``: sha256, rows, mass) and the rock mass balance; any exception
writes ``failed.json`` with the traceback and exits with code 1. A LIGGGHTS error ends the
process inside the library (exit code 1, no failed.json): the host records the run as failed with
its log. Under MPI only rank 0 writes files.
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
import traceback

import numpy

from yade_scripts import output_record

from .engine import condense_screen, mpi_rank_size, version_string
from .outputs import write_json_atomic


class SceneFailure(RuntimeError):
    """A guard inside the scene stopped the run (message names the check)."""


def load_params(path: str = "params.json") -> dict:
    """The params of the run; their digest is remembered for the completion record."""
    with open(path, "rb") as fh:
        data = fh.read()
    output_record.remember_read(path, data)
    return json.loads(data.decode("utf-8"))


def versions() -> dict:
    try:
        import scipy
        scipy_v = scipy.__version__
    except Exception:  # pragma: no cover
        scipy_v = None
    return {"liggghts": version_string(), "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy_v, "mpi_processes": mpi_rank_size()[1]}


class Progress:
    """Prints ``rockfrag-progress:`` lines (the host streams them) at most every ``every_s`` s of wall time."""

    def __init__(self, every_s: float = 5.0, t_end_s: float | None = None):
        self.every_s = every_s
        self.t_end_s = t_end_s
        self.t0 = time.time()
        self.last = -math.inf
        self.quiet = mpi_rank_size()[0] != 0

    def __call__(self, step: int, time_s: float, extra: str = "", force: bool = False) -> None:
        now = time.time()
        if self.quiet or (not force and now - self.last < self.every_s):
            return
        self.last = now
        frac = f" frac={min(time_s / self.t_end_s, 1.0):.3f}" if self.t_end_s else ""
        print(f"rockfrag-progress: step={step} t_s={time_s:.6g}{frac} wall_s={now - self.t0:.1f} {extra}".rstrip(),
              flush=True)


def check_state(state, registry, params: dict, step: int) -> None:
    """SceneFailure if a rock body's state is not finite or it is faster than the guard allows."""
    v_guard = params["guards"]["speed_factor"] * max(params.get("impact_velocity_m_per_s", 0.0), 1.0)
    for bid in registry.ids():
        r = state.row(bid)
        vals = numpy.concatenate([state["x"][r], state["v"][r], state["w"][r]])
        if not numpy.all(numpy.isfinite(vals)):
            raise SceneFailure(f"guard finite_state: rock body {bid} has a non-finite position or velocity at step {step}")
        sp = float(numpy.linalg.norm(state["v"][r]))
        if sp > v_guard:
            raise SceneFailure(f"guard max_speed: rock body {bid} moves at {sp:.4g} m/s > {v_guard:.4g} m/s "
                               f"({params['guards']['speed_factor']} x impact speed) at step {step}")


def write_completion(params: dict, t_wall0: float, steps: int, sim_time_s: float, dt_s: float,
                     extra: dict | None = None) -> None:
    """``completed.json``: the last file of a run (module doc): the record of its tables and of the
    inputs it read (params.json, scene.py, bed.npz), the params it loaded, the mass balance."""
    if mpi_rank_size()[0] != 0:
        return
    d = {"status": "completed", "steps": int(steps), "sim_time_s": float(sim_time_s), "dt_s": float(dt_s),
         "wall_s": time.time() - t_wall0, "cpu_s": time.process_time(), "threads": 1, "seed": params["seed"],
         "versions": versions(), "engine": "liggghts"}
    d.update(extra or {})
    d["outputs"] = output_record.outputs_record(".")
    d["inputs"] = output_record.inputs_record(".")
    d["params"] = output_record.params_read(".") or params
    d["mass_balance"] = output_record.mass_balance(d["outputs"], params, ".")
    write_json_atomic("completed.json", d)


def execute(main) -> None:
    """Run ``main()``; on an exception write failed.json and exit with code 1."""
    rank = mpi_rank_size()[0]
    if rank == 0:
        for stale in ("completed.json", "failed.json"):
            if os.path.exists(stale):
                os.remove(stale)
    try:
        main()
    except BaseException as exc:  # noqa: BLE001 - every failure must be recorded
        tb = traceback.format_exc()
        print(tb, file=sys.stderr, flush=True)
        try:
            if rank == 0:
                write_json_atomic("failed.json", {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                                                  "traceback": tb, "engine": "liggghts"})
        finally:
            sys.stdout.flush()
            os._exit(1)
    if rank == 0:
        condense_screen()
    sys.stdout.flush()
