"""Run-time glue of a generated scene.py (runs inside YADE).

* :func:`load_params` reads ``params.json`` (written by the host).
* :class:`Progress` prints ``rockfrag-progress: ...`` lines (the host streams them).
* :func:`check_state` is the stability guard: NaN/inf state or a rock body faster than
  ``guard_speed_factor`` times the scene's impact speed stops the run with a message
  naming the check (raised as :class:`SceneFailure`); so does a check a scene's part added
  (:func:`add_guard`: the breakage callback's energy check of each replacement), and a run
  whose energy budget does not close fails at :func:`write_completion` (:func:`check_budget`).
* :func:`execute` runs the scene's ``main()``; on success ``main`` writes the completion
  marker ``completed.json`` (:func:`write_completion`); on any exception ``failed.json``
  is written with the traceback and YADE exits with code 1. The host trusts neither the
  exit code alone nor a marker alone: it wants exit code 0 and ``completed.json``.
* :func:`execute` also makes the run repeatable (same inputs, same bytes out; docs/scenes.md,
  "Repeatability"): YADE must run with glibc's per-thread malloc cache off
  (:data:`MALLOC_TUNABLE`; the host's launcher sets it, a scene started by hand restarts
  itself once with it), and Python's automatic garbage collection is off while ``main()``
  runs (its timing follows every thread's allocations, YADE's server threads included).
"""
from __future__ import annotations

import gc
import json
import math
import os
import platform
import sys
import time
import traceback

import numpy
import yade

from . import output_record
from .outputs import write_json_atomic


#: glibc tunable YADE runs with. Measured: without it, runs matched up to the first breakage
#: and diverged after it, in the step thread's polyhedron contacts, whose CGAL hulls follow
#: memory addresses (yade_scripts/polyhedron_body.py). The likely path: a freed block goes to
#: the freeing thread's cache and is reused there, so blocks made by the main thread (whose
#: history depends on the ports YADE found busy, the environment, the hash seed) end up under
#: the step thread's hulls. The host's workflows/runner.py sets the same value.
MALLOC_TUNABLE = "glibc.malloc.tcache_count=0"


def malloc_cache_off() -> bool:
    """True if this process runs with :data:`MALLOC_TUNABLE` (read by glibc at start-up only)."""
    return MALLOC_TUNABLE in os.environ.get("GLIBC_TUNABLES", "").split(":")


def restart_with_repeatable_malloc() -> None:
    """Re-execute this YADE process with :data:`MALLOC_TUNABLE` added to GLIBC_TUNABLES (once).

    Nothing happens if it is already set, or if this process is already such a restart, or
    if the script YADE started cannot be found from the current directory (a driver that
    changed directory, e.g. rockfrag's yade-batch driver, restarts itself before that): the
    run then goes on, and completed.json records ``malloc_cache_off: false``.
    """
    if malloc_cache_off() or os.environ.get("ROCKFRAG_MALLOC_RESTART"):
        return
    script = (getattr(yade.runtime, "argv", None) or [""])[0]
    if not os.path.isfile(script):
        print(f"rockfrag: GLIBC_TUNABLES lacks {MALLOC_TUNABLE} and YADE's script {script!r} is not in the "
              "current directory, so no restart: this run is not guaranteed repeatable (docs/scenes.md)", flush=True)
        return
    env = dict(os.environ, ROCKFRAG_MALLOC_RESTART="1",
               GLIBC_TUNABLES=":".join(t for t in (os.environ.get("GLIBC_TUNABLES"), MALLOC_TUNABLE) if t))
    print(f"rockfrag: restarting YADE with GLIBC_TUNABLES={env['GLIBC_TUNABLES']} (repeatable runs, "
          "docs/scenes.md)", flush=True)
    sys.stderr.flush()
    try:
        tmp_dir = os.path.dirname(yade.O.tmpFilename())   # YADE's per-process scratch directory
        if os.path.basename(tmp_dir).startswith("yade-"):
            import shutil
            shutil.rmtree(tmp_dir, ignore_errors=True)
    except Exception:   # noqa: BLE001 - scratch clean-up only
        pass
    os.execve(sys.executable, sys.orig_argv, env)


class SceneFailure(RuntimeError):
    """A guard inside the scene stopped the run (message names the check)."""


def describe(exc: BaseException) -> str:
    """One string with the exception and its traceback (safe to carry out of YADE's step thread)."""
    return f"{type(exc).__name__}: {exc}\n" + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))


def fail_from_step(text: str) -> None:
    """Re-raise, in the main thread, a failure that :func:`describe` caught in the step loop:
    the full text goes to the log, the first line becomes the SceneFailure message."""
    print(text, file=sys.stderr, flush=True)
    first = text.splitlines()[0] if text else "unknown failure in the step loop"
    raise SceneFailure(first.split(": ", 1)[1] if first.startswith("SceneFailure: ") else first)


def load_params(path: str = "params.json") -> dict:
    """The params of the run; their digest is remembered for the completion record."""
    with open(path, "rb") as fh:
        data = fh.read()
    output_record.remember_read(path, data)
    return json.loads(data.decode("utf-8"))


def versions() -> dict:
    """Versions seen inside YADE."""
    try:
        import scipy
        scipy_v = scipy.__version__
    except Exception:  # pragma: no cover
        scipy_v = None
    from yade import config
    return {"yade": config.version, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy_v}


class Progress:
    """Prints a progress line at most every ``every_s`` seconds of wall time."""

    def __init__(self, every_s: float = 5.0, t_end_s: float | None = None):
        self.every_s = every_s
        self.t_end_s = t_end_s
        self.t0 = time.time()
        self.last = -math.inf

    def __call__(self, O, extra: str = "", force: bool = False) -> None:
        now = time.time()
        if not force and now - self.last < self.every_s:
            return
        self.last = now
        frac = f" frac={min(O.time / self.t_end_s, 1.0):.3f}" if self.t_end_s else ""
        print(f"rockfrag-progress: step={O.iter} t_s={O.time:.6g}{frac} wall_s={now - self.t0:.1f} {extra}".rstrip(),
              flush=True)


#: name -> callable raising SceneFailure: checks the scene's parts add to :func:`check_state` (one per
#: name, so a later scene in the same process replaces an earlier one's)
GUARDS: dict = {}


def add_guard(name: str, check) -> None:
    """Have :func:`check_state` call ``check()`` too (it raises SceneFailure naming what failed)."""
    GUARDS[name] = check


def check_state(O, registry, params: dict) -> None:
    """Raise SceneFailure if a rock body's state is not finite or is faster than the guard allows, or
    if a check in :data:`GUARDS` fails (the breakage callback's energy check of each replacement)."""
    for check in GUARDS.values():
        check()
    v_guard = params["guards"]["speed_factor"] * max(params.get("impact_velocity_m_per_s", 0.0), 1.0)
    for i in registry.ids():
        s = O.bodies[i].state
        vals = (s.pos[0], s.pos[1], s.pos[2], s.vel[0], s.vel[1], s.vel[2], s.angVel[0], s.angVel[1], s.angVel[2])
        if not all(math.isfinite(x) for x in vals):
            raise SceneFailure(f"guard finite_state: rock body {i} has a non-finite position or velocity at step {O.iter}")
        sp = s.vel.norm()
        if sp > v_guard:
            raise SceneFailure(f"guard max_speed: rock body {i} moves at {sp:.4g} m/s > {v_guard:.4g} m/s "
                               f"({params['guards']['speed_factor']} x impact speed) at step {O.iter}")


#: largest |residual| of a run's energy budget (outputs.energy_budget), as a fraction of the block's
#: initial kinetic energy, for the run to count as completed: the 46 runs of docs/results/quick have
#: -2.4 % to +1.2 %; a run whose contacts made energy had -192 % (docs/scenes.md, "Energy budget")
BUDGET_RESIDUAL_FRACTION = 0.05


def check_budget(summary: dict) -> None:
    """Raise SceneFailure if the run's energy budget does not close within :data:`BUDGET_RESIDUAL_FRACTION`."""
    budget = (summary or {}).get("energy_budget") or {}
    e0 = budget.get("initial_kinetic_j")
    if e0 and abs(budget["residual_j"]) > BUDGET_RESIDUAL_FRACTION * e0:
        raise SceneFailure(f"guard energy_budget: the run's energy budget leaves {budget['residual_j']:.4g} J unaccounted, "
                           f"{budget['residual_j'] / e0:+.3g} of the block's initial kinetic energy "
                           f"(bound {BUDGET_RESIDUAL_FRACTION:g})")


def write_completion(params: dict, t_wall0: float, extra: dict | None = None, O=None) -> None:
    """Write the completion marker ``completed.json`` (last file a successful scene writes), with
    the record of the tables written before it (``outputs``: sha256, bytes, rows, mass), of the
    inputs the run read (``inputs``: params.json, scene.py, bed.npz; ``params``: the params it
    loaded) and the rock mass balance (``mass_balance``) of :mod:`yade_scripts.output_record`.
    A run whose energy budget does not close (:func:`check_budget`) fails instead."""
    check_budget((extra or {}).get("summary"))
    O = O or yade.O
    d = {"status": "completed", "steps": O.iter, "sim_time_s": O.time, "dt_s": O.dt,
         "wall_s": time.time() - t_wall0, "cpu_s": time.process_time(), "threads": O.numThreads, "seed": params["seed"],
         "versions": versions(), "malloc_cache_off": malloc_cache_off()}
    d.update(extra or {})
    summary = d.get("summary") or {}
    d["end_reason"] = summary.get("end_reason")
    d["cut"] = bool(summary.get("cut", False))     # stopped by the time guard, not by physics (run_end.py)
    d["outputs"] = output_record.outputs_record(".")
    d["inputs"] = output_record.inputs_record(".")
    d["params"] = output_record.params_read(".") or params
    d["mass_balance"] = output_record.mass_balance(d["outputs"], params, ".")
    write_json_atomic("completed.json", d)


def execute(main) -> None:
    """Run ``main()`` repeatably (module doc); on an exception write failed.json and exit YADE with code 1."""
    restart_with_repeatable_malloc()
    for stale in ("completed.json", "failed.json"):
        if os.path.exists(stale):
            os.remove(stale)
    try:
        gc.disable()   # measured: 388 cyclic objects left after 1751 steps with 3 breakages
        try:
            main()
        finally:
            gc.enable()
    except BaseException as exc:  # noqa: BLE001 - every failure must be recorded
        tb = traceback.format_exc()
        print(tb, file=sys.stderr, flush=True)
        try:
            write_json_atomic("failed.json", {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                                              "traceback": tb, "steps": yade.O.iter, "sim_time_s": yade.O.time})
        finally:
            sys.stdout.flush()
            os._exit(1)
