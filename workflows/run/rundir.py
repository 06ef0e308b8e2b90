"""The run directory, the seam between the host and YADE: its file names, run.json, the outputs check.

The host writes ``params.json`` and ``scene.py`` and starts YADE there; the scene writes
its outputs and, last, ``completed.json`` (or ``failed.json``). ``run.json`` is the
host's record of the run: written ``running`` at the start and rewritten at the end
(atomically) as ``completed`` or ``failed``. This module is its only reader and writer
on the host. The contract is described in docs/scenes.md and docs/architecture.md.
"""
from __future__ import annotations

import csv
import json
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
                 "events.csv", "breakage.json", "vtk")
#: everything a run writes (cleared before a forced re-run)
RUN_OUTPUTS = (PARAMS_JSON, SCENE_PY, LOG_TXT, RUN_JSON, "bed.npz") + SCENE_OUTPUTS
#: files a completed run directory must hold
REQUIRED_OUTPUTS = (RUN_JSON, PARAMS_JSON, "fragments.csv", "energy.csv")
#: columns fragments.csv must have
FRAGMENT_COLUMNS = ("id", "volume_m3", "mass_kg", "d_eq_m")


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


def check_outputs(run_dir) -> str | None:
    """None if a completed run's outputs are present and well formed, else what is wrong."""
    run_dir = Path(run_dir)
    for f in REQUIRED_OUTPUTS:
        if not (run_dir / f).is_file():
            return f"missing output {f}"
    try:
        with open(run_dir / "fragments.csv", newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            rows = sum(1 for _ in reader)
    except (OSError, csv.Error) as exc:
        return f"unreadable fragments.csv: {exc}"
    if not header:
        return "fragments.csv is empty"
    missing = [c for c in FRAGMENT_COLUMNS if c not in header]
    if missing:
        return f"fragments.csv lacks columns {missing}"
    if rows < 1:
        # a block may be ground entirely to fines (sizes below the smallest simulated
        # fragment): no body left, all its mass in fines.csv -- a valid outcome
        try:
            with open(run_dir / "fines.csv", newline="") as fh:
                n_fines = sum(1 for _ in csv.reader(fh)) - 1
        except OSError:
            n_fines = 0
        if n_fines < 1:
            return "fragments.csv has no body and there are no fines"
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
