"""A run's energy budget through time (workflows/analysis/budget_series.py): where the block's energy
is at every record, stacked, and below it the residual as a share of the energy in, so that the
moment energy was made or lost unmeasured can be read off (docs/scenes.md, "Energy budget")."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.budget_series import budget_series
from .canvas import pyplot, save_figure

#: the sinks stacked, in order, with their colours (those of the end-of-run bars, energy_budget_figure.py)
STACKED = (("kinetic", "kinetic_j", "#1f77b4"), ("elastic", "elastic_j", "#aec7e8"),
           ("work on ground", "work_on_ground_j", "#8c564b"), ("contact losses", "contact_losses_j", "#ff7f0e"),
           ("left bed", "left_bed_j", "#c49c94"), ("fracture work", "fracture_work_j", "#d62728"),
           ("fines", "fines_j", "#9467bd"))


def read_series(run_dir) -> pd.DataFrame | None:
    """:func:`budget_series` of a run directory's energy.csv, ledger.csv and fragments.csv (None without
    energy.csv)."""
    run_dir = Path(run_dir)
    if not (run_dir / "energy.csv").is_file():
        return None

    def table(name):
        p = run_dir / name
        return pd.read_csv(p) if p.is_file() and p.stat().st_size else None

    energy = table("energy.csv")
    if energy is None or not len(energy):
        return None
    return budget_series(energy, table("ledger.csv"), table("fragments.csv"))


def draw_budget_series(series: pd.DataFrame, stem, title: str = "Energy through the run") -> list[Path]:
    """Stacked sinks (kJ) and the residual (% of the energy in) against time (log axis, from the first
    record after the start); writes ``stem.png`` and ``stem.svg`` and returns the paths."""
    s = series[series["time_s"] > 0]
    if not len(s):
        raise ValueError("the energy series has no record after t = 0")
    bad = [k for k in series.columns if not np.isfinite(series[k].to_numpy(dtype=float)).all()]
    if bad:
        raise ValueError(f"the energy series has values that are not finite in {', '.join(bad)}")
    t = s["time_s"].to_numpy()
    e_in = float(series["kinetic_j"].iloc[0]) + np.maximum(0.0, -s["potential_change_j"].to_numpy())
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    top.stackplot(t, *[s[k].to_numpy() / 1e3 for _, k, _ in STACKED], labels=[n for n, _, _ in STACKED],
                  colors=[c for _, _, c in STACKED], linewidth=0)
    top.plot(t, e_in / 1e3, color="black", linewidth=1.0, label="energy in (m g h + potential lost)")
    top.set_ylabel("energy (kJ)", fontsize=8)
    top.set_title(title, fontsize=10)
    stacked_top = float(np.max(sum(s[k].to_numpy() for _, k, _ in STACKED)))
    top.set_ylim(0.0, 1.35 * max(stacked_top, float(e_in.max())) / 1e3)    # room for the legend above the stack
    top.legend(fontsize=7, ncol=4, loc="upper center", frameon=False)
    bottom.plot(t, 100.0 * s["residual_j"].to_numpy() / e_in, color="#444444", linewidth=1.0)
    bottom.axhline(0.0, color="#999999", linewidth=0.5)
    bottom.set_ylabel("residual (% of in)", fontsize=8)
    bottom.set_xlabel("time (s)", fontsize=8)
    bottom.set_xscale("log")
    for ax in (top, bottom):
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    try:
        return save_figure(fig, stem)
    finally:
        plt.close(fig)
