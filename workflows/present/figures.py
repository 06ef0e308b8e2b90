"""Figures of an analysis, as PNG and SVG (matplotlib's Agg canvas, no pyplot state).

Each function takes the breakage table (one row per run, see ``analysis.BREAKAGE_COLUMNS``)
and the fits dict (``fits.json``) and writes ``<stem>.png`` and ``<stem>.svg`` atomically.
When a fit could not be made, the figure still shows the data and says
"fit not possible: <reason>".
"""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from scipy import stats

from ..analysis.fits import PAPER, power_law, saturation, weibull_plotting_positions
from .canvas import save_figure

__all__ = ["make_all_figures", "fig_br_vs_l", "fig_eta_collapse", "fig_sensitivity", "fig_weibull",
           "fig_br_histograms", "fig_size_distributions", "lithology_label"]

_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"]
_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]


def lithology_label(name: str) -> str:
    """Human label of a lithology from data/materials.toml (the name itself if unknown)."""
    try:
        from breakage_plugin import load_material
        return load_material(name).label
    except Exception:  # unknown name or table not available: show the name
        return str(name)


def _style(liths):
    return {l: (_COLORS[i % len(_COLORS)], _MARKERS[i % len(_MARKERS)]) for i, l in enumerate(liths)}


def _new(figsize=(6.4, 4.6), ncols=1, nrows=1, **kw):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _lithology_axes(breakage: pd.DataFrame, figsize=(6.4, 4.6)):
    """(figure, its one axes, the lithologies in name order, their (colour, marker))."""
    fig, ax = _new(figsize=figsize)
    liths = sorted(breakage["lithology"].unique())
    return fig, ax[0, 0], liths, _style(liths)


def _fit_fail_text(ax, lines, loc="upper left", width=90):
    """The "fit not possible: <reason>" notes, wrapped, drawn beneath the data (zorder) so no point is hidden."""
    if not lines:
        return
    x, ha = (0.02, "left") if "left" in loc else (0.98, "right")
    y, va = (0.98, "top") if "upper" in loc else (0.02, "bottom")
    text = "\n".join(textwrap.fill(t, width, subsequent_indent="  ") for t in lines)
    ax.text(x, y, text, transform=ax.transAxes, ha=ha, va=va, fontsize=8, color="0.2", zorder=0.5,
            bbox=dict(boxstyle="round", fc="#fff4e0", ec="#d08000", alpha=0.8))


def _fmt_ci(p, fmt=".3g"):
    lo, hi = p.get("ci95", [None, None])
    if lo is None or hi is None:
        return f"{p['value']:{fmt}}"
    return f"{p['value']:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"


def _free_corner(ax, xy, avoid_top=False, w=0.3, h=0.32):
    """Inset bounds (axes fraction) in the corner holding the fewest data points."""
    corners = {"upper left": [0.08, 0.64, w, h], "lower right": [0.68, 0.1, w, h],
               "upper right": [0.68, 0.64, w, h], "lower left": [0.08, 0.1, w, h]}
    if avoid_top:  # the fit-failure note sits at the top left
        corners["upper left"] = [0.08, 0.45, w, h]
    if not xy:
        return corners["lower right" if avoid_top else "upper left"]
    ax.figure.canvas.draw()  # settle the autoscaled limits
    pts = ax.transLimits.transform(np.asarray(xy, dtype=float))  # data -> axes fraction
    def count(b):
        x0, y0, ww, hh = b
        return int(np.sum((pts[:, 0] > x0 - 0.05) & (pts[:, 0] < x0 + ww + 0.05) &
                          (pts[:, 1] > y0 - 0.05) & (pts[:, 1] < y0 + hh + 0.1)))
    return min(corners.values(), key=count)  # ties: the first (upper left)


def _log_ticks(ax, axis="x"):
    """Plain numbers on a log axis (1, 10, 100 or 20, 30 ... when it spans less than 2 decades)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter
    a = ax.xaxis if axis == "x" else ax.yaxis
    lo, hi = ax.get_xlim() if axis == "x" else ax.get_ylim()
    a.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))

    def minor(v, _):  # label 2, 3 and 5 times a power of ten only
        if v <= 0:
            return ""
        mant = v / 10 ** math.floor(math.log10(v) + 1e-12)
        return f"{v:g}" if any(abs(mant - k) < 1e-6 for k in (2, 3, 5)) else ""
    a.set_minor_formatter(FuncFormatter(minor) if lo > 0 and hi / lo < 30 else NullFormatter())


def _l_axis(ax, l):
    if len(l) and np.all(np.asarray(l) > 0):
        ax.set_xscale("log")
    ax.set_xlabel("length ratio l = h/D (-)")


def _empty(ax, what="no completed runs"):
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="0.4")


# --------------------------------------------------------------------------- figures
def fig_br_vs_l(breakage: pd.DataFrame, fits: dict, stem) -> list[Path]:
    """Br against l per lithology, with the fitted saturation curves Br = a(1 - exp(-b l))."""
    fig, ax, liths, style = _lithology_axes(breakage, figsize=(9.0, 4.6))
    fails = []
    for lith in liths:
        sub = breakage[breakage["lithology"] == lith]
        c, mk = style[lith]
        ax.plot(sub["l"], sub["Br"], mk, color=c, ms=5, alpha=0.8, label=f"{lithology_label(lith)} (n={len(sub)})")
        fit = fits.get("saturation", {}).get(lith, {})
        if fit.get("ok"):
            l = sub["l"].to_numpy(float)
            lo = l[l > 0].min() / 2 if np.any(l > 0) else 1e-3
            xs = np.geomspace(lo, l.max() * 1.5, 200)
            a, b = fit["params"]["a"]["value"], fit["params"]["b"]["value"]
            ax.plot(xs, saturation(xs, a, b), "--", color=c, lw=1.5,
                    label=f"fit a = {a:.3g}, b = {b:.3g}, R² = {fit['r2']:.3f}" if fit["r2"] is not None
                    else f"fit a = {a:.3g}, b = {b:.3g}")
        else:
            fails.append(f"{lithology_label(lith)}: fit not possible: {fit.get('reason', 'no fit')}")
    if not liths:
        _empty(ax)
    _l_axis(ax, breakage["l"])
    if ax.get_xscale() == "log":
        _log_ticks(ax)
    ax.set_ylabel("relative breakage Br (-)")
    ax.set_title("Relative breakage against length ratio")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # outside: "best" put it over the points of a full grid
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    _fit_fail_text(ax, fails)
    return save_figure(fig, stem)


def fig_eta_collapse(breakage: pd.DataFrame, fits: dict, stem) -> list[Path]:
    """eta = Br/[1 - exp(-Bp)] against l, all lithologies, with the master curve (Eq. 13)."""
    fig, ax, liths, style = _lithology_axes(breakage)
    for lith in liths:
        sub = breakage[breakage["lithology"] == lith]
        c, mk = style[lith]
        ax.plot(sub["l"], sub["eta"], mk, color=c, ms=5, alpha=0.8, label=lithology_label(lith))
    l = breakage["l"].to_numpy(float)
    lpos = l[l > 0]
    xs = np.geomspace(lpos.min(), lpos.max(), 200) if lpos.size and lpos.max() > lpos.min() else \
        np.geomspace(0.25, 400, 200)
    mc = fits.get("master_curve", {})
    fails = []
    if mc.get("ok"):
        k1, k2 = mc["params"]["k1"], mc["params"]["k2"]
        ax.plot(xs, power_law(xs, k1["value"], k2["value"]), "-", color="k", lw=1.8,
                label=f"this study: k1 = {_fmt_ci(k1)}, k2 = {_fmt_ci(k2)}, R² = {mc['r2']:.3f}")
    else:
        fails.append(f"master curve: fit not possible: {mc.get('reason', 'no fit')}")
    p = PAPER["master_curve"]
    ax.plot(xs, power_law(xs, p["k1"], p["k2"]), "--", color="0.45", lw=1.5,
            label=f"paper: k1 = {p['k1']}, k2 = {p['k2']} (R² > {p['r2_min']})")
    if not liths:
        _empty(ax)
    _l_axis(ax, l)
    if ax.get_xscale() == "log":
        _log_ticks(ax)
    ax.set_ylabel("normalised breakage index η = Br / [1 − exp(−Bp)] (-)")
    ax.set_title("Collapse on the master curve η = k1 l^k2")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="best")
    _fit_fail_text(ax, fails, loc="lower left")
    return save_figure(fig, stem)


def fig_sensitivity(breakage: pd.DataFrame, fits: dict, stem, l_values=None) -> list[Path]:
    """Br = eta(l) [1 - exp(-Bp)] against Bp for several l: fitted (solid) and paper (dashed)."""
    fig, ax = _new(figsize=(7.8, 4.6))
    ax = ax[0, 0]
    if l_values is None:
        l_values = [1, 5, 25, 100, 400]
    bp_max = max(3.0, float(breakage["Bp"].max()) * 1.2) if len(breakage) else 3.0
    bp = np.linspace(0, bp_max, 200)
    mc = fits.get("master_curve", {})
    p = PAPER["master_curve"]
    norm = LogNorm(min(l_values), max(l_values))
    cmap = matplotlib.colormaps["viridis"]
    for lv in l_values:
        c = cmap(0.85 * norm(lv))  # stop before viridis' pale yellow end
        if mc.get("ok"):
            e = power_law(lv, mc["params"]["k1"]["value"], mc["params"]["k2"]["value"])
            ax.plot(bp, e * -np.expm1(-bp), "-", color=c, lw=1.6, label=f"l = {lv:g}")
        ax.plot(bp, power_law(lv, p["k1"], p["k2"]) * -np.expm1(-bp), "--", color=c, lw=1.1,
                label=None if mc.get("ok") else f"l = {lv:g} (paper)")
    if len(breakage):
        ax.plot(breakage["Bp"], breakage["Br"], "o", color="0.3", ms=3.5, alpha=0.6, label="runs")
    ax.plot([], [], "-", color="0.3", label="this study's master curve")
    ax.plot([], [], "--", color="0.3", label="paper (k1 = 0.32, k2 = −0.15)")
    if not mc.get("ok"):
        _fit_fail_text(ax, [f"master curve: fit not possible: {mc.get('reason', 'no fit')}"], loc="upper left")
    ax.set_xlabel("potential breakage Bp (-)")
    ax.set_ylabel("relative breakage Br (-)")
    ax.set_title("Sensitivity: Br = η(l) [1 − exp(−Bp)]")
    ax.grid(True, alpha=0.3)
    ax.set_xlim(0, bp_max)
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return save_figure(fig, stem)


def fig_weibull(breakage: pd.DataFrame, fits: dict, stem) -> list[Path]:
    """Linearised Weibull plot ln ln(1/Ps) against ln Br per lithology, inset m against g h."""
    fig, ax, liths, style = _lithology_axes(breakage, figsize=(8.2, 4.8))
    fails = []
    xy = []  # data in data coordinates, to place the inset where it hides nothing
    for lith in liths:
        c, mk = style[lith]
        b = np.sort(breakage.loc[breakage["lithology"] == lith, "Br"].to_numpy(float))
        b = b[np.isfinite(b) & (b > 0)]
        if b.size:
            y = np.log(-np.log1p(-weibull_plotting_positions(b.size)))
            ax.plot(np.log(b), y, mk, color=c, ms=5, alpha=0.8, label=f"{lithology_label(lith)} (n={b.size})")
            xy += list(zip(np.log(b), y))
        fit = fits.get("weibull_linearised", {}).get(lith, {})
        if fit.get("ok"):
            m, br0 = fit["params"]["m"]["value"], fit["params"]["Br0"]["value"]
            xs = np.linspace(np.log(b).min(), np.log(b).max(), 50)
            ax.plot(xs, m * xs - m * math.log(br0), "-", color=c, lw=1.4,
                    label=f"m = {m:.3g}, Br0 = {br0:.3g}, R² = {fit['r2']:.3f}")
        else:
            fails.append(f"{lithology_label(lith)}: fit not possible: {fit.get('reason', 'no fit')}")
    if not liths:
        _empty(ax)
    ax.set_xlabel("ln Br (-)")
    ax.set_ylabel("ln ln(1/Ps) (-)")
    ax.set_title("Weibull linearisation (Bernard median rank)")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    _fit_fail_text(ax, fails)
    pts = fits.get("weibull_m_vs_energy", {}).get("points", [])
    ins = ax.inset_axes(_free_corner(ax, xy, avoid_top=bool(fails)))
    # x: mean g h of the lithology's runs; on a grid shared by all lithologies these are equal,
    # and the inset then uses the lithology's Emin,ref (Table 3) instead (labelled so)
    e = [p_["energy_j_per_kg"] for p_ in pts]
    use_emin = len(pts) > 1 and np.ptp(e) < 1e-9 * max(1.0, abs(e[0])) and \
        all(math.isfinite(p_.get("e_min_ref_j_per_kg") or float("nan")) for p_ in pts)
    xkey, xlabel = ("e_min_ref_j_per_kg", "Emin,ref (J/kg)") if use_emin else ("energy_j_per_kg", "mean g h (J/kg)")
    for pnt in pts:
        c, mk = style.get(pnt["lithology"], ("k", "o"))
        lo, hi = pnt.get("m_ci95") or [None, None]
        yerr = [[pnt["m"] - lo], [hi - pnt["m"]]] if lo is not None and hi is not None else None
        ins.errorbar([pnt[xkey]], [pnt["m"]], yerr=yerr, fmt=mk, color=c, ms=4, capsize=2)
    if not pts:
        ins.text(0.5, 0.5, "no m", transform=ins.transAxes, ha="center", va="center", fontsize=7)
    if pts:  # long bootstrap intervals (few runs) must not squash the points
        ms = np.array([p_["m"] for p_ in pts], dtype=float)
        ins.set_ylim(0, 1.6 * np.nanmax(ms) if np.nanmax(ms) > 0 else 1)
    ins.set_xlabel(xlabel, fontsize=7)
    ins.set_ylabel("m (-)", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.grid(True, alpha=0.3)
    return save_figure(fig, stem)


def fig_br_histograms(breakage: pd.DataFrame, fits: dict, stem) -> list[Path]:
    """Histogram of Br per lithology with the fitted Weibull densities (MLE solid, linearised dashed)."""
    liths = sorted(breakage["lithology"].unique())
    n = max(1, len(liths))
    fig, axes = _new(figsize=(4.0 * n, 3.6), ncols=n, sharey=False)
    style = _style(liths)
    if not liths:
        _empty(axes[0, 0])
    for k, lith in enumerate(liths):
        ax = axes[0, k]
        c, _ = style[lith]
        b = breakage.loc[breakage["lithology"] == lith, "Br"].to_numpy(float)
        b = b[np.isfinite(b)]
        ax.hist(b, bins=max(3, min(15, int(round(math.sqrt(max(b.size, 1)))) + 1)), density=True, color=c,
                alpha=0.45, edgecolor=c, label=f"runs (n={b.size})")
        xs = np.linspace(max(1e-6, 0.0), max(b.max() * 1.3, 1e-3) if b.size else 1.0, 300)
        fails = []
        mle = fits.get("weibull_mle", {}).get(lith, {})
        if mle.get("ok"):
            m, lam = mle["params"]["m"]["value"], mle["params"]["lambda"]["value"]
            ax.plot(xs, stats.weibull_min.pdf(xs, m, 0, lam), "-", color="k", lw=1.5,
                    label=f"MLE m = {m:.3g}, λ = {lam:.3g}")
        else:
            fails.append(f"MLE fit not possible: {mle.get('reason', 'no fit')}")
        lin = fits.get("weibull_linearised", {}).get(lith, {})
        if lin.get("ok"):
            m, br0 = lin["params"]["m"]["value"], lin["params"]["Br0"]["value"]
            ax.plot(xs, stats.weibull_min.pdf(xs, m, 0, br0), "--", color="0.4", lw=1.2,
                    label=f"linearised m = {m:.3g}, Br0 = {br0:.3g}")
        ax.set_title(lithology_label(lith), fontsize=10)
        ax.set_xlabel("relative breakage Br (-)")
        if k == 0:
            ax.set_ylabel("probability density (-)")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
        _fit_fail_text(ax, fails, loc="lower right", width=40)
    return save_figure(fig, stem)


def fig_size_distributions(breakage: pd.DataFrame, dists, stem) -> list[Path]:
    """Cumulative mass passing against d (log x) for every run, one panel per lithology.

    ``dists`` is a list of (row, RunDistributions). Fc (fragments plus fines) is coloured
    by l; F0 (the block) dotted and Fu (the analysis's ultimate distribution) dashed, in grey, for each block size.
    """
    liths = sorted({row["lithology"] for row, _ in dists})
    n = max(1, len(liths))
    fig, axes = _new(figsize=(4.3 * n + 0.8, 3.8), ncols=n, sharey=True)
    ls = np.array([row["l"] for row, _ in dists], dtype=float)
    lpos = ls[ls > 0]
    norm = LogNorm(lpos.min(), lpos.max()) if lpos.size and lpos.max() > lpos.min() else Normalize(0, max(1, ls.max(initial=1)))
    cmap = matplotlib.colormaps["viridis"]
    if not liths:
        _empty(axes[0, 0])
    for k, lith in enumerate(liths):
        ax = axes[0, k]
        seen_d0 = set()
        for row, d in dists:
            if row["lithology"] != lith:
                continue
            fc = d.Fc.copy()
            fc[-1] = 1.0  # at dM all the mass passes (F on the grid is "strictly finer")
            ax.plot(d.sizes_m, fc, "-", color=cmap(norm(max(row["l"], 1e-12))), lw=1.0, alpha=0.85)
            key = round(d.d_max_m, 9)
            if key not in seen_d0:
                seen_d0.add(key)
                ax.plot(d.sizes_m, d.Fu, "--", color="0.5", lw=1.0, label=f"Fu ({d.ultimate})" if len(seen_d0) == 1 else None)
                ax.plot([d.d_min_m, d.d_max_m, d.d_max_m], [0, 0, 1], ":", color="0.3", lw=1.2,
                        label="F0 (block)" if len(seen_d0) == 1 else None)
        ax.set_xscale("log")
        ax.set_xlabel("equivalent diameter d (m)")
        if k == 0:
            ax.set_ylabel("cumulative mass passing F (-)")
        ax.set_title(lithology_label(lith), fontsize=10)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    sm = ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes[0, :].tolist(), label="length ratio l = h/D (-)", shrink=0.9)
    fig.suptitle("Fragment size distributions Fc (fragments + fines) per run", fontsize=10)
    return save_figure(fig, stem)


def make_all_figures(breakage: pd.DataFrame, fits: dict, dists, fig_dir) -> list[Path]:
    """All figures of the analysis into ``fig_dir``; returns the written paths."""
    fig_dir = Path(fig_dir)
    out = []
    out += fig_br_vs_l(breakage, fits, fig_dir / "br_vs_l")
    out += fig_eta_collapse(breakage, fits, fig_dir / "eta_collapse")
    out += fig_sensitivity(breakage, fits, fig_dir / "sensitivity_br_bp")
    out += fig_weibull(breakage, fits, fig_dir / "weibull")
    out += fig_br_histograms(breakage, fits, fig_dir / "br_histograms")
    out += fig_size_distributions(breakage, dists, fig_dir / "size_distributions")
    return out
