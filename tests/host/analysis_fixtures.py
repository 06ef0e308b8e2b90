"""Synthetic run directories in the run-directory format (params.json, run.json, fragments.csv, fines.csv,
and completed.json with the record of the tables, as a scene writes it: :func:`seal_run`).

Not YADE output: a run's current distribution is built as the mixture
Fc ~ w Fu + (1 - w) F0 (Br close to w), w drawn from a known saturation law, so the
analysis can be exercised end to end and its fits checked against known constants. Fu is
the analysis's default, all mass finer than dm (``ultimate="hardin"``: the broken mass is
one fines class below dm), the model's progeny at t10 = A (``ultimate="model"``), or the
fractal one (``ultimate="fractal"``).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from workflows.analysis.distributions import DEFAULT_ULTIMATE
from workflows.run.rundir import outputs_record

DENSITY = {"hs_sandstone": 2930.0, "limestone": 2710.0, "ls_sandstone": 2650.0}


def write_run(run_dir, lithology, block_size_m, height_m, seed, w, fractal_dimension=2.5, status="completed",
              fines_below_ratio=0.1, n_bins=40, d_min_ratio=1e-3, ultimate=DEFAULT_ULTIMATE):
    """One run directory whose fragments+fines follow (1 - w) block + w Fu, by mass."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    rho = DENSITY.get(lithology, 2700.0)
    d0 = block_size_m  # the block's d_eq is its nominal size here
    v0 = math.pi / 6 * d0 ** 3
    m0 = rho * v0
    params = dict(scene="rockfall", lithology=lithology, block_size_m=block_size_m, height_m=height_m, seed=seed,
                  material=dict(name=lithology, density_kg_per_m3=rho), block_volume_m3=v0)
    (run_dir / "params.json").write_text(json.dumps(params))
    (run_dir / "run.json").write_text(json.dumps(dict(status=status, seed=seed)))
    rows, fines = [], []
    w = float(np.clip(w, 0.0, 1.0))
    # the surviving core: mass (1 - w) m0
    if w < 1:
        rows.append(((1 - w) * v0, 0))
    edges = np.geomspace(d_min_ratio * d0, d0, n_bins + 1)
    if ultimate == "hardin":                      # all broken mass finer than dm: one fines class
        fines.append(dict(event=0, time_s=0.01, parent_id=0, class_upper_m=d_min_ratio * d0, mass_kg=w * m0))
        fu = np.zeros_like(edges)
    elif ultimate == "model":
        from breakage_plugin import load_material, progeny_passing
        fu = progeny_passing(edges / d0, load_material(lithology).t10_max, load_material(lithology))
    else:
        fu = (edges / d0) ** (3 - fractal_dimension)
    fu[0] = 0.0  # everything below dm in the first bin
    for k in range(n_bins):
        mass = w * m0 * (fu[k + 1] - fu[k])
        if mass <= 0:
            continue
        lo, hi = edges[k], edges[k + 1]
        if hi <= fines_below_ratio * d0:
            fines.append(dict(event=0, time_s=0.01, parent_id=0, class_upper_m=hi, mass_kg=mass))
            continue
        d = math.sqrt(lo * hi)
        vol_one = math.pi / 6 * d ** 3
        n = max(1, int(round(mass / rho / vol_one)))
        rows += [(mass / rho / n, 1)] * n
    rng = np.random.default_rng(seed)
    vol = np.array([r[0] for r in rows])
    df = pd.DataFrame(dict(id=np.arange(len(rows)) + 1, parent_id=[-1 if g == 0 else 0 for _, g in rows],
                           generation=[g for _, g in rows], volume_m3=vol, mass_kg=vol * rho,
                           d_eq_m=np.cbrt(6 * vol / math.pi)))
    for c in ("x_m", "y_m", "z_m", "vx_m_per_s", "vy_m_per_s", "vz_m_per_s"):
        df[c] = rng.normal(size=len(df))
    df.to_csv(run_dir / "fragments.csv", index=False)
    if fines:
        pd.DataFrame(fines).to_csv(run_dir / "fines.csv", index=False)
    (run_dir / "energy.csv").write_text("step,time_s,ke_rock_j\n0,0.0,1.0\n")
    if status == "completed":
        seal_run(run_dir, initial_rock_mass_kg=m0)
    return run_dir


def seal_run(run_dir, initial_rock_mass_kg=None) -> dict:
    """Write completed.json with the record of the run's tables (sha256, rows, mass; the scene's
    yade_scripts/output_record.py makes the same one) and, given the initial rock mass, its balance."""
    run_dir = Path(run_dir)
    outputs = outputs_record(run_dir)
    marker = {"status": "completed", "outputs": outputs}
    if initial_rock_mass_kg is not None:
        final = math.fsum(outputs[t].get("mass_kg", 0.0) for t in ("fragments.csv", "fines.csv") if t in outputs)
        marker["mass_balance"] = {"initial_rock_mass_kg": initial_rock_mass_kg, "final_rock_mass_kg": final,
                                  "rel": (final - initial_rock_mass_kg) / initial_rock_mass_kg}
    (run_dir / "completed.json").write_text(json.dumps(marker))
    return marker


SAT = {"hs_sandstone": (0.35, 0.03), "limestone": (0.6, 0.05), "ls_sandstone": (0.5, 0.02)}


def write_study(root, lithologies=("hs_sandstone", "limestone", "ls_sandstone"), sizes=(0.5, 1.0, 2.0, 4.0),
                heights=(1, 2, 4, 10, 25, 50, 100, 200), replicates=2, noise=0.1, seed=0):
    """A grid of synthetic runs; Br of each ~ a(1 - exp(-b l)) times lognormal noise (SAT constants)."""
    root = Path(root)
    rng = np.random.default_rng(seed)
    dirs = []
    for lith in lithologies:
        a, b = SAT[lith]
        for D in sizes:
            for h in heights:
                for r in range(replicates):
                    w = a * (1 - math.exp(-b * h / D)) * math.exp(rng.normal(0, noise))
                    dirs.append(write_run(root / f"{lith}_D{D:g}_h{h:g}_r{r}", lith, D, float(h), 100 + r, w))
    return dirs
