"""Record the intact blocks' stressing events at field conditions (the input of the field calibration).

For every in-situ block of an event's IBSD (the user's ``--ibsd`` or the documented synthetic
rule, for each of the IBSD seeds), one rockfall run exactly as ``rockfrag validate`` makes it
(same bed, block size, height, seed and so the same block shape), but with
``breakage_record_only``: the breakage callback tracks and records every stressing event
of the block (events.csv) and never breaks it. The size law of these runs is
Vogel-Peukert only for the log threshold of events.csv (events below 1e-3 Emin are not
written); every law the calibration scans has Emin >= that law's at these sizes, so no
event that could count under any of them is lost.

Why this is exact for the first breakage: until a block breaks, nothing in the run depends
on the breakage criterion, so the record run and a run with any size law follow the same
trajectory until the first breakage (up to the runs' own run-to-run scatter, see
yade-facts); the criterion can then be evaluated offline on the recorded energies
(``analysis/field_surrogate.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis import field_validation as fv
from ..sweep import state as st
from ..sweep.driver import run_sweep
from ..sweep.executors import LocalExecutor
from . import validation as vd

__all__ = ["RECORD_FIDELITY", "BlockHistory", "record_sweep", "read_histories", "run_records",
           "histories_table"]

#: spec fields of a record run, on top of the validation's own fidelity
RECORD_FIDELITY = {"breakage_record_only": True, "size_law": "vogel_peukert"}


@dataclass
class BlockHistory:
    """One in-situ block and the stressing events of its intact body (J/kg, in time order)."""

    event: str
    ibsd_seed: int
    index: int
    volume_m3: float
    d_m: float
    energies_j_per_kg: np.ndarray = field(default_factory=lambda: np.empty(0))
    run_dir: str = ""
    status: str = "completed"


def record_sweep(event: fv.FieldEvent, ibsd: fv.IBSD, seed: int, timeout_s: float | None = 7200.0,
                 min_fragment_fraction: float | None = vd.DEFAULT_MIN_FRAGMENT_FRACTION,
                 fidelity: dict | None = None):
    """The validation's sweep of ``event`` for this IBSD, as record-only runs."""
    fid = dict(RECORD_FIDELITY)
    fid.update(fidelity or {})
    return vd.event_sweep(event, ibsd, seed=seed, timeout_s=timeout_s, fidelity=fid,
                          min_fragment_fraction=min_fragment_fraction)


def read_histories(event: fv.FieldEvent, ibsd_seed: int, sweep, sweep_dir) -> list:
    """A :class:`BlockHistory` per point of ``sweep`` (largest block first) from events.csv."""
    out = []
    for i, p in enumerate(sweep.points()):
        run_dir = st.runs_dir(sweep_dir) / p.name
        d = float(p.axes["block_size_m"])
        v = math.pi / 6.0 * d ** 3
        state, _ = st.result_state(sweep_dir, p.name)   # a cut record is incomplete: counted apart
        ev_path = run_dir / "events.csv"
        if state != st.COMPLETED or not ev_path.is_file():
            out.append(BlockHistory(event.name, ibsd_seed, i, v, d, np.empty(0), str(run_dir), status=state))
            continue
        ev = pd.read_csv(ev_path)
        ev = ev[ev["generation"] == 0].sort_values(["step", "time_s"], kind="stable")
        if len(ev):   # the block's own size and mass, as the criterion saw them
            d = float(ev["d_m"].iloc[0])
            v = math.pi / 6.0 * d ** 3
        out.append(BlockHistory(event.name, ibsd_seed, i, v, d,
                                ev["specific_energy_j_per_kg"].to_numpy(dtype=float), str(run_dir)))
    return out


def run_records(events: list, out_dir, ibsd_seeds=(1,), ibsd_csv=None, executor=None,
                timeout_s: float | None = 7200.0, progress: bool = True,
                min_fragment_fraction: float | None = vd.DEFAULT_MIN_FRAGMENT_FRACTION,
                fidelity: dict | None = None, run: bool = True, ibsd_rule: dict | None = None,
                tag: str = "") -> dict:
    """Run (or resume) the record runs; returns {event: [(ibsd, [BlockHistory...]), ...]} per IBSD seed.

    With ``ibsd_csv`` (one event only) that IBSD is used once (its seed label is 0).
    Layout: ``out_dir/records/<event>/ibsd<seed>/{ibsd.csv, sweep/}``, or with ``tag`` (another
    synthetic rule, ``ibsd_rule``: ``field_validation.synthetic_ibsd``'s keywords)
    ``out_dir/records/<event>/<tag>/ibsd<seed>/``. ``run=False`` only reads what is there
    (missing runs come back with their sweep state as status).
    """
    known = fv.load_events()
    if ibsd_csv is not None and len(events) != 1:
        raise ValueError("--ibsd holds the blocks of one event: give exactly one event (--event)")
    out = {}
    for name in events:
        if name not in known:
            raise ValueError(f"event must be one of {', '.join(known)}, got {name!r}")
        ev = known[name]
        per = []
        for s in ([0] if ibsd_csv is not None else list(ibsd_seeds)):
            ibsd = fv.ibsd_for_event(ev, ibsd_csv, seed=max(int(s), 1), **(ibsd_rule or {}))
            sweep = record_sweep(ev, ibsd, seed=max(int(s), 1), timeout_s=timeout_s,
                                 min_fragment_fraction=min_fragment_fraction, fidelity=fidelity)
            edir = Path(out_dir) / "records" / ev.name / tag / f"ibsd{int(s)}"
            if run:
                fv.write_ibsd_csv(ibsd, edir / "ibsd.csv")
                run_sweep(sweep, edir / "sweep", executor=executor or LocalExecutor(), progress=progress)
            per.append((ibsd, read_histories(ev, int(s), sweep, edir / "sweep")))
        out[name] = per
    return out


def histories_table(records: dict) -> pd.DataFrame:
    """One row per block: event, ibsd_seed, index, volume, size, status, events, largest event, energies."""
    rows = []
    for name, per in records.items():
        for _, blocks in per:
            for b in blocks:
                e = np.asarray(b.energies_j_per_kg, dtype=float)
                rows.append({"event": name, "ibsd_seed": b.ibsd_seed, "block": b.index, "volume_m3": b.volume_m3,
                             "d_m": b.d_m, "status": b.status, "n_events": int(e.size),
                             "e_max_j_per_kg": float(e.max()) if e.size else math.nan,
                             "energies_j_per_kg": " ".join(repr(float(x)) for x in e)})
    return pd.DataFrame(rows)
