"""Where a run's pieces went, how it ended, and where its energy went (one row per run).

Read from a finished run directory: fragments.csv (each body's final state: ``state`` "rest",
"moving", "run_out" or "left_domain", ``travel_m`` from the block's first contact point to where it
came to rest, in the bed or, having left it, on the ground beyond), completed.json
(``end_reason``, ``cut``, the summary's energy budget) and ledger.csv (breakages, and those the
run's end made: ``checked_after_step`` 0). Distances in metres and in block sizes D.

>>> import math
>>> travel_stats([0.5, 1.0, 3.0], [1.0, 1.0, 2.0], [(0.5, 0.0), (1.0, 0.0), (3.0, 0.0)], 1.0)["median_travel_D"]
1.0
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

#: the columns :func:`fate_row` adds to breakage.csv
FATE_COLUMNS = ["status", "end_reason", "n_breakages", "breakages_at_run_end", "n_refinements",
                "median_travel_m", "median_travel_D", "mass_median_travel_m", "farthest_travel_m", "farthest_travel_D",
                "cloud_spread_m", "n_run_out", "n_left_domain", "n_moving_at_end", "budget_residual_rel",
                "n_energy_check_failed", "max_energy_change_rel"]


def travel_stats(travel_m, mass_kg, xy_m, D_m: float) -> dict:
    """Median (by count and by mass), farthest travel, and the spread of the pieces' final horizontal
    positions (RMS distance from their mass centroid), m and in units of D."""
    t = np.asarray(travel_m, dtype=float)
    m = np.asarray(mass_kg, dtype=float)
    if t.size == 0:
        return {"median_travel_m": math.nan, "median_travel_D": math.nan, "mass_median_travel_m": math.nan,
                "farthest_travel_m": math.nan, "farthest_travel_D": math.nan, "cloud_spread_m": math.nan}
    order = np.argsort(t)
    cum = np.cumsum(m[order]) / m.sum()
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    c = (m[:, None] * xy).sum(axis=0) / m.sum()
    spread = float(np.sqrt((m * ((xy - c) ** 2).sum(axis=1)).sum() / m.sum()))
    med = float(np.median(t))
    return {"median_travel_m": med, "median_travel_D": med / D_m,
            "mass_median_travel_m": float(t[order][np.searchsorted(cum, 0.5)]),
            "farthest_travel_m": float(t.max()), "farthest_travel_D": float(t.max()) / D_m, "cloud_spread_m": spread}


def _travel_from_first_breakage(frag: pd.DataFrame, led: pd.DataFrame, summary: dict) -> pd.DataFrame:
    """fragments.csv's travel from the contact point of the first breakage, for a run whose block broke
    before the monitor's first check saw its contacts and whose monitor did not yet take that point
    as the first contact (``first_contact_xyz_m`` null, ``travel_m`` empty: run directories made
    before yade_scripts/rockfall.py's ``_first_breakage``); pieces still in the bed only (the horizontal distance, as the
    engine writes it). Unchanged where the run has a first contact point or no breakage.

    >>> f = pd.DataFrame({"x_m": [3.0], "y_m": [4.0], "state": ["rest"], "travel_m": [math.nan]})
    >>> _travel_from_first_breakage(f, pd.DataFrame({"contact_x_m": [0.0], "contact_y_m": [0.0]}), {})["travel_m"].tolist()
    [5.0]
    """
    if summary.get("first_contact_xyz_m") is not None or not len(led) or not {"contact_x_m", "contact_y_m"} <= set(led):
        return frag
    x0, y0 = float(led["contact_x_m"].iloc[0]), float(led["contact_y_m"].iloc[0])
    frag = frag.copy()
    inside = frag["state"].isin(["rest", "moving"])
    frag.loc[inside, "travel_m"] = np.hypot(frag["x_m"] - x0, frag["y_m"] - y0)[inside]
    return frag


def fate_row(run_dir, D_m: float, status: str | None = None) -> dict:
    """The :data:`FATE_COLUMNS` of one run (NaN where the run has no such record, e.g. a drop-weight)."""
    run_dir = Path(run_dir)
    marker = json.loads((run_dir / "completed.json").read_text())
    summary = marker.get("summary") or {}
    frag = pd.read_csv(run_dir / "fragments.csv")
    row = {k: math.nan for k in FATE_COLUMNS}
    row.update(status=status or ("cut" if marker.get("cut") else "completed"),
               end_reason=marker.get("end_reason") or summary.get("end_reason"))
    led_path = run_dir / "ledger.csv"
    led = pd.read_csv(led_path) if led_path.is_file() and led_path.stat().st_size else pd.DataFrame()
    row["n_breakages"] = int(len(led))
    if len(led) and "checked_after_step" in led:
        row["breakages_at_run_end"] = int((led["checked_after_step"] == 0).sum())
        row["n_refinements"] = int((led.get("cause", pd.Series(dtype=str)) == "refinement").sum())
    elif not len(led):
        row["breakages_at_run_end"] = row["n_refinements"] = 0
    if len(led) and "energy_ok" in led:   # each replacement's check (yade_scripts/breakage/ledger.py)
        row["n_energy_check_failed"] = int((led["energy_ok"] != 1).sum())
        row["max_energy_change_rel"] = float(led["energy_change_rel"].max())
    elif not len(led):
        row["n_energy_check_failed"] = 0
    if "travel_m" in frag and len(frag) and not frag["travel_m"].notna().any():
        frag = _travel_from_first_breakage(frag, led, summary)
    if "travel_m" in frag and frag["travel_m"].notna().any():
        pieces = frag if int(len(led)) else frag.iloc[0:0]      # a block that never broke has no pieces
        row.update(travel_stats(pieces["travel_m"], pieces["mass_kg"], pieces[["x_m", "y_m"]].to_numpy(), D_m))
        row["n_run_out"] = int((frag["state"] == "run_out").sum())
        row["n_left_domain"] = int((frag["state"] == "left_domain").sum())
        row["n_moving_at_end"] = int((frag["state"] == "moving").sum())
    budget = summary.get("energy_budget")
    if budget and budget.get("initial_kinetic_j"):
        row["budget_residual_rel"] = float(budget["residual_j"]) / float(budget["initial_kinetic_j"])
    return row


def fate_summary(breakage: pd.DataFrame) -> dict:
    """What the study's report prints about how its runs ended and where the pieces went (issue 24's
    checks): runs ended by physics and cut, breakages the run's end made (it must be 0: every
    breakage happens while the run goes on), and over the broken blocks the median (and smallest)
    of each run's median fragment travel from the first contact point, in D, with how many broken
    runs have it below 1 D. Cut runs are counted apart and left out of the travel numbers.

    >>> df = pd.DataFrame({"status": ["completed", "completed", "cut"], "n_breakages": [2, 0, 1],
    ...                    "breakages_at_run_end": [0, 0, 1], "median_travel_D": [1.5, math.nan, 0.2]})
    >>> s = fate_summary(df)
    >>> (s["n_runs"], s["n_cut"], s["breakages_at_run_end"], s["n_broken_ended_by_physics"], s["median_travel_D"])
    (3, 1, 1, 1, 1.5)
    """
    df = breakage
    n = int(len(df))
    if not n or "status" not in df:
        return {"n_runs": n}
    cut = df["status"] == "cut"
    broken = df["n_breakages"].fillna(0) > 0
    kept = df[broken & ~cut]
    travel = kept["median_travel_D"].dropna()
    failed, gain, residual = (df.get(c, pd.Series(dtype=float)).dropna()
                              for c in ("n_energy_check_failed", "max_energy_change_rel", "budget_residual_rel"))
    energy = {"n_runs_energy_checked": int(len(failed)), "n_energy_check_failed": int(failed.sum()),
              "max_energy_change_rel": float(gain.max()) if len(gain) else None,
              "budget_residual_rel_range": [float(residual.min()), float(residual.max())] if len(residual) else None}
    return {**energy, "n_runs": n, "n_cut": int(cut.sum()), "n_ended_by_physics": int((~cut).sum()),
            "n_broken": int(broken.sum()), "n_broken_ended_by_physics": int(len(kept)),
            "breakages": int(df["n_breakages"].fillna(0).sum()),
            "breakages_at_run_end": int(df["breakages_at_run_end"].fillna(0).sum()),
            "n_broken_with_pieces": int(len(travel)),
            "median_travel_D": float(travel.median()) if len(travel) else None,
            "min_median_travel_D": float(travel.min()) if len(travel) else None,
            "n_broken_below_1D": int((travel < 1.0).sum())}


def fate_lines(s: dict) -> list[str]:
    """The summary of :func:`fate_summary` in two plain lines (study's final lines and report)."""
    if not s or "n_cut" not in s:
        return []
    lines = [f"runs: {s['n_ended_by_physics']} ended by physics, {s['n_cut']} cut by the time guard "
             f"(tabulated, never fitted); breakages: {s['breakages']}, of them made by a run's end: "
             f"{s['breakages_at_run_end']}"]
    if s.get("median_travel_D") is not None:
        lines.append(f"fragments of the {s['n_broken_ended_by_physics']} broken blocks that ended by physics "
                     f"({s.get('n_broken_with_pieces', '?')} with pieces above the fragment cut-off, the others all "
                     f"fines): median fragment travel from the first contact {s['median_travel_D']:.2f} D (median over "
                     f"runs; smallest {s['min_median_travel_D']:.2f} D; {s['n_broken_below_1D']} run(s) below 1 D)")
    else:
        lines.append("fragments: no broken block ended by physics")
    if s.get("n_runs_energy_checked"):
        gain = s.get("max_energy_change_rel")
        rng = s.get("budget_residual_rel_range")
        lines.append(f"energy (ledger.csv's energy_ok, potential energy included): {s['n_energy_check_failed']} of "
                     f"{s['breakages']} replacements fail the check"
                     + (f"; the largest change of a replacement's energy {gain:+.2g} of the parent's kinetic + "
                        "elastic energy" if gain is not None else "")
                     + (f"; the runs' budget residuals {rng[0]:+.1%} to {rng[1]:+.1%} of the block's initial kinetic energy"
                        if rng else ""))
    return lines
