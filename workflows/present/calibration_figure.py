"""The calibration figure (like the paper's Fig. 4): Pb against specific energy, and the size
distribution at the level nearest 3 J, each beside the model (paper Eqs. 6-10).

Takes the tables of ``studies.calibration`` (pb_curve.csv, psd_3J.csv as DataFrames);
docs/calibration.md shows it with the command that makes it.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

import breakage_plugin as bp

from .canvas import pyplot, save_figure


def _log_panel(ax, ylim, xlabel: str, ylabel: str, title: str) -> None:
    """A panel of the figure: log x axis, a fraction on y, its labels, grid and legend."""
    ax.set_xscale("log")
    ax.set_ylim(*ylim)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")


def plot_calibration(pb: pd.DataFrame, psd: pd.DataFrame, out_base, reference: pd.DataFrame | None = None,
                     emin_scaling: str = "vogel_peukert", psd_energy_j: float = 3.0) -> list:
    """The calibration figure (like the paper's Fig. 4), ``out_base``.png and .svg.

    Panel a: Pb against nominal specific energy per lithology (markers with
    Wilson 95% bars) and the model curve (paper Eqs. 6-8) per lithology and
    particle size; reference data (if given: columns specific_energy_j_per_kg,
    trials, breaks) as open squares. Panel b: the mass passing against size
    ratio at the 3 J level: mean over broken trials, a band min-max, and the
    model curve (Eq. 10 at the trials' mean t10).
    """
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    groups = list(pb.groupby(["lithology", "particle_size_m"], sort=True))
    for i, ((lith, d), g) in enumerate(groups):
        c = colors[i % len(colors)]
        mat = bp.load_material(lith)
        e = g["specific_energy_j_per_kg"].to_numpy()
        yerr = np.vstack([g["pb"] - g["pb_lo95"], g["pb_hi95"] - g["pb"]])
        ax.errorbar(e, g["pb"], yerr=yerr, fmt="o", color=c, capsize=3,
                    label=f"{lith}, d = {d * 1000:g} mm: simulated (Wilson 95%)")
        if "pb_model_at_event_energy" in g and np.isfinite(g["pb_model_at_event_energy"]).any():
            ax.plot(e, g["pb_model_at_event_energy"], "x", color=c, ms=7,
                    label=f"{lith}: model Pb at the energy the particle absorbed (trial mean)")
        ee = np.geomspace(max(e.min() / 3, 1e-3), e.max() * 2, 300)
        ax.plot(ee, bp.breakage_probability(ee, np.full(ee.shape, d), mat, emin_scaling=emin_scaling), "-",
                color=c, lw=1.2, label=f"{lith}, d = {d * 1000:g} mm: model Eqs. 6-8")
    if reference is not None and len(reference):
        ax.plot(reference["specific_energy_j_per_kg"], reference["breaks"] / reference["trials"], "ks",
                mfc="none", ms=7, label="reference data (user file)")
    _log_panel(ax, (-0.03, 1.03), "specific impact energy E (J/kg), ball energy / particle mass",
               "breakage probability Pb (–)", f"a  Pb against specific energy (Emin scaling: {emin_scaling})")
    for i, ((lith, d), g) in enumerate(psd.groupby(["lithology", "particle_size_m"], sort=True)):
        c = colors[i % len(colors)]
        x = g["size_m"].to_numpy() * 1000
        if np.isfinite(g["passing_mean"]).any():
            bx.fill_between(x, g["passing_min"], g["passing_max"], color=c, alpha=0.15)
            bx.plot(x, g["passing_mean"], "o-", color=c, ms=4,
                    label=f"{lith}, d = {d * 1000:g} mm: mean of {int(g['n_trials'].iloc[0])} broken trials "
                          f"(band: min-max)")
            bx.plot(x, g["passing_model"], "--", color=c, lw=1,
                    label=f"{lith}: model Eq. 10 at mean t10 = {g['t10_model_mean'].iloc[0]:.3f}")
        else:
            bx.plot([], [], "o", color=c, label=f"{lith}, d = {d * 1000:g} mm: no trial broke at this level")
    e3 = psd["ball_energy_j"].iloc[0] if len(psd) else psd_energy_j
    _log_panel(bx, (-0.02, 1.02), "size (mm)", "cumulative mass passing (–)",
               f"b  fragment size distribution at {e3:.2f} J (ball energy)")
    fig.tight_layout()
    paths = save_figure(fig, out_base)
    plt.close(fig)
    return paths
