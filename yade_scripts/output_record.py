"""The record of a run's inputs and output tables that the completion marker carries (stdlib only, no yade).

:func:`outputs_record` reads back, after the scene has written them, the tables of
:data:`TABLES` found in the run directory and gives for each its sha256, its size in bytes,
its number of data rows (lines after the header) and, for :data:`MASS_TABLES`, the sum of
its ``mass_kg`` column (kg). :func:`mass_balance` sets the rock mass the run started with
against the mass it ends with (fragments plus fines). ``runtime.write_completion`` puts
both into ``completed.json``; the host recomputes them from the files
(``workflows/run/rundir.py``, the same rules) and refuses a run whose tables differ from
what the scene wrote, naming the file and line. The record is made here, by the side that
wrote the files, so that it holds for every way a scene is run (the host's launcher, the
yade-batch driver, a scene re-run by hand) and cannot bless a file damaged after the run.

:func:`inputs_record` does the same for the files the run read (:data:`INPUTS`: params.json,
scene.py, bed.npz): their sha256 and bytes, and a copy of the params the scene loaded, so that
the host refuses an analysis of a run whose params.json was edited after it, naming the field.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os

#: the tables a scene may write; each present one is recorded
TABLES = ("fragments.csv", "energy.csv", "fines.csv", "ledger.csv", "events.csv", "event_rules.csv", "families.csv",
          "breakage.json")
#: tables holding rock mass (a ``mass_kg`` column): their total is recorded
MASS_TABLES = ("fragments.csv", "fines.csv")
#: the inputs a run reads; each present one is recorded
INPUTS = ("params.json", "scene.py", "bed.npz")
#: what :func:`remember_read` saw: absolute path -> {sha256, bytes} of the file when it was read
_READ = {}
#: absolute path of a params.json -> the params parsed from it when it was read (a copy of its own)
_PARAMS = {}


def file_digest(data: bytes) -> dict:
    """sha256 and size of ``data``."""
    return {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}


def remember_read(path: str, data: bytes) -> None:
    """Note the digest of an input as it was read (``runtime.load_params``), so the record says
    what the run read even if the file changed while it ran; a JSON input is kept parsed too."""
    _READ[os.path.abspath(path)] = file_digest(data)
    if path.endswith(".json"):
        _PARAMS[os.path.abspath(path)] = json.loads(data.decode("utf-8"))


def params_read(run_dir: str = ".") -> dict | None:
    """The params loaded from ``run_dir``'s params.json (None when none was loaded)."""
    return _PARAMS.get(os.path.abspath(os.path.join(run_dir, "params.json")))


def inputs_record(run_dir: str = ".") -> dict:
    """{input name: {sha256, bytes}} of every file of :data:`INPUTS` in ``run_dir`` (as read when
    :func:`remember_read` saw it, else as it is now)."""
    out = {}
    for name in INPUTS:
        path = os.path.abspath(os.path.join(run_dir, name))
        if path in _READ:
            out[name] = dict(_READ[path])
        elif os.path.isfile(path):
            with open(path, "rb") as fh:
                out[name] = file_digest(fh.read())
    return out


def table_record(path: str) -> dict:
    """sha256, bytes, data rows (CSV: newline count - 1) and mass_kg total (mass tables) of one file."""
    with open(path, "rb") as fh:
        data = fh.read()
    rec = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}
    name = os.path.basename(path)
    if name.endswith(".csv"):
        rec["rows"] = max(data.count(b"\n") - 1, 0)
        if name in MASS_TABLES:
            rows = csv.DictReader(io.StringIO(data.decode("utf-8")))
            rec["mass_kg"] = math.fsum(float(r["mass_kg"]) for r in rows)
    return rec


def outputs_record(run_dir: str = ".") -> dict:
    """{table name: :func:`table_record`} of every table of :data:`TABLES` in ``run_dir``."""
    return {name: table_record(os.path.join(run_dir, name)) for name in TABLES
            if os.path.isfile(os.path.join(run_dir, name))}


def initial_rock_mass_kg(params: dict, run_dir: str = ".") -> tuple[float | None, str]:
    """(mass, source) of the rock the run started with: ``breakage.json``'s initial_rock_mass_kg
    (the breakage callback's registry total) when present, else density x pi/6 x size^3 of the
    run's one rock body (``rock_size_m`` of any scene kind; block or particle: the scenes scale its
    shape to that exact volume)."""
    bj = os.path.join(run_dir, "breakage.json")
    if os.path.isfile(bj):
        with open(bj) as fh:
            m0 = json.load(fh).get("initial_rock_mass_kg")
        if m0 is not None:
            return float(m0), "breakage.json initial_rock_mass_kg"
    size = params.get("rock_size_m", params.get("block_size_m", params.get("particle_size_m")))
    rho = (params.get("material") or {}).get("density_kg_per_m3")
    if size is None or rho is None:
        return None, "unknown"
    return float(rho) * math.pi / 6.0 * float(size) ** 3, "params.json density x pi/6 size^3"


def mass_balance(outputs: dict, params: dict, run_dir: str = ".") -> dict | None:
    """Initial rock mass against fragments + fines (kg) and their relative difference; None when
    the initial mass or fragments.csv is unknown."""
    m0, source = initial_rock_mass_kg(params, run_dir)
    if m0 is None or not m0 > 0 or "fragments.csv" not in outputs:
        return None
    final = math.fsum(outputs[t].get("mass_kg", 0.0) for t in MASS_TABLES if t in outputs)
    return {"initial_rock_mass_kg": m0, "initial_source": source, "final_rock_mass_kg": final,
            "rel": (final - m0) / m0}
