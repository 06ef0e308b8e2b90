"""The run directory, the seam between the host and YADE: its file names, run.json, the outputs check.

The host writes ``params.json`` and ``scene.py`` and starts YADE there; the scene writes
its outputs and, last, ``completed.json`` (or ``failed.json``). ``run.json`` is the
host's record of the run: written ``running`` at the start and rewritten at the end
(atomically) as ``completed`` or ``failed``. This module is its only reader and writer
on the host. The contract is described in docs/scenes.md and docs/architecture.md.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import shutil
from pathlib import Path

from ..core.atomic_io import write_json_atomic

RUN_JSON = "run.json"
PARAMS_JSON = "params.json"
SCENE_PY = "scene.py"
LOG_TXT = "log.txt"
#: the scene's last file: its presence (with run.json "completed") means the run is complete
COMPLETION_MARKER = "completed.json"
FAILURE_MARKER = "failed.json"
#: what YADE writes in a run directory (cleared before every attempt)
SCENE_OUTPUTS = ("fragments.csv", "energy.csv", COMPLETION_MARKER, FAILURE_MARKER, "ledger.csv", "fines.csv",
                 "events.csv", "event_rules.csv", "breakage.json", "vtk")
#: the pictures of a run (written by the host after YADE, docs/pictures.md)
FIGURES_DIR = "figures"
#: everything a run writes (cleared before a forced re-run)
RUN_OUTPUTS = (PARAMS_JSON, SCENE_PY, LOG_TXT, RUN_JSON, "bed.npz", FIGURES_DIR) + SCENE_OUTPUTS
#: files a completed run directory must hold
REQUIRED_OUTPUTS = (RUN_JSON, PARAMS_JSON, COMPLETION_MARKER, "fragments.csv", "energy.csv")
#: columns fragments.csv must have
FRAGMENT_COLUMNS = ("id", "volume_m3", "mass_kg", "d_eq_m")
#: tables whose record (sha256, bytes, rows, mass) the completion marker carries; the scene
#: makes the record (yade_scripts/output_record.py), :func:`table_record` the same one here
RECORDED_TABLES = ("fragments.csv", "energy.csv", "fines.csv", "ledger.csv", "events.csv", "event_rules.csv", "breakage.json")
#: tables holding rock mass (column mass_kg)
MASS_TABLES = ("fragments.csv", "fines.csv")
#: largest |final - initial| / initial rock mass accepted: the scenes conserve the registry's
#: mass exactly (fragments inherit volume x density; fines are booked by mass), so what is left
#: is the rounding of summing a few hundred masses (~1e-15); 1e-9 is the stability study's bound
MASS_BALANCE_TOL = 1e-9


def read_run_json(run_dir, strict: bool = False) -> dict | None:
    """``run.json`` of a run directory; None when absent. An unreadable file gives None,
    or with ``strict`` a ValueError naming it."""
    p = Path(run_dir) / RUN_JSON
    if strict and not p.exists():
        return None
    try:
        return json.loads(p.read_text())
    except OSError:
        if strict:
            raise
        return None
    except ValueError as exc:
        if strict:
            raise ValueError(f"{p}: not valid JSON: {exc}") from None
        return None


def write_run_json(run_dir, info: dict) -> Path:
    """Write ``run.json`` atomically (indented, sorted keys)."""
    return write_json_atomic(Path(run_dir) / RUN_JSON, info)


def run_status(run_dir) -> str | None:
    """``status`` recorded in ``run.json`` (None when there is no run.json; ValueError when it is not JSON)."""
    info = read_run_json(run_dir, strict=True)
    return None if info is None else str(info.get("status"))


def read_params(run_dir) -> dict:
    """``params.json`` of a run directory (``{}`` when absent)."""
    p = Path(run_dir) / PARAMS_JSON
    if not p.exists():
        return {}
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: not valid JSON: {exc}") from None


def is_completed(run_dir) -> bool:
    """True if ``run_dir`` holds a completed run (run.json says so and the marker exists)."""
    info = read_run_json(run_dir)
    return bool(info and info.get("status") == "completed" and (Path(run_dir) / COMPLETION_MARKER).is_file())


def table_record(path) -> dict:
    """sha256, bytes, data rows (CSV: newline count - 1) and mass_kg total (mass tables) of one
    output table: the rules of yade_scripts/output_record.py, which recorded it inside YADE."""
    path = Path(path)
    data = path.read_bytes()
    rec = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}
    if path.suffix == ".csv":
        rec["rows"] = max(data.count(b"\n") - 1, 0)
        if path.name in MASS_TABLES:
            rows = csv.DictReader(io.StringIO(data.decode("utf-8")))
            rec["mass_kg"] = math.fsum(float(r["mass_kg"]) for r in rows)
    return rec


def outputs_record(run_dir) -> dict:
    """{table: :func:`table_record`} of the :data:`RECORDED_TABLES` present in ``run_dir``."""
    run_dir = Path(run_dir)
    return {n: table_record(run_dir / n) for n in RECORDED_TABLES if (run_dir / n).is_file()}


def read_marker(run_dir) -> dict | None:
    """``completed.json`` of a run directory (None when absent or not JSON)."""
    try:
        return json.loads((Path(run_dir) / COMPLETION_MARKER).read_text())
    except (OSError, ValueError):
        return None


def check_recorded_outputs(run_dir, marker: dict | None = None) -> str | None:
    """None if every table the completion marker records is there with the recorded rows and
    sha256 and the rock mass balances to :data:`MASS_BALANCE_TOL`; else what is wrong, starting
    with the file's name (and the line where it is cut)."""
    run_dir = Path(run_dir)
    marker = read_marker(run_dir) if marker is None else marker
    if marker is None:
        return f"{COMPLETION_MARKER}: missing or not valid JSON"
    outputs = marker.get("outputs")
    if not isinstance(outputs, dict) or "fragments.csv" not in outputs:
        return (f"{COMPLETION_MARKER}: records no checksum of fragments.csv (a run of an older rockfrag, or "
                "not a scene's marker): run it again")
    actual = {}
    for name, rec in sorted(outputs.items(), key=lambda kv: kv[0] != "fragments.csv"):
        p = run_dir / name
        if not p.is_file():
            return f"{name}: missing ({COMPLETION_MARKER} records it)"
        try:
            data = p.read_bytes()
        except OSError as exc:
            return f"{name}: unreadable: {exc.strerror}"
        want_rows = rec.get("rows")
        if name.endswith(".csv") and want_rows is not None:
            n_nl = data.count(b"\n")
            if data and not data.endswith(b"\n"):
                return (f"{name}: line {n_nl + 1} is cut short (no end of line); {COMPLETION_MARKER} records "
                        f"{want_rows} data rows")
            rows = max(n_nl - 1, 0)
            if rows != want_rows:
                if rows == 0:
                    return f"{name}: {'empty' if not data else 'header only'}; {COMPLETION_MARKER} records {want_rows} data rows"
                return (f"{name}: {rows} data rows (the file ends after line {n_nl}); {COMPLETION_MARKER} "
                        f"records {want_rows}")
        sha = hashlib.sha256(data).hexdigest()
        if sha != rec.get("sha256") or len(data) != rec.get("bytes", len(data)):
            return (f"{name}: contents differ from what the run wrote (sha256 {sha[:12]}, "
                    f"{COMPLETION_MARKER} records {str(rec.get('sha256'))[:12]})")
        if name in MASS_TABLES:
            try:
                actual[name] = table_record(p)["mass_kg"]
            except (KeyError, ValueError) as exc:
                return f"{name}: no readable mass_kg column ({type(exc).__name__}: {exc})"
    balance = marker.get("mass_balance")
    if isinstance(balance, dict) and balance.get("initial_rock_mass_kg"):
        m0 = float(balance["initial_rock_mass_kg"])
        final = math.fsum(actual.values())
        rel = (final - m0) / m0
        if not abs(rel) <= MASS_BALANCE_TOL:
            return (f"{' + '.join(n for n in MASS_TABLES if n in actual)}: mass balance off by {rel:+.3g} "
                    f"(they hold {final:.10g} kg, the run started with {m0:.10g} kg; tolerance {MASS_BALANCE_TOL:g})")
    return None


def check_outputs(run_dir) -> str | None:
    """None if a completed run's outputs are present, match the completion marker's record
    (:func:`check_recorded_outputs`) and are well formed, else what is wrong (starting with the
    file's name)."""
    run_dir = Path(run_dir)
    for f in REQUIRED_OUTPUTS:
        if not (run_dir / f).is_file():
            return f"{f}: missing"
    bad = check_recorded_outputs(run_dir)
    if bad:
        return bad
    try:
        with open(run_dir / "fragments.csv", newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            rows = sum(1 for _ in reader)
    except (OSError, csv.Error) as exc:
        return f"fragments.csv: unreadable: {exc}"
    if not header:
        return "fragments.csv: empty"
    missing = [c for c in FRAGMENT_COLUMNS if c not in header]
    if missing:
        return f"fragments.csv: lacks columns {missing}"
    if rows < 1:
        # a block may be ground entirely to fines (sizes below the smallest simulated
        # fragment): no body left, all its mass in fines.csv -- a valid outcome
        try:
            with open(run_dir / "fines.csv", newline="") as fh:
                n_fines = sum(1 for _ in csv.reader(fh)) - 1
        except OSError:
            n_fines = 0
        if n_fines < 1:
            return "fragments.csv: no body, and there are no fines"
    return None


def clear(run_dir, names) -> None:
    """Remove the files and directories ``names`` of ``run_dir`` (absent ones are skipped)."""
    run_dir = Path(run_dir)
    for name in names:
        p = run_dir / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
