"""The field calibration's figure: log-likelihood profiles, predicted counts and largest blocks vs Table 1."""
from __future__ import annotations

import numpy as np

from ..analysis import field_validation as fv
from ..analysis.field_fit import CHI2_1_95, FAMILIES, FieldFit
from .canvas import pyplot, save_figure

__all__ = ["plot_field_fit"]


def plot_field_fit(fit: FieldFit, out_base) -> list:
    """(a) log-likelihood profiles per event and shared; (b) predicted count and (c) largest block vs Table 1."""
    plt = pyplot()
    fams = list(fit.fits)
    fig, axes = plt.subplots(len(fams), 3, figsize=(13, 3.6 * len(fams)), squeeze=False)
    events = fit.settings["events"]
    obs = {n: (fv.load_events()[n].rbsd_measured_blocks, fv.load_events()[n].max_measured_volume_m3) for n in events}
    colors = dict(zip(events, ("C0", "C1", "C2", "C3")))
    for row, fam_name in zip(axes, fams):
        fam = FAMILIES[fam_name]
        p = fit.profile[fit.profile.family == fam_name]
        ax = row[0]
        tot = None
        for n in events:
            q = p[p.event == n].sort_values("value")
            ax.plot(q.value, q.loglik - q.loglik.max(), "-", color=colors[n], label=f"{n} alone")
            tot = q.loglik.to_numpy() if tot is None else tot + q.loglik.to_numpy()
        q = p[p.event == events[0]].sort_values("value")
        ax.plot(q.value, tot - np.nanmax(tot), "k-", lw=2, label="shared (all events)")
        ax.axhline(-CHI2_1_95 / 2, color="grey", ls=":", lw=1)
        ax.set_ylim(-15, 1)
        if fam.log_scale:
            ax.set_xscale("log")
        ax.set_xlabel(f"{fam_name}: {fam.parameter}")
        ax.set_ylabel("log-likelihood - max")
        ax.legend(fontsize=7)
        for k, (col, lab, j) in enumerate((("median_blocks", "pieces >= smallest measured vol.", 0),
                                           ("median_largest_m3", "largest piece (m3)", 1))):
            ax = row[1 + k]
            for n in events:
                q = p[p.event == n].sort_values("value")
                lo = "p05_blocks" if j == 0 else "p05_largest_m3"
                hi = "p95_blocks" if j == 0 else "p95_largest_m3"
                ax.plot(q.value, q[col], "-", color=colors[n], label=f"{n} (median, 5-95%)")
                ax.fill_between(q.value, q[lo], q[hi], color=colors[n], alpha=0.15)
                ax.axhline(obs[n][j], color=colors[n], ls="--", lw=1)
            v = fit.fits[fam_name]["shared"]["value"]
            if v is not None:
                ax.axvline(v, color="k", lw=1)
            ax.set_yscale("log")
            if fam.log_scale:
                ax.set_xscale("log")
            ax.set_xlabel(f"{fam_name}: {fam.parameter}")
            ax.set_ylabel(lab + " (dashed: Table 1)", fontsize=9)
            ax.legend(fontsize=7)
    fig.suptitle("Field calibration of the size law on Table 1 (offline criterion on recorded impacts, "
                 "synthetic IBSDs; first breakage only)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return save_figure(fig, out_base)
