"""Measures of one completed run beside Br: d50, energy closure, the block's main stressing event.

The quantities the accuracy study compares across fidelity settings (``studies/accuracy.py``)
and the benchmarks print (``bench/``): :func:`measure` gives them all for one run directory.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..run.rundir import read_run_json
from .analyze import AnalysisOptions, analyze_run


def d50_m(dist) -> float:
    """Mass-median size (m) of the current distribution (fragments and fines), log interpolation."""
    F, x = np.asarray(dist.Fc, float), np.log(np.asarray(dist.sizes_m, float))
    if not np.any(F >= 0.5):
        return float("nan")
    i = int(np.argmax(F >= 0.5))
    if i == 0:
        return float(np.exp(x[0]))
    f0, f1 = F[i - 1], F[i]
    t = (0.5 - f0) / (f1 - f0) if f1 > f0 else 0.0
    return float(np.exp(x[i - 1] + t * (x[i] - x[i - 1])))


def energy_closure(run_dir: Path) -> float:
    """(final - initial) / initial of kinetic + potential + stored elastic + dissipated energy
    (dashpot, friction, viscous damping) from energy.csv; the rest went with the fines and
    into fracture (breakage replaces bodies: their energy at that moment leaves the books)."""
    e = pd.read_csv(run_dir / "energy.csv")
    tot = pd.Series(0.0, index=e.index)
    for c in ("ke_rock_j", "ke_impactor_j", "ke_bed_j", "pe_rock_j", "pe_impactor_j", "pe_bed_j",
              "elastic_rock_contacts_j", "dashpot_dissipated_j"):
        if c in e:
            tot += e[c]
    for c in e.columns:
        if c.startswith("yade_") and c not in ("yade_kinetic", "yade_gravWork", "yade_elastPotential") and \
                ("Dissip" in c or "Damp" in c):
            tot += e[c]
    ke0 = float(e["ke_rock_j"].iloc[0])
    return float((tot.iloc[-1] - tot.iloc[0]) / ke0) if ke0 > 0 else float("nan")


def first_block_event_energy(run_dir: Path) -> tuple[float, float]:
    """(largest specific stressing energy of the original block's events (J/kg), its Emin (J/kg))
    from events.csv (generation 0 rows); NaN if the run recorded none.

    This is the continuous quantity the breakage decision is taken on (Pb grows with E - Emin,
    docs/breakage-model.md), so its error shows a knob's effect even where Br is 0 or saturated.
    """
    path = Path(run_dir) / "events.csv"
    if not path.is_file():
        return float("nan"), float("nan")
    ev = pd.read_csv(path)
    ev = ev[ev["generation"] == 0] if "generation" in ev else ev.iloc[0:0]
    if not len(ev):
        return float("nan"), float("nan")
    i = ev["specific_energy_j_per_kg"].idxmax()
    return float(ev.loc[i, "specific_energy_j_per_kg"]), float(ev.loc[i, "e_min_j_per_kg"])


def measure(run_dir: Path) -> dict:
    """Br (full range and resolved), d50, counts, closures, steps, wall time and first-block event
    energy of one completed run."""
    opt = AnalysisOptions(figures=False)
    row, dist = analyze_run(run_dir, opt)  # a block ground entirely to fines included
    info = read_run_json(run_dir) or {}
    loop = info.get("loop") or {}
    return {"Br": float(row["Br"]), "Br_resolved": float(row["Br_resolved"]), "d50_m": d50_m(dist),
            "n_fragments": int(row["n_fragments"]),
            "largest_fragment_fraction": float(row["largest_fragment_fraction"]),
            "mass_closure_rel": float(row["mass_balance_rel"]), "energy_closure_rel": energy_closure(run_dir),
            "steps": info.get("steps"), "wall_s": float(loop.get("loop_wall_s", info.get("wall_s", math.nan))),
            "cpu_s": float(loop.get("loop_cpu_s", math.nan)),
            **dict(zip(("e_event_j_per_kg", "e_min_j_per_kg"), first_block_event_energy(run_dir)))}
