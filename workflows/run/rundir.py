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
                 "events.csv", "event_rules.csv", "families.csv", "breakage.json", "vtk",
                 # LIGGGHTS' own (docs/engines.md): its input record, messages, screen, bed data, body templates
                 "in.liggghts", "liggghts.log", "liggghts.screen", "bed.data", "liggghts_templates")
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
RECORDED_TABLES = ("fragments.csv", "energy.csv", "fines.csv", "ledger.csv", "events.csv", "event_rules.csv", "families.csv",
                   "breakage.json")
#: tables holding rock mass (column mass_kg)
MASS_TABLES = ("fragments.csv", "fines.csv")
#: inputs whose record (sha256, bytes) the completion marker carries, beside a copy of the params
#: the run loaded: the files a run reads (yade_scripts/output_record.py records them inside YADE)
INPUT_FILES = (PARAMS_JSON, SCENE_PY, "bed.npz")
#: largest |final - initial| / initial rock mass accepted: the scenes conserve the registry's
#: mass exactly (fragments inherit volume x density; fines are booked by mass), so what is left
#: is the rounding of summing a few hundred masses (~1e-15); 1e-9 is the stability study's bound
MASS_BALANCE_TOL = 1e-9


#: the statuses run.json takes ("cut": the engine finished cleanly, stopped by the time guard)
STATUSES = ("running", "completed", "cut", "failed", "interrupted")
#: statuses of a run whose outputs are complete and recorded: kept unless a re-run is forced
KEPT_STATUSES = ("completed", "cut")


def _read_json_object(p: Path, what: str) -> dict:
    """The JSON object in file ``p``; ValueError naming it when it is not JSON or not an object
    (an array, a number), OSError when it cannot be read."""
    try:
        obj = json.loads(p.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{p}: not valid JSON: {exc}") from None
    except RecursionError:
        raise ValueError(f"{p}: JSON nested too deeply to be read") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{p}: {what} must be a JSON object, got a JSON {type(obj).__name__}")
    return obj


def read_run_json(run_dir, strict: bool = False) -> dict | None:
    """``run.json`` of a run directory; None when absent. A file that cannot be read, is not JSON
    or is not a JSON object gives None, or with ``strict`` a ValueError naming it."""
    p = Path(run_dir) / RUN_JSON
    if strict and not p.exists():
        return None
    try:
        return _read_json_object(p, "run.json")
    except OSError as exc:
        if strict:
            raise ValueError(f"{p}: cannot be read: {exc.strerror}") from None
        return None
    except ValueError:
        if strict:
            raise
        return None


def write_run_json(run_dir, info: dict) -> Path:
    """Write ``run.json`` atomically (indented, sorted keys)."""
    return write_json_atomic(Path(run_dir) / RUN_JSON, info)


def run_status(run_dir) -> str | None:
    """``status`` recorded in ``run.json`` (None when there is no run.json; ValueError when it is not JSON)."""
    info = read_run_json(run_dir, strict=True)
    return None if info is None else str(info.get("status"))


def read_params(run_dir) -> dict:
    """``params.json`` of a run directory (``{}`` when absent); ValueError naming it when it is not
    a JSON object."""
    p = Path(run_dir) / PARAMS_JSON
    if not p.exists():
        return {}
    try:
        return _read_json_object(p, "params.json")
    except OSError as exc:
        raise ValueError(f"{p}: cannot be read: {exc.strerror}") from None


def is_completed(run_dir) -> bool:
    """True if ``run_dir`` holds a finished run, completed or cut (run.json says so and the marker exists)."""
    info = read_run_json(run_dir)
    return bool(info and info.get("status") in KEPT_STATUSES and (Path(run_dir) / COMPLETION_MARKER).is_file())


def is_cut(run_dir) -> bool:
    """True if ``run_dir`` holds a run the time guard stopped before it ended by physics."""
    info = read_run_json(run_dir)
    return bool(info and info.get("status") == "cut")


def is_kept(run_dir) -> bool:
    """True if ``run_dir`` holds a run whose outputs are complete ("completed" or "cut", or a
    completion marker beside a run.json that cannot be read): a re-run replaces it only when forced."""
    info = read_run_json(run_dir)
    marker = (Path(run_dir) / COMPLETION_MARKER).is_file()
    if info is None:
        return marker
    return bool(info.get("status") in KEPT_STATUSES and marker)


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
    """``completed.json`` of a run directory (None when absent, not JSON or not a JSON object)."""
    try:
        return _read_json_object(Path(run_dir) / COMPLETION_MARKER, COMPLETION_MARKER)
    except (OSError, ValueError):
        return None


def check_recorded_outputs(run_dir, marker: dict | None = None) -> str | None:
    """None if every table the completion marker records is there with the recorded rows and
    sha256, every input it records (:data:`INPUT_FILES`) is what the run read, and the rock mass
    balances to :data:`MASS_BALANCE_TOL`; else what is wrong, starting with the file's name (and
    the line where it is cut, or the field that changed)."""
    run_dir = Path(run_dir)
    marker = read_marker(run_dir) if marker is None else marker
    if not isinstance(marker, dict):
        return f"{COMPLETION_MARKER}: missing, not valid JSON or not a JSON object"
    outputs = marker.get("outputs")
    if not isinstance(outputs, dict) or "fragments.csv" not in outputs:
        return (f"{COMPLETION_MARKER}: records no checksum of fragments.csv (a run of an older rockfrag, or "
                "not a scene's marker): run it again")
    actual = {}
    for name, rec in sorted(outputs.items(), key=lambda kv: kv[0] != "fragments.csv"):
        bad = _check_table(run_dir, name, rec)
        if bad:
            return bad
        if name in MASS_TABLES:
            try:
                actual[name] = table_record(run_dir / name)["mass_kg"]
            except (KeyError, ValueError) as exc:
                return f"{name}: no readable mass_kg column ({type(exc).__name__}: {exc})"
    return check_inputs(run_dir, marker) or _check_mass_balance(run_dir, marker, actual)


def _recorded_file(run_dir: Path, name: str, rec, recorded: str) -> tuple:
    """(the bytes of the file ``name`` the completion marker records as ``rec``, None), or (None, what
    is wrong: the record is not an object, the file is missing or unreadable)."""
    if not isinstance(rec, dict):
        return None, f"{COMPLETION_MARKER}: its record of {name} is not a JSON object"
    p = Path(run_dir) / name
    if not p.is_file():
        return None, f"{name}: missing ({COMPLETION_MARKER} records {recorded})"
    try:
        return p.read_bytes(), None
    except OSError as exc:
        return None, f"{name}: unreadable: {exc.strerror}"


def _check_table(run_dir: Path, name: str, rec) -> str | None:
    """What is wrong with one recorded output table (None: it is what the run wrote)."""
    data, bad = _recorded_file(run_dir, name, rec, "it")
    if bad:
        return bad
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
    return None


def check_inputs(run_dir, marker: dict) -> str | None:
    """None if every input the completion marker records (``inputs``: sha256 of params.json,
    scene.py, bed.npz) is what the run read; else what differs, naming the file and, for
    params.json, the first field that differs from the params the run loaded (``params``). A
    marker of an older rockfrag (no ``inputs``) is checked against run.json's spec instead."""
    run_dir = Path(run_dir)
    inputs = marker.get("inputs")
    if inputs is None:
        return _check_params_against_spec(run_dir)
    if not isinstance(inputs, dict):
        return f"{COMPLETION_MARKER}: 'inputs' is not a JSON object"
    if PARAMS_JSON not in inputs:
        return f"{COMPLETION_MARKER}: records no checksum of {PARAMS_JSON}, which the run read"
    for name in INPUT_FILES:
        rec = inputs.get(name)
        p = run_dir / name
        if rec is None:
            if p.exists():
                return f"{name}: not among the inputs {COMPLETION_MARKER} records (put there after the run?)"
            continue
        data, bad = _recorded_file(run_dir, name, rec, "the one the run read")
        if bad:
            return bad
        sha = hashlib.sha256(data).hexdigest()
        if sha != rec.get("sha256"):
            field = _params_change(data, marker.get("params")) if name == PARAMS_JSON else ""
            return (f"{name}: differs from what the run read{field} (sha256 {sha[:12]}, {COMPLETION_MARKER} "
                    f"records {str(rec.get('sha256'))[:12]})")
    return None


def _params_change(data: bytes, read) -> str:
    """``: <field> is X, the run read Y`` for the first field of params.json (``data``) that
    differs from the params the run loaded (``read``); "" when that cannot be said."""
    try:
        now = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return " (it is no longer valid JSON)"
    if not isinstance(read, dict):
        return ""
    diff = first_difference(now, read)
    if diff is None:
        return " (the same values, written differently)"
    path, a, b = diff
    return f": {path or 'the whole file'} is {_short(a)}, the run read {_short(b)}"


def _short(v) -> str:
    text = "(absent)" if v is _ABSENT else json.dumps(v, sort_keys=True, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


_ABSENT = object()


def first_difference(a, b, path: str = ""):
    """(key path, value in a, value in b) of the first leaf where the JSON values ``a`` and ``b``
    differ (keys in sorted order; numbers compared as numbers), or None when they are equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            sub = f"{path}.{k}" if path else str(k)
            d = first_difference(a.get(k, _ABSENT), b.get(k, _ABSENT), sub)
            if d is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d is not None:
                return d
        return None
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, b))
    same = (float(a) == float(b)) if numbers else (a == b and type(a) is type(b))
    return None if same else (path, a, b)


def _check_params_against_spec(run_dir: Path) -> str | None:
    """A run recorded without its inputs (an older rockfrag): params.json's spec, and every
    top-level value that is a field of it, must be run.json's spec (written by the host when the
    run started). The material and the other derived values cannot be checked this way."""
    info = read_run_json(run_dir) or {}
    try:
        params = read_params(run_dir)
    except ValueError as exc:
        return f"{PARAMS_JSON}: {str(exc).split(': ', 1)[-1]}"
    spec = info.get("spec")
    if not isinstance(spec, dict):
        return None
    diff = first_difference(params.get("spec"), spec, "spec")
    if diff is None:
        for k, v in params.items():
            if k in spec and spec[k] is not None and not isinstance(v, (dict, list)):
                diff = first_difference(v, spec[k], k)
                if diff is not None:
                    break
    if diff is None:
        return None
    path, a, b = diff
    return f"{PARAMS_JSON}: {path} is {_short(a)}, but the run was started with {_short(b)} ({RUN_JSON}'s spec)"


def initial_rock_mass_kg(run_dir, params: dict | None = None) -> float | None:
    """The rock mass (kg) the run started with, from its own inputs: ``breakage.json``'s
    initial_rock_mass_kg, else density x pi/6 x size^3 of its one rock body (the rule of
    yade_scripts/output_record.py), or density x the sum of ``initial_volumes_m3`` when params.json
    lists several blocks; None when none is known."""
    run_dir = Path(run_dir)
    bj = run_dir / "breakage.json"
    if bj.is_file():
        try:
            m0 = _read_json_object(bj, "breakage.json").get("initial_rock_mass_kg")
        except (OSError, ValueError):
            m0 = None
        if isinstance(m0, (int, float)) and not isinstance(m0, bool):
            return float(m0)
    params = read_params(run_dir) if params is None else params
    rho = (params.get("material") or {}).get("density_kg_per_m3") if isinstance(params.get("material"), dict) else None
    vols = params.get("initial_volumes_m3")
    if isinstance(vols, list) and vols and all(_is_number(v) for v in vols) and _is_number(rho):
        return float(rho) * math.fsum(float(v) for v in vols)
    size = next((params[k] for k in ("rock_size_m", "block_size_m", "particle_size_m") if k in params), None)
    if not (_is_number(size) and _is_number(rho)):
        return None
    return float(rho) * math.pi / 6.0 * float(size) ** 3


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_mass_balance(run_dir: Path, marker: dict, actual: dict) -> str | None:
    """Fragments plus fines against the rock mass the run started with (its inputs' value, and the
    marker's, which must agree), to :data:`MASS_BALANCE_TOL`."""
    balance = marker.get("mass_balance")
    recorded = balance.get("initial_rock_mass_kg") if isinstance(balance, dict) else None
    try:
        m0 = initial_rock_mass_kg(run_dir)
    except ValueError as exc:
        return str(exc)
    if isinstance(recorded, (int, float)) and not isinstance(recorded, bool) and recorded > 0:
        if m0 is not None and not abs(float(recorded) - m0) <= MASS_BALANCE_TOL * m0:
            return (f"{COMPLETION_MARKER}: its mass balance starts from {float(recorded):.10g} kg, the run's inputs "
                    f"give {m0:.10g} kg")
        m0 = float(recorded) if m0 is None else m0
    if m0 is None or not m0 > 0 or not actual:
        return None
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
    """Remove the files and directories ``names`` of ``run_dir`` (absent ones are skipped; a
    symbolic link is removed, never followed). ``run/outdir.py`` says which names are ours."""
    run_dir = Path(run_dir)
    for name in names:
        p = run_dir / name
        if p.is_symlink():
            p.unlink()
        elif p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
