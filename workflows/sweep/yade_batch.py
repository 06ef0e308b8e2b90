"""Export a sweep for YADE's own batch runner, ``yade-batch``.

``rockfrag sweep SWEEP_FILE --out DIR --export-yade-batch TABLE`` writes

* ``TABLE``: a ``yade-batch`` parameter table, one line per point, whitespace
  separated, first line the column names. ``yade.utils.readParamsFromTable``
  evaluates every value as Python, so strings are quoted (``'limestone'``);
  the ``description`` column is the run name (yade-batch names its logs
  after it). Columns: description, run_dir (relative to the table's
  directory), scene, lithology, the two grid axes, seed, params_hash,
  timeout_s.
* ``rockfrag_yade_batch.py`` beside it: the driver script ``yade-batch``
  runs for each line (Debian's Python inside YADE, standard library only);
* ``DIR/runs/<name>/params.json`` and ``scene.py`` for every point not yet
  complete: the same files ``rockfrag sweep`` would write. A rockfall sweep
  needs its settled beds, so the export settles each distinct bed once
  (cached, as for any run): the run directories are prepared by
  ``workflows.run.runner.prepare_run_dir``, as for a run of ``rockfrag sweep``.

Then ``yade-batch -j $(nproc) --job-threads 1 TABLE rockfrag_yade_batch.py``
runs the sweep. The driver skips a completed run, runs the prepared
``scene.py`` in its run directory in the same YADE process, enforces
``timeout_s`` (checked between the scene's recording periods), and writes
``run.json`` like ``workflows.run.runner`` (plus ``"runner": "yade-batch"``),
so ``rockfrag sweep`` (resume) and ``rockfrag analyze`` treat the results as
their own. A job that dies leaves ``run.json`` saying failed.
"""
from __future__ import annotations

import os
from pathlib import Path

from .. import __version__
from ..core.atomic_io import write_text_atomic
from ..core.nodes import require_writable_target
from ..core.paths import REPO_ROOT
from ..run import rundir
from ..run.outdir import claim, our_entries
from ..run.runner import prepare_run_dir as prepare_inputs
from ..scene import kind as kinds
from . import state as st
from .sweepfile import Sweep

DRIVER_NAME = "rockfrag_yade_batch.py"

DRIVER = r'''# rockfrag driver for yade-batch (written by `rockfrag sweep --export-yade-batch`).
# Runs inside YADE (Debian's python3: standard library only). For each table line,
# yade-batch starts `yade -x THIS_SCRIPT` with YADE_BATCH=TABLE:LINE; this script
# runs the prepared scene.py of that line's run directory and writes its run.json.
#   yade-batch -j $(nproc) --job-threads 1 TABLE rockfrag_yade_batch.py
import json, os, platform, signal, sys, time
from yade import O, utils

utils.readParamsFromTable(noTableOk=False, unknownOk=True, description="", run_dir="", timeout_s=0.0)
from yade.params import table

TABLE_DIR = os.path.dirname(os.path.abspath(os.environ["YADE_BATCH"].split(":")[0]))
RUN_DIR = os.path.join(TABLE_DIR, table.run_dir)
# repeatable runs need glibc's per-thread malloc cache off (docs/scenes.md, yade_scripts/runtime.py)
if "glibc.malloc.tcache_count=0" not in os.environ.get("GLIBC_TUNABLES", "").split(":"):
    os.environ["GLIBC_TUNABLES"] = ":".join(filter(None, [os.environ.get("GLIBC_TUNABLES"),
                                                          "glibc.malloc.tcache_count=0"]))
    sys.stdout.flush()
    os.execv(sys.executable, sys.orig_argv)


def write_json_atomic(path, obj):
    tmp = path + ".tmp%d" % os.getpid()
    with open(tmp, "w") as fh:
        json.dump(obj, fh, indent=2, sort_keys=True, default=str)
        fh.write("\n")
    os.replace(tmp, path)


def read_json(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def now():
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


os.chdir(RUN_DIR)
old = read_json("run.json") or {}
if old.get("status") == "completed" and os.path.isfile("completed.json"):
    print("rockfrag: %s is already completed; nothing to do" % RUN_DIR, flush=True)
    sys.exit(0)
params = read_json("params.json")
if params is None or not os.path.isfile("scene.py"):
    raise SystemExit("rockfrag: %s lacks params.json or scene.py: export the sweep again" % RUN_DIR)
for stale in ("completed.json", "failed.json"):
    if os.path.exists(stale):
        os.remove(stale)
t0 = time.time()
info = {"status": "failed", "message": "yade-batch job did not finish (see its yade-batch log and failed.json)",
        "scene": params.get("scene"), "spec": params.get("spec"), "seed": params.get("seed"),
        "threads": O.numThreads, "rockfrag_version": params.get("rockfrag_version"), "host": platform.node(),
        "started_at": now(), "exit_code": None, "runner": "yade-batch",
        "command": ["yade-batch", os.environ["YADE_BATCH"]]}
write_json_atomic("run.json", info)  # rewritten below if the scene completes


def on_timeout(signum, frame):
    raise TimeoutError("timed out after %g s (yade-batch driver)" % table.timeout_s)


if table.timeout_s and table.timeout_s > 0:
    signal.signal(signal.SIGALRM, on_timeout)
    signal.setitimer(signal.ITIMER_REAL, float(table.timeout_s))
# the scene's runtime.execute() writes completed.json on success, failed.json and exit 1 on failure
# run in __main__'s namespace: the scene's PyRunner commands look their callables up there
import __main__
exec(compile(open("scene.py").read(), os.path.join(RUN_DIR, "scene.py"), "exec"), __main__.__dict__)
signal.setitimer(signal.ITIMER_REAL, 0)
done = read_json("completed.json") or {}
info["wall_s"] = time.time() - t0
info["finished_at"] = now()
if done.get("status") == "completed":
    info.update(status="completed", message="completed", exit_code=0)
    for key in ("steps", "sim_time_s", "dt_s", "versions", "summary", "timestep"):
        if key in done:
            info[key] = done[key]
    if "versions" in done:
        info["yade_version"] = done["versions"].get("yade")
        info["numpy_version_in_yade"] = done["versions"].get("numpy")
else:
    info["message"] = "the scene returned without writing completed.json"
write_json_atomic("run.json", info)
print("rockfrag: %s %s" % (RUN_DIR, info["status"]), flush=True)
'''


def _q(v) -> str:
    """A table value that ``eval`` turns back into ``v`` (no whitespace allowed in the table)."""
    if isinstance(v, str):
        if any(c.isspace() for c in v) or "'" in v or "#" in v:
            raise ValueError(f"cannot put {v!r} in a yade-batch table (whitespace, quote or #)")
        return f"'{v}'"
    if isinstance(v, bool):
        return "True" if v else "False"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    raise ValueError(f"cannot put {v!r} in a yade-batch table")


def table_text(sweep: Sweep, table_dir: Path, out_dir: Path) -> str:
    """The yade-batch table of ``sweep`` (run directories under ``out_dir``)."""
    axes = kinds.get(sweep.kind).axes
    cols = ["description", "run_dir", "scene", "lithology", *axes, "seed", "params_hash", "timeout_s"]
    rows = []
    for p in sweep.points():
        rel = os.path.relpath(st.runs_dir(out_dir) / p.name, table_dir)
        rows.append([p.name, _q(rel), _q(p.kind), _q(p.lithology), *(_q(float(p.axes[a])) for a in axes),
                     _q(int(p.seed)), _q(p.params_hash), _q(float(p.timeout_s or 0.0))])
    widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(cols)]
    fmt = lambda r: "  ".join(s.ljust(w) for s, w in zip(r, widths)).rstrip()  # noqa: E731
    head = [f"# yade-batch table of sweep {sweep.name!r} ({len(rows)} points), written by rockfrag {__version__}.",
            f"# Run: yade-batch -j $(nproc) --job-threads 1 {{this file}} {DRIVER_NAME}",
            "# Strings are quoted: yade.utils.readParamsFromTable evaluates each value as Python.",
            fmt(cols)]
    return "\n".join(head + [fmt(r) for r in rows]) + "\n"


def prepare_run_dir(point, run_dir: Path, bed_cache_dir=None) -> None:
    """Clear our files of ``run_dir`` and write params.json and scene.py (and bed.npz for a rockfall), as
    the runner does. A completed run there is kept (the driver skips it); a directory holding anything
    of anyone else's is refused (``run/outdir.claim``)."""
    if rundir.is_kept(run_dir):
        return
    claim(run_dir, "--out")
    run_dir.mkdir(parents=True, exist_ok=True)
    rundir.clear(run_dir, our_entries(run_dir))
    prepare_inputs(point.make_spec(), run_dir, bed_cache_dir=bed_cache_dir, repo_root=REPO_ROOT)


def export_yade_batch(sweep: Sweep, table_path, out_dir, bed_cache_dir=None) -> tuple[Path, Path]:
    """Write the table, the driver beside it, and prepare the run directories; return both paths."""
    table_path = Path(table_path).resolve()
    out_dir = Path(out_dir).resolve()
    if table_path.is_dir():
        raise ValueError(f"export_yade_batch: {str(table_path)!r} is a directory; give a file name")
    if table_path.suffix == ".py":
        raise ValueError(f"export_yade_batch: yade-batch needs a table name not ending in .py, got {str(table_path)!r}")
    for target in (table_path, table_path.parent / DRIVER_NAME, out_dir / "sweep.toml"):
        require_writable_target(target)   # before any run directory is prepared: only regular files replaced
    todo = []
    for p in sweep.points():
        state, _ = st.point_state(out_dir, p.name)
        if state == st.COMPLETED or state == st.RUNNING:
            continue  # never touch a completed run or one running now
        run_dir = st.runs_dir(out_dir) / p.name
        if not rundir.is_kept(run_dir):
            claim(run_dir, "--out")   # every directory checked before the first is written
        todo.append((p, run_dir))
    table_path.parent.mkdir(parents=True, exist_ok=True)
    for p, run_dir in todo:
        prepare_run_dir(p, run_dir, bed_cache_dir)
    if sweep.source_text:
        write_text_atomic(out_dir / "sweep.toml", sweep.source_text)
    write_text_atomic(table_path, table_text(sweep, table_path.parent, out_dir))
    driver = table_path.parent / DRIVER_NAME
    write_text_atomic(driver, DRIVER)
    return table_path, driver
