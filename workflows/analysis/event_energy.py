"""The intact block's stressing energy E1 under both event rules, per run (from event_rules.csv).

E1 is the largest event of the original block (generation 0) under a rule; a run tracks the
block with the rule breakage uses and with the other one beside it
(``breakage_plugin/events.py``), on the same contact samples, so the two are paired
exactly. E1 / (g h) is the share of the block's specific fall energy that reached it in
its main event. Events closed because the block broke or the run ended are flagged
(``truncated``).

    rockfrag event-energy RUNS_DIR [--out table.csv]
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from ..core.physics import G_M_PER_S2
__all__ = ["intact_event_energies", "event_energy_table", "summary_lines"]


def intact_event_energies(run_dir) -> dict:
    """{rule: (E1 J/kg, number of events, E1 truncated?)} of one run directory; {} without event_rules.csv."""
    path = Path(run_dir) / "event_rules.csv"
    if not path.is_file():
        return {}
    ev = pd.read_csv(path)
    out = {}
    for rule, g in ev.groupby("rule"):
        i = g["specific_energy_j_per_kg"].idxmax()
        out[rule] = (float(g.loc[i, "specific_energy_j_per_kg"]), int(len(g)), bool(g.loc[i, "truncated"]))
    return out


def event_energy_table(run_dirs) -> pd.DataFrame:
    """One row per run: lithology, D, h, seed, and per rule E1, E1 / (g h), events, truncated."""
    rows = []
    for rd in sorted(Path(r) for r in run_dirs):
        try:
            p = json.loads((rd / "params.json").read_text())
        except (OSError, ValueError):
            continue
        e = intact_event_energies(rd)
        if not e or "block_size_m" not in p:
            continue
        gh = G_M_PER_S2 * float(p["height_m"])
        row = {"run": rd.name, "lithology": p["lithology"], "block_size_m": p["block_size_m"],
               "height_m": p["height_m"], "seed": p["seed"], "primary_rule": p["breakage"].get("event_rule")}
        for rule, (e1, n, trunc) in e.items():
            row[f"e1_{rule}_j_per_kg"] = e1
            row[f"e1_{rule}_over_gh"] = e1 / gh if gh > 0 else math.nan
            row[f"n_events_{rule}"] = n
            row[f"e1_{rule}_truncated"] = trunc
        rows.append(row)
    return pd.DataFrame(rows)


def summary_lines(df: pd.DataFrame) -> list:
    """The table's E1 / (g h) columns per run and, per column, median and range."""
    cols = [c for c in df.columns if c.endswith("_over_gh")]
    lines = [df[["lithology", "block_size_m", "height_m", "seed"] + cols].to_string(index=False)] if len(df) else []
    for c in cols:
        lines.append(f"{c}: median {df[c].median():.4f}, range {df[c].min():.4f} - {df[c].max():.4f}")
    return lines
