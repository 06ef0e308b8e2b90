"""The same rockfall points in two engines, side by side (docs/engines.md).

:func:`run_measures` reads one completed rockfall run directory (either engine: the same files)
into the quantities the comparison sets side by side:

* ``e1_j_per_kg``: the block's first stressing event's specific energy (events.csv, the first row of
  generation 0; NaN when it had none above the logging floor), and ``e1_over_gh`` = E1 / (g h);
* ``broke``: the block broke (ledger.csv has a row), ``n_breakages``;
* ``ecum_stressing_j_per_kg``: for a broken block, Ecum of its whole stressing (families.csv, the
  block's own family: damage + the energy at breakage + the work on its fragments since, per unit
  of its mass, less Emin; docs/breakage-model.md). Under the default event rule a block breaks as
  soon as its work so far reaches its strength, so its E1 is set by the strength it drew (the same
  in both engines) and this is the broken block's energy that the engines can disagree on;
* ``rebound_ratio``: the fastest upward motion of the block's centroid after its first contact
  over the impact speed, while the block is whole (energy.csv: z = pe_rock / (m g) per record,
  its rate between records); ``rebound_height_m`` = (ratio v)^2 / (2 g), the ballistic height of
  that motion (the runs end before the block comes down again);
* ``br``, ``fines_fraction``, ``largest_fragment_fraction``, ``n_fragments``: the analysis'
  (``analysis.analyze.analyze_run``, Hardin's ultimate distribution as ``rockfrag analyze``);
* ``cpu_per_body_step_us``: the run's step loop CPU time over steps x bodies (completed.json);
* ``cut``: a physical run end stopped by the time guard (completed.json ``cut``): the pair stays in
  the pairs table, marked, and is left out of the medians per point and of the summary, which
  counts it (no compared number rests on a cut run).

:func:`compare` joins two sets of runs on (lithology, D, h, seed) and gives each measure of both
engines and their difference; :func:`point_table` the medians per point.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.physics import G_M_PER_S2
from ..run.rundir import read_params, read_run_json
from .analyze import AnalysisOptions, analyze_run

KEY = ("lithology", "block_size_m", "height_m", "seed")
MEASURES = ("e1_j_per_kg", "e1_over_gh", "broke", "n_breakages", "ecum_stressing_j_per_kg", "rebound_ratio",
            "rebound_height_m", "br", "fines_fraction", "largest_fragment_fraction", "n_fragments",
            "cpu_per_body_step_us")


def _first_block_event(run_dir: Path) -> float:
    p = run_dir / "events.csv"
    if not p.is_file():
        return math.nan
    with open(p) as fh:
        for row in csv.DictReader(fh):
            if int(row["generation"]) == 0:
                return float(row["specific_energy_j_per_kg"])
    return math.nan


def _stressing_ecum(run_dir: Path) -> float:
    """Ecum of the block's whole stressing: its own family's row of families.csv (NaN if none)."""
    led, fam = run_dir / "ledger.csv", run_dir / "families.csv"
    if not (led.is_file() and fam.is_file()):
        return math.nan
    with open(led) as fh:
        first = next(csv.DictReader(fh), None)
    if first is None:
        return math.nan
    with open(fam) as fh:
        for row in csv.DictReader(fh):
            if int(row["family_root"]) == int(first["parent_id"]):
                return float(row["family_e_cum_j_per_kg"])
    return math.nan


def _rebound_ratio(run_dir: Path, mass_kg: float, v_impact: float, g: float, t_contact) -> float:
    e = pd.read_csv(run_dir / "energy.csv")
    e = e[e["n_rock"] == 1]
    if t_contact is not None:
        e = e[e["time_s"] >= float(t_contact)]
    if len(e) < 2:
        return math.nan
    z = e["pe_rock_j"].to_numpy() / (mass_kg * g)
    t = e["time_s"].to_numpy()
    vz = np.diff(z) / np.diff(t)
    return float(max(vz.max(), 0.0) / v_impact) if v_impact > 0 else math.nan


def run_measures(run_dir) -> dict:
    """The measures of one completed rockfall run (module doc)."""
    run_dir = Path(run_dir)
    info = read_run_json(run_dir) or {}
    params = read_params(run_dir)
    done = json.loads((run_dir / "completed.json").read_text())
    g = float(params.get("gravity_m_per_s2", G_M_PER_S2))
    D, h = float(params["block_size_m"]), float(params["height_m"])
    mass = float(params["material"]["density_kg_per_m3"]) * math.pi / 6.0 * D ** 3
    v = float(params["impact_velocity_m_per_s"])
    row, _ = analyze_run(run_dir, AnalysisOptions())
    e1 = _first_block_event(run_dir)
    ledger = run_dir / "ledger.csv"
    n_brk = max(sum(1 for _ in open(ledger)) - 1, 0) if ledger.is_file() else 0
    loop = done.get("loop", {})
    steps, bodies = loop.get("loop_steps"), loop.get("n_bodies")
    cost = loop["loop_cpu_s"] / (steps * bodies) * 1e6 if steps and bodies else math.nan
    ratio = _rebound_ratio(run_dir, mass, v, g, (done.get("summary") or {}).get("first_contact_time_s"))
    return {"engine": info.get("engine", params.get("engine", "yade")), "lithology": params["lithology"],
            "block_size_m": D, "height_m": h, "seed": int(params["seed"]), "e1_j_per_kg": e1,
            "e1_over_gh": e1 / (g * h), "broke": int(n_brk > 0), "n_breakages": n_brk,
            "ecum_stressing_j_per_kg": _stressing_ecum(run_dir), "rebound_ratio": ratio,
            "rebound_height_m": (ratio * v) ** 2 / (2.0 * g) if math.isfinite(ratio) else math.nan,
            "br": float(row.get("Br", math.nan)), "fines_fraction": float(row.get("fines_fraction", math.nan)),
            "largest_fragment_fraction": float(row.get("largest_fragment_fraction", math.nan)),
            "n_fragments": int(row.get("n_fragments", 0)), "cpu_per_body_step_us": cost,
            "end_reason": (done.get("summary") or {}).get("end_reason"),
            "cut": int(bool(done.get("cut") or (done.get("summary") or {}).get("cut"))), "run_dir": str(run_dir)}


def measure_runs(run_dirs) -> pd.DataFrame:
    return pd.DataFrame([run_measures(d) for d in run_dirs])


def compare(a: pd.DataFrame, b: pd.DataFrame, names=("yade", "liggghts")) -> pd.DataFrame:
    """One row per point and seed both sets ran: each measure of both and b - a (``d_<measure>``)."""
    m = a.merge(b, on=list(KEY), suffixes=tuple(f"_{n}" for n in names))
    for k in MEASURES:
        m[f"d_{k}"] = m[f"{k}_{names[1]}"] - m[f"{k}_{names[0]}"]
    m["either_cut"] = ((m.get(f"cut_{names[0]}", 0) == 1) | (m.get(f"cut_{names[1]}", 0) == 1)).astype(int)
    return m


def uncut(m: pd.DataFrame) -> pd.DataFrame:
    """The pairs where neither run was cut by its time guard."""
    return m[m["either_cut"] == 0] if "either_cut" in m else m


def point_table(m: pd.DataFrame, names=("yade", "liggghts")) -> pd.DataFrame:
    """Medians over the seeds of each point (lithology, D, h), both engines side by side."""
    cols = {f"{k}_{n}": "median" for k in MEASURES for n in names}
    cols.update({f"broke_{n}": "sum" for n in names})
    m = uncut(m)
    out = m.groupby(["lithology", "block_size_m", "height_m"]).agg({**cols, "seed": "count"})
    return out.rename(columns={"seed": "n_seeds"}).reset_index()


def summary(m: pd.DataFrame, names=("yade", "liggghts")) -> dict:
    """Over all pairs: agreement of the outcome, medians of the measures and of their ratios."""
    a, b = names
    n_cut = int(m["either_cut"].sum()) if "either_cut" in m else 0
    m = uncut(m)
    both = m[(m[f"broke_{a}"] == 0) & (m[f"broke_{b}"] == 0)]
    broke = m[(m[f"broke_{a}"] == 1) & (m[f"broke_{b}"] == 1)]
    def med(col, frame=m):
        v = frame[col].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else math.nan
    return {"pairs": int(len(m)), "pairs_left_out_cut": n_cut, "outcome_agrees": int((m[f"broke_{a}"] == m[f"broke_{b}"]).sum()),
            f"broke_{a}": int(m[f"broke_{a}"].sum()), f"broke_{b}": int(m[f"broke_{b}"].sum()),
            "e1_ratio_median": med("e1_ratio", m.assign(e1_ratio=m[f"e1_j_per_kg_{b}"] / m[f"e1_j_per_kg_{a}"])),
            "e1_ratio_median_unbroken": med("e1_ratio", both.assign(e1_ratio=both[f"e1_j_per_kg_{b}"]
                                                                      / both[f"e1_j_per_kg_{a}"])),
            "ecum_stressing_ratio_median_broken": med("r", broke.assign(
                r=broke[f"ecum_stressing_j_per_kg_{b}"] / broke[f"ecum_stressing_j_per_kg_{a}"])),
            f"e1_over_gh_median_{a}": med(f"e1_over_gh_{a}"), f"e1_over_gh_median_{b}": med(f"e1_over_gh_{b}"),
            f"rebound_ratio_median_unbroken_{a}": med(f"rebound_ratio_{a}", both),
            f"rebound_ratio_median_unbroken_{b}": med(f"rebound_ratio_{b}", both),
            "br_abs_diff_median": float(np.nanmedian(np.abs(m["d_br"]))) if len(m) else math.nan,
            f"cpu_per_body_step_us_median_{a}": med(f"cpu_per_body_step_us_{a}"),
            f"cpu_per_body_step_us_median_{b}": med(f"cpu_per_body_step_us_{b}")}
