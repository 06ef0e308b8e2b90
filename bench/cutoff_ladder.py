"""The fragment cut-off ladder of docs/convergence.md: one row per run, and each run against the finest
cut-off of its block (same h, seed, breakage draws and base grain).

    .venv/bin/python bench/cutoff_ladder.py RUN_DIR_OR_PARENT [...] [--csv FILE]

Per run (completed or cut): h, seed, the cut-off over D, the breakage draws (``stream`` or ``lineage``,
yade_scripts/draws.py), the base's grain factor (the filter rule ties it to the cut-off unless it is given), Br (the analysis's default, full range) and Br_resolved (over the simulated
sizes), the fines' and the largest piece's mass fractions, pieces, breakages, the run's end, its
loop CPU (run.json ``loop.loop_cpu_s``), E1 (the block's largest event energy) and the median piece's
travel (D; compare it only between runs of one ``max_time_s``: Br, fines and the largest piece are
settled once the breakages are over, the pieces' places are not). Printed below: each run's differences from the finest cut-off of its group. Only
lineage draws pair the runs beyond their first breakage (docs/convergence.md, the cut-off).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.analysis.analyze import AnalysisOptions, analyze_run  # noqa: E402
from workflows.analysis.run_measures import first_block_event_energy  # noqa: E402
from workflows.run.rundir import read_run_json  # noqa: E402

GROUP = ["h_m", "seed", "draws", "base_grain_factor"]
COMPARED = ["Br", "Br_resolved", "fines_fraction", "largest_fragment_fraction", "median_travel_D"]


def run_dirs(paths) -> list:
    """The completed or cut runs among ``paths`` and their children (unfinished and failed runs left out)."""
    out = []
    for p in map(Path, paths):
        for d in [p] + sorted(c for c in p.iterdir() if c.is_dir()):
            if (d / "params.json").is_file() and (read_run_json(d) or {}).get("status") in ("completed", "cut"):
                out.append(d)
    return out


def run_row(rd: Path) -> dict:
    p = json.loads((rd / "params.json").read_text())
    info = read_run_json(rd) or {}
    row, _ = analyze_run(rd, AnalysisOptions(figures=False))
    summ = info.get("summary") or {}
    d_m = float(p["block_size_m"])
    return {"h_m": float(p["height_m"]), "seed": int(p["seed"]),
            "min_fragment_D": round(float(p["breakage"]["min_fragment_size_m"]) / d_m, 6),
            "draws": (p.get("draws") or {}).get("breakage", "stream"),
            "base_grain_factor": float((p.get("fidelity") or {}).get("bed_base_grain_factor", float("nan"))),
            "max_time_s": float(p.get("max_time_s", float("nan"))),
            **{k: row.get(k) for k in ("Br", "Br_resolved", "fines_fraction", "largest_fragment_fraction",
                                       "n_fragments", "n_breakages")},
            "end_reason": summ.get("end_reason"), "status": info.get("status"), "end_time_s": summ.get("end_time_s"),
            "loop_cpu_s": (info.get("loop") or {}).get("loop_cpu_s"), "e1_j_per_kg": first_block_event_energy(rd)[0],
            "n_moving_at_end": row.get("n_moving_at_end"), "median_travel_D": row.get("median_travel_D"),
            "run_dir": str(rd)}


def against_finest(t: pd.DataFrame) -> pd.DataFrame:
    """Each run's differences from the run of the smallest cut-off of its (h, seed, draws, base) group."""
    rows = []
    for _, g in t.groupby(GROUP):
        ref = g.loc[g["min_fragment_D"].idxmin()]
        for _, r in g.iterrows():
            rows.append({**{k: r[k] for k in GROUP}, "min_fragment_D": r["min_fragment_D"],
                         "finest_D": ref["min_fragment_D"],
                         **{f"d_{k}": (r[k] - ref[k]) if pd.notna(r[k]) and pd.notna(ref[k]) else None
                            for k in COMPARED}})
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", help="run directories or their parents")
    ap.add_argument("--csv", type=Path, help="write the per-run table here")
    a = ap.parse_args(argv)
    dirs = run_dirs(a.paths)
    if not dirs:
        print("no run directory among " + " ".join(a.paths), file=sys.stderr)
        return 2
    t = pd.DataFrame([run_row(d) for d in dirs]).sort_values(GROUP + ["min_fragment_D"],
                                                                 ascending=[True] * len(GROUP) + [False])
    if a.csv:
        t.drop(columns=["run_dir"]).to_csv(a.csv, index=False)
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(t.drop(columns=["run_dir"]).to_string(index=False, float_format=lambda x: f"{x:.4g}"))
        print()
        print(against_finest(t).to_string(index=False, float_format=lambda x: f"{x:+.3f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
