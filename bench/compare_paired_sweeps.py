"""Two sweeps of the same grid at two fidelities, compared run by run (paired by point and seed).

    .venv/bin/python bench/compare_paired_sweeps.py REF_SWEEP_DIR NEW_SWEEP_DIR [--csv FILE]

Runs are matched by (lithology, D, h, seed) from their params.json. With ``draws =
"independent"`` the generators depend on the case and the seed only, not on fidelity knobs
(yade_scripts/draws.py), so a pair shares its block shape and strengths: a difference is the
knob's own effect. Per pair: YADE CPU seconds and steps of each run; E1, the largest specific
stressing energy of the intact block (J/kg, events.csv: the energy breakage is decided on),
relative error; whether the block broke in each; Br (the analysis's default Fu), fines fraction
and largest fragment's mass fraction, absolute differences; the median and farthest piece's travel
from the first contact point, in D (workflows/analysis/fate.py; broken blocks only), differences.
Printed: the medians and the 5-95 % range of the errors, per lithology and in all, the agreement on which blocks broke,
and the total CPU of each sweep. ``--csv`` writes the per-pair table.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.analysis.analyze import AnalysisOptions, analyze_run  # noqa: E402
from workflows.run.rundir import read_run_json  # noqa: E402
from workflows.analysis.fate import fate_row  # noqa: E402
from workflows.analysis.run_measures import first_block_event_energy  # noqa: E402

KEY = ("lithology", "block_size_m", "height_m", "seed")


def completed_runs(sweep_dir: Path) -> dict:
    """{(lithology, D_m, h_m, seed): run_dir} of the sweep's completed runs."""
    out = {}
    for rd in sorted((Path(sweep_dir) / "runs").iterdir()):
        info = read_run_json(rd) or {}
        if info.get("status") != "completed":
            continue
        p = json.loads((rd / "params.json").read_text())
        out[tuple(p[k] for k in KEY)] = rd
    return out


def run_row(rd: Path) -> dict:
    """Cost and outcome of one completed run."""
    info = read_run_json(rd) or {}
    row, _ = analyze_run(rd, AnalysisOptions(figures=False))
    brk = json.loads((rd / "breakage.json").read_text()) if (rd / "breakage.json").is_file() else {}
    e1, _ = first_block_event_energy(rd)
    fate = fate_row(rd, float(json.loads((rd / "params.json").read_text())["block_size_m"]))
    return {"cpu_s": float(info.get("cpu_s", np.nan)), "steps": info.get("steps"),
            "end": (info.get("summary") or {}).get("end_reason"), "E1_j_per_kg": e1,
            "broke": int(brk.get("n_breakages", 0) > 0), "Br": float(row["Br"]),
            "fines": float(row["fines_fraction"]), "largest": float(row["largest_fragment_fraction"]),
            "travel": float(fate["median_travel_D"]), "farthest": float(fate["farthest_travel_D"])}


def pair_table(ref_dir: Path, new_dir: Path) -> pd.DataFrame:
    ref, new = completed_runs(ref_dir), completed_runs(new_dir)
    rows = []
    for key in sorted(set(ref) & set(new)):
        a, b = run_row(ref[key]), run_row(new[key])
        rows.append({**dict(zip(("lithology", "D_m", "h_m", "seed"), key)),
                     **{f"{k}_ref": v for k, v in a.items()}, **{f"{k}_new": v for k, v in b.items()}})
    t = pd.DataFrame(rows)
    if len(t):
        t["E1_rel_err"] = t["E1_j_per_kg_new"] / t["E1_j_per_kg_ref"] - 1
        for k in ("Br", "fines", "largest", "travel", "farthest"):
            t[f"d_{k}"] = t[f"{k}_new"] - t[f"{k}_ref"]
    return t


def _spread(x: pd.Series, pct: bool = False) -> str:
    x = x.dropna()
    if not len(x):
        return "-"
    q = np.percentile(x, [50, 5, 95]) * (100 if pct else 1)
    unit = "%" if pct else ""
    return f"{q[0]:+.3g}{unit} [{q[1]:+.3g}, {q[2]:+.3g}]"


def summary(t: pd.DataFrame) -> str:
    lines = [f"{'group':14s} {'pairs':>5s} {'CPU ref s':>10s} {'CPU new s':>10s} {'ratio':>6s} "
             f"{'E1 rel err median [5, 95 %]':>30s} {'broke ref/new/both':>18s} "
             f"{'dBr median [5, 95 %]':>24s} {'d fines':>24s} {'d largest':>24s} {'d median travel (D)':>24s}"]
    groups = [(lith, g) for lith, g in t.groupby("lithology")] + [("all", t)]
    for name, g in groups:
        both = int(((g["broke_ref"] == 1) & (g["broke_new"] == 1)).sum())
        lines.append(f"{name:14s} {len(g):5d} {g['cpu_s_ref'].sum():10.0f} {g['cpu_s_new'].sum():10.0f} "
                     f"{g['cpu_s_ref'].sum() / g['cpu_s_new'].sum():6.2f} {_spread(g['E1_rel_err'], True):>30s} "
                     f"{int(g['broke_ref'].sum()):>6d}/{int(g['broke_new'].sum())}/{both:<6d} "
                     f"{_spread(g['d_Br']):>24s} {_spread(g['d_fines']):>24s} {_spread(g['d_largest']):>24s} "
                     f"{_spread(g['d_travel']):>24s}")
    flips = t[t["broke_ref"] != t["broke_new"]]
    lines.append(f"blocks that broke in one run of a pair only: {len(flips)} of {len(t)}")
    for _, r in flips.iterrows():
        lines.append(f"  {r['lithology']} D {r['D_m']:g} m h {r['h_m']:g} m seed {r['seed']}: broke ref {r['broke_ref']}, "
                     f"new {r['broke_new']}; E1 {r['E1_j_per_kg_ref']:.4g} -> {r['E1_j_per_kg_new']:.4g} J/kg")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("ref", type=Path, help="sweep directory of the reference fidelity")
    ap.add_argument("new", type=Path, help="sweep directory of the other fidelity")
    ap.add_argument("--csv", type=Path, help="write the per-pair table here")
    a = ap.parse_args(argv)
    t = pair_table(a.ref, a.new)
    if not len(t):
        print("no completed run in both sweeps", file=sys.stderr)
        return 2
    if a.csv:
        t.to_csv(a.csv, index=False)
    print(summary(t))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
