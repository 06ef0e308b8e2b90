"""The t10 rule against the field events, offline: the field calibration refitted under each rule.

    rockfrag t10-rule-offline DIR [--replicates 50] [--csv FILE]

DIR is a ``rockfrag calibrate-field`` output directory: its ``histories.csv`` holds every
in-situ block's recorded stressing events (record runs, breakage recorded, not applied).
For each rule of ``analysis.field_surrogate.T10_RULES`` (``pb``: the model's t10 = A Pb;
``beyond_strength``: t10 from the energy beyond the body's own breakage energy, offline
only) the tavares d0 is fitted as ``calibrate-field`` fits it (``analysis.field_fit``:
per event, shared, held out), and the predictive distribution of each event is printed at
its own fitted d0: blocks at or above the smallest measured volume (median, 5-95 %), the
largest piece, the share of replicates within both of the validation's tolerances (count
within 25 %, largest within a factor 1.5). Nothing is run in YADE and nothing is written
but ``--csv``. What the surrogate leaves out (no secondary breakage, no Laguerre geometry)
is in ``analysis/field_surrogate.py``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis import field_validation as fv
from ..analysis.field_fit import _summary, fit_field
from ..analysis.field_surrogate import T10_RULES

#: offline every event is a whole impact, whose t10 under "stressing" is A Pb, as under "pb": one of them
OFFLINE_RULES = tuple(r for r in T10_RULES if r != "stressing")
from .field_records import BlockHistory


def records_from_histories(path: Path) -> dict:
    """{event: [(IBSD, [BlockHistory, ...]), ...]} from a calibrate-field ``histories.csv``."""
    h = pd.read_csv(path)
    known = fv.load_events()
    out = {}
    for name, per_event in h.groupby("event", sort=False):
        per = []
        for seed, g in per_event.groupby("ibsd_seed"):
            blocks = [BlockHistory(name, int(seed), int(r.block), float(r.volume_m3), float(r.d_m),
                                   np.array([float(x) for x in str(r.energies_j_per_kg).split()])
                                   if isinstance(r.energies_j_per_kg, str) else np.empty(0), status=str(r.status))
                      for r in g.sort_values("block").itertuples()]
            per.append((fv.ibsd_for_event(known[name], None, seed=max(int(seed), 1)), blocks))
        out[name] = per
    return out


def compare(records: dict, n_replicates: int) -> pd.DataFrame:
    """One row per rule and event: fitted d0 and the predictive distribution at it; held-out rows too."""
    known = fv.load_events()
    rows = []
    for rule in OFFLINE_RULES:
        fit = fit_field(records, families=("tavares",), n_replicates=n_replicates, t10_rule=rule, fixed_laws=())
        f = fit.fits["tavares"]
        for name, pe in f["per_event"].items():
            ev = known[name]
            s = _summary(fit.outcomes[("tavares", pe["value"], name)], ev.rbsd_measured_blocks, ev.max_measured_volume_m3)
            rows.append({"t10_rule": rule, "fit": "own event", "event": name, "d0_m": pe["value"],
                         "d0_ci95": pe["ci95"], "reported_blocks": ev.rbsd_measured_blocks,
                         "reported_largest_m3": ev.max_measured_volume_m3, **s})
        for r in fit.held_out.itertuples():
            rows.append({"t10_rule": rule, "fit": f"held out (on {r.fitted_on})", "event": r.held_out_event,
                         "d0_m": r.fitted_value, "d0_ci95": [r.ci95_lo, r.ci95_hi], "reported_blocks": r.reported_blocks,
                         "reported_largest_m3": r.reported_largest_m3, "median_blocks": r.predicted_blocks,
                         "p05_blocks": r.predicted_blocks_p05, "p95_blocks": r.predicted_blocks_p95,
                         "median_largest_m3": r.predicted_largest_m3, "share_within_tolerance": r.share_within_tolerance})
    return pd.DataFrame(rows)


def _ci(c) -> str:
    return "[" + ", ".join("open" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}" for x in c) + "]"


def run_offline(directory, replicates: int, csv=None, out=print) -> pd.DataFrame:
    """The table of :func:`compare` for a calibrate-field ``directory`` (written to ``csv`` when given),
    one printed line per row; ValueError for a directory without histories.csv."""
    path = Path(directory) / "histories.csv"
    if not path.is_file():
        raise ValueError(f"{path} not found (run rockfrag calibrate-field --out {directory} first)")
    if replicates < 1:
        raise ValueError(f"--replicates must be >= 1, got {replicates}")
    t = compare(records_from_histories(path), replicates)
    if csv:
        t.to_csv(csv, index=False)
    for r in t.itertuples():
        out(f"{r.t10_rule:16s} {r.fit:38s} {r.event:10s} d0 {r.d0_m:.3g} m {_ci(r.d0_ci95):22s} blocks "
            f"{r.median_blocks:6.0f} [{r.p05_blocks:.0f}, {r.p95_blocks:.0f}] (field {r.reported_blocks:.0f}), "
            f"largest {r.median_largest_m3:.3g} m3 (field {r.reported_largest_m3:g}), within both "
            f"tolerances {100 * r.share_within_tolerance:.0f} % of replicates")
    return t
