"""Does the time guard decide anything? Re-run runs that ended by physics with the guard doubled.

A run that ends by physics (every rock body at rest or handed on, ``end_reason`` "rest") must not
depend on its time guard ``max_time_s``: run again with twice the guard, its tables of record
(:data:`TABLES`: fragments.csv, ledger.csv, events.csv) must be the same bytes. :func:`guard_check`
takes the first ``n_runs`` such runs of a study's (or sweep's) ``runs/`` in name order, re-runs each
into ``out_dir/<name>`` with ``max_time_s`` doubled, and compares (``rockfrag guard-check``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..run.runner import run_scene
from ..scene.specs import spec_class

#: the tables that must not change when only the guard changes
TABLES = ("fragments.csv", "ledger.csv", "events.csv")


@dataclass
class GuardCheck:
    name: str
    guard_s: float
    status: str
    differing: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status in ("completed",) and not self.differing


def ended_by_physics(run_dir: Path) -> bool:
    """A completed rockfall run whose end is ``rest`` (not cut, not a fixed time)."""
    try:
        run = json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError):
        return False
    return run.get("status") == "completed" and (run.get("summary") or {}).get("end_reason") == "rest"


def guard_check(runs_dir, out_dir, n_runs: int = 10, progress=print) -> list[GuardCheck]:
    """Re-run the first ``n_runs`` runs of ``runs_dir`` that ended by physics with the guard doubled."""
    runs_dir, out_dir = Path(runs_dir), Path(out_dir)
    if not runs_dir.is_dir():
        raise ValueError(f"RUNS_DIR {str(runs_dir)!r} is not a directory")
    if n_runs < 1:
        raise ValueError(f"--runs must be >= 1, got {n_runs}")
    picked = [p for p in sorted(runs_dir.iterdir()) if p.is_dir() and ended_by_physics(p)][:n_runs]
    if not picked:
        raise ValueError(f"no run in {str(runs_dir)!r} ended by physics (run.json status completed, end_reason rest)")
    out = []
    for i, rd in enumerate(picked, 1):
        params = json.loads((rd / "params.json").read_text())
        fields = dict(params["spec"])
        kind = fields.pop("scene")
        guard = float(params["max_time_s"])
        fields["max_time_s"] = 2.0 * guard
        res = run_scene(spec_class(kind)(**fields), out_dir / rd.name)
        differing = [t for t in TABLES if (rd / t).read_bytes() != (res.run_dir / t).read_bytes()] if res.ok else list(TABLES)
        out.append(GuardCheck(rd.name, guard, res.status, differing))
        progress(f"[{i}/{len(picked)}] {rd.name}: guard {guard:.3g} s -> {2 * guard:.3g} s, {res.status}; "
                 + ("tables identical" if not differing else f"differ: {', '.join(differing)}"))
    return out
