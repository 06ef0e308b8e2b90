"""A short Markdown report (``report.md``): figures and fitted constants beside the paper's.

The differences from the paper are stated plainly: whether the paper's value lies inside
this study's 95 % interval, and by how much the estimates differ.
"""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from breakage_plugin import DEFAULT_T10_RULE, load_material

from ..analysis.analyze import RESOLVED_D_MIN_D
from ..analysis.fate import fate_lines
from ..analysis.fits import PAPER
from ..core.atomic_io import write_text_atomic
from ..scene.fidelity import departures

__all__ = ["write_report", "render_report"]


def _g(x, fmt=".3g"):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:{fmt}}"


def _ci(p):
    lo, hi = (p.get("ci95") or [None, None])
    return f"[{_g(lo)}, {_g(hi)}]" if lo is not None and hi is not None else "n/a"


def _against(p, paper_value, name):
    v = p["value"]
    lo, hi = (p.get("ci95") or [None, None])
    diff = v - paper_value
    rel = f" ({100 * diff / abs(paper_value):+.0f} %)" if paper_value else ""
    if lo is None or hi is None:
        where = "no interval available"
    elif lo <= paper_value <= hi:
        where = "the paper's value lies inside the 95 % interval"
    else:
        where = "the paper's value lies OUTSIDE the 95 % interval"
    return f"{name} = {_g(v)} against the paper's {paper_value:g}: difference {diff:+.3g}{rel}; {where}."


def _r2_text(f) -> str:
    lo, hi = (f.get("r2_ci95") or [None, None])
    ci = f" [{_g(lo, '.3f')}, {_g(hi, '.3f')}]" if lo is not None and hi is not None else ""
    return f"{_g(f.get('r2'), '.4f')}{ci}"


def master_curve_evidence(breakage: pd.DataFrame) -> list[str]:
    """What the runs say about eta = k1 l^k2 (paper Eq. 13), from breakage.csv alone.

    With F0 a single block and Fc, Fu on a fixed relative size range, Bp (Eq. 12) is the
    same for every run of a lithology, so eta = Br / (1 - exp(-Bp)) is Br times a constant
    per lithology and follows Br: a Br that rises with l gives a rising eta (k2 >= 0).
    The lines state the measured spread of Bp and of eta / Br per lithology and the rank
    correlation (Spearman) of Br and of eta with l.
    """
    from scipy import stats

    if not len(breakage) or not {"Bp", "eta", "Br", "l"} <= set(breakage.columns):
        return []

    def fmt(r):
        return f"{r.statistic:+.2f} [{r.pvalue:.2g}]" if r is not None else "n/a"

    L = ["| lithology | n | Bp min | Bp max | η/Br min | η/Br max | Spearman ρ(Br, l) [p] | Spearman ρ(η, l) [p] |",
         "|---|---|---|---|---|---|---|---|"]
    spreads = []      # relative spread of Bp within each lithology
    for lith, g in breakage.groupby("lithology"):
        pos = g[g["Br"] > 0]
        ratio = pos["eta"] / pos["Br"]
        rb = stats.spearmanr(g["l"], g["Br"]) if g["l"].nunique() > 1 and g["Br"].nunique() > 1 else None
        re_ = stats.spearmanr(g["l"], g["eta"]) if g["l"].nunique() > 1 and g["eta"].nunique() > 1 else None
        L.append(f"| {lith} | {len(g)} | {g['Bp'].min():.6g} | {g['Bp'].max():.6g} | "
                 f"{_g(ratio.min() if len(ratio) else None, '.6g')} | {_g(ratio.max() if len(ratio) else None, '.6g')} | "
                 f"{fmt(rb)} | {fmt(re_)} |")
        spreads.append(g["Bp"].max() / g["Bp"].min() - 1 if g["Bp"].min() > 0 else float("nan"))
    spread = float(pd.Series(spreads).max())
    L += ["", f"Bp varies by at most {100 * spread:.2g} % within a lithology: with a single-block F0 and a fixed "
          "relative size range it is a constant of the lithology, so η = Br/[1 − exp(−Bp)] is Br times a "
          "constant and rises wherever Br rises with l. A master curve with k2 < 0 (the paper's −0.15) needs η "
          "to fall with l, i.e. Br to fall with l at fixed Bp; where ρ(Br, l) > 0 above, η rises with l in "
          "that lithology (ρ(η, l) has the same sign), which k2 < 0 cannot describe.", ""]
    return L


def _fig(figure_names, stem, caption):
    if f"{stem}.png" not in figure_names:
        return f"*(figure {stem} not made)*\n"
    return f"![{caption}](figures/{stem}.png)\n\n*{caption}* ([SVG](figures/{stem}.svg))\n"


def _data_notes(breakage: pd.DataFrame) -> list[str]:
    """Plain statements about the data that affect how the fits read."""
    if not len(breakage):
        return []
    out = []
    n_over = int((breakage["Br"] > 1).sum())
    if n_over:
        kind = set(breakage["ultimate"]) if "ultimate" in breakage else {"fractal"}
        fu = ("the model's Fu (fragments broken again, or a progeny drawn finer than the curve it is drawn "
              "from)") if kind == {"model"} else "the fractal Fu" if kind == {"fractal"} else "Fu"
        out.append(f"- {n_over} of {len(breakage)} runs have Br > 1: their Fc is finer than {fu} over "
                   "part of the size range (Br is not capped).")
    n_zero = int((breakage["Br"] == 0).sum())
    if n_zero:
        out.append(f"- {n_zero} of {len(breakage)} runs did not break (Br = 0); Weibull fits leave them out.")
    mb = breakage["mass_balance_rel"].abs().max()
    if pd.notna(mb):
        out.append(f"- Mass balance (fragments + fines against the initial block): worst relative error {mb:.2g}.")
    return out


def fitted_elsewhere_lines(lithologies) -> list[str]:
    """A line per lithology whose size-law parameter d0 (data/materials.toml) was fitted at a fidelity other
    than the one fidelity every job runs at (its provenance's ``fidelity``), or under a t10 rule other than
    the scenes' default (its ``t10_rule``; not recorded counts as other): a parameter used away from where it
    was fitted is said so, not used silently."""
    lines = []
    for lith in sorted(set(lithologies)):
        prov = load_material(lith).provenance.get("size_law_d0_m")
        if prov is None:
            continue
        off = departures(prov.get("fidelity"))
        if prov.get("t10_rule") != DEFAULT_T10_RULE:
            off["t10_rule"] = (prov.get("t10_rule") or "not recorded", DEFAULT_T10_RULE)
        if off:
            what = ", ".join(f"{k} {a} (now {b})" for k, (a, b) in off.items())
            lines.append(f"- **{lith}: d0 was fitted at another fidelity** ({what}; data/materials.toml, "
                         f"{prov.get('date', 'undated')}): these runs use it away from its fidelity, so which blocks "
                         "break rests on a parameter not fitted here (docs/convergence.md).")
    return lines


def _contact_sheet_lines(figure_paths) -> list[str]:
    """The contact sheets (final states of the grid, one per lithology) beside Br against l."""
    sheets = sorted(Path(p) for p in figure_paths if Path(p).name.startswith("contact_sheet_"))
    out = []
    for p in sheets:
        lith = p.stem[len("contact_sheet_"):]
        out += [f"![final states, {lith}](figures/{p.name})", "",
                f"*Final states of the {lith} runs: rows h, columns D (the run of lowest seed per point), "
                "fragments coloured by generation, bed faint and cut away, fines not drawn; Br and l under "
                "each picture.*", ""]
    return out


def _header_lines(breakage: pd.DataFrame, fits: dict) -> list[str]:
    """The title, the runs analysed per lithology and the runs skipped (the first 20)."""
    counts = breakage.groupby("lithology").size().to_dict() if len(breakage) else {}
    lines = ["# Rockfall fragmentation: relative breakage and scaling laws", "",
             f"Runs analysed: **{len(breakage)}** "
             f"({', '.join(f'{k}: {v}' for k, v in counts.items()) or 'none'}); "
             f"skipped: {len(fits.get('skipped', []))}."]
    elsewhere = fitted_elsewhere_lines(counts)
    if elsewhere:
        lines += [""] + elsewhere
    lines += [f"- skipped `{sk['run_dir']}`: {sk['reason']}" for sk in fits.get("skipped", [])[:20]]
    fate = fate_lines(fits.get("fate") or {})
    if fate:
        lines += ["", "How the runs ended and where the pieces went (breakage.csv's status, breakages_at_run_end, "
                      "median_travel_D):", ""] + [f"- {x}" for x in fate]
    return lines


def _method_lines(breakage: pd.DataFrame, settings: dict) -> list[str]:
    """How the numbers were made: sizes, F0 / Fc / Fu, Bp and its closed form, l, the intervals."""
    dm = (f"d_min_m = {settings['d_min_m']:g} m" if settings.get("d_min_m")
          else f"dm = {settings.get('d_min_ratio', 1e-3):g} dM")
    dfr = settings.get("fractal_dimension", 2.5)
    fu_kind = settings.get("ultimate", "fractal")
    ratio = settings.get("d_min_ratio", 1e-3)      # Bp of a single block in closed form (none for the model's Fu)
    bp_closed = None if settings.get("d_min_m") else {"hardin": -math.log(ratio),
                                                      "fractal": (1 - ratio ** (3 - dfr)) / (3 - dfr)}.get(fu_kind)
    fu_text = {"hardin": "Fu = all mass finer than dm (Hardin 1985: the finest grading the size range holds), "
                         "so 0 ≤ Br ≤ 1 for every run",
               "model": "Fu = the breakage model's ultimate distribution (the block broken once at t10 = A, its "
                        "t_n progeny curve), so one breakage gives Br <= 1 on average"}.get(
        fu_kind, f"Fu = fractal (d/dM)^(3 − D_f) with D_f = {dfr:g}")
    bp_form = {"hardin": "Bp = ln(dM/dm)", "fractal": "Bp = [1 − (dm/dM)^(3 − D_f)]/(3 − D_f)"}.get(fu_kind)
    return ["", "## How the numbers were made", "",
            f"- Sizes: equivalent-sphere diameters d = (6V/π)^(1/3). F0 = the block (one size, dM), "
            f"Fc = fragments plus fines, {fu_text}, on a log grid from "
            f"{dm} to dM ({settings.get('n_grid')} points); Br and Bp by paper Eq. 12, trapezoids in ln d.",
            ("- Bp depends on the size range chosen and on Fu; with the model's Fu it is the same for every "
             "run of one lithology (a single block, a fixed relative size range), so η is Br times a "
             "constant per lithology." if bp_form is None else
             f"- Bp depends on the size range chosen: for a single block and this Fu, {bp_form}"
             + (f" = {bp_closed:.4f} here, the same for every run, so η is Br times a constant "
                f"1/[1 − exp(−Bp)] = {1 / (1 - math.exp(-bp_closed)):.4f}." if bp_closed else ".")),
            "- l = h/D with D the nominal block size of the run; specific impact energy g h (J/kg).",
            f"- Below the smallest simulated fragment ({RESOLVED_D_MIN_D:g} D) the sizes are the fines' record (the "
            "progeny curve of the breakage that made them; fines never break again), so the Br above is not "
            "converged in that cut-off where pieces break again (docs/convergence.md, \"The fragment cut-off\"). "
            f"breakage.csv's `Br_resolved` is Br over the simulated sizes alone, {RESOLVED_D_MIN_D:g} D to dM with "
            "Hardin's Fu.",
            *(_data_notes(breakage)),
            f"- 95 % intervals: nonparametric bootstrap over runs ({settings.get('n_boot')} resamples, seed "
            f"{settings.get('seed')}, percentile); fits.json also gives covariance / asymptotic intervals (`ci95_cov`).",
            ""]


def _saturation_lines(names: set, figure_paths, fits: dict) -> list[str]:
    """Br against l: the figure, the contact sheets and the table of the saturation fits."""
    lines = ["## Relative breakage against length ratio", "", _fig(names, "br_vs_l",
             "Br against l = h/D per lithology, with the fitted saturation curves Br = a(1 − exp(−b l))."),
             *_contact_sheet_lines(figure_paths),
             "| lithology | n | a [95 %] | b [95 %] | R² [95 %] |", "|---|---|---|---|---|"]
    for lith, fit in fits.get("saturation", {}).items():
        if fit.get("ok"):
            a, b = fit["params"]["a"], fit["params"]["b"]
            lines.append(f"| {lith} | {fit['n']} | {_g(a['value'])} {_ci(a)} | {_g(b['value'])} {_ci(b)} | "
                         f"{_r2_text(fit)} |")
        else:
            lines.append(f"| {lith} | – | fit not possible: {fit.get('reason')} | | |")
    return lines + ["", "Paper: the saturation form is reported per lithology, but a and b are not given numerically, "
                    "so only the form can be compared.", ""] + scaling_variable_lines(fits)


_VERDICT = {"l": "follows l = h/D (the paper's scaling), not h alone",
            "h": "follows h alone (the block size does not matter), not l = h/D",
            "both": "cannot tell l = h/D from h alone with these runs",
            "neither": "follows neither l = h/D nor h alone",
            "undetermined": "is undetermined (too few bootstrap refits)"}


def scaling_variable_lines(fits: dict) -> list[str]:
    """Does Br follow l or h? kappa of x = h D^kappa per lithology (workflows/analysis/scaling_variable.py)."""
    rows = fits.get("scaling_variable") or {}
    if not rows:
        return []
    lines = ["### Does Br follow l = h/D or h?", "",
             "Br = a (1 − exp(−b h D^κ)) with κ free: κ = −1 is l = h/D, κ = 0 is h alone (95 % bootstrap "
             "interval over runs); R² of the free fit and of κ held at −1 and 0. κ of the size law: what the "
             "model predicts, the log-slope of the size law's g(D) over the runs' block sizes (Pb depends on g(D) E, "
             "and E at a given h does not depend on D on a bed scaled with D; workflows/analysis/scaling_variable.py).", "",
             "| lithology | n | κ [95 %] | κ of the size law | R² free / l / h | Br ... |", "|---|---|---|---|---|---|"]
    for lith, r in rows.items():
        ks = r.get("kappa_size_law")
        ks = math.nan if ks is None else float(ks)     # fits.json writes NaN as null
        ks_txt = "–" if not math.isfinite(ks) else f"{ks:.2f}"
        if not r.get("ok"):
            lines.append(f"| {lith} | – | not determined: {r.get('reason')} | {ks_txt} | | |")
            continue
        k, (lo, hi) = r["kappa"]["value"], r["kappa"]["ci95"]
        if math.isfinite(ks):
            ks_txt += " (inside)" if lo <= ks <= hi else " (outside)"
        lines.append(f"| {lith} | {r['n']} | {k:.2f} [{lo:.2f}, {hi:.2f}] | {ks_txt} | {r['r2']:.3f} / "
                     f"{r['fixed']['l']['r2']:.3f} / {r['fixed']['h']['r2']:.3f} | {_VERDICT[r['verdict']]} |")
    return lines + [""]


def _master_curve_lines(names: set, breakage: pd.DataFrame, fits: dict) -> list[str]:
    """The master curve (Eq. 13) against the paper's, what the data say about it, the Br-Bp sensitivity."""
    mc = fits.get("master_curve", {})
    paper = PAPER["master_curve"]
    lines = ["## Master curve η = k1 l^k2 (paper Eq. 13)", "", _fig(names, "eta_collapse",
             "η = Br/[1 − exp(−Bp)] against l, all lithologies; solid: this study's fit; dashed: the paper's curve."),
             "| constant | this study [95 %] | paper |", "|---|---|---|"]
    if mc.get("ok"):
        k1, k2 = mc["params"]["k1"], mc["params"]["k2"]
        lines += [f"| k1 | {_g(k1['value'])} {_ci(k1)} | {paper['k1']} |",
                  f"| k2 | {_g(k2['value'])} {_ci(k2)} | {paper['k2']} |",
                  f"| R² [95 %] | {_r2_text(mc)} (n = {mc['n']}) | > {paper['r2_min']} |", "",
                  "- " + _against(k1, paper["k1"], "k1"), "- " + _against(k2, paper["k2"], "k2"),
                  f"- R² = {_g(mc['r2'], '.4f')} is {'above' if (mc['r2'] or 0) > paper['r2_min'] else 'below'} "
                  f"the paper's {paper['r2_min']}."]
        if mc.get("note"):
            lines.append(f"- {mc['note']}.")
    else:
        lines += [f"| k1, k2 | fit not possible: {mc.get('reason')} | {paper['k1']}, {paper['k2']} |"]
    return lines + ["", "### What the data say about the master curve", "", *master_curve_evidence(breakage),
                    "", "## Sensitivity of Br to Bp", "", _fig(names, "sensitivity_br_bp",
                    "Br = η(l)[1 − exp(−Bp)] for several l: solid this study's master curve, dashed the paper's; "
                    "points: runs."), ""]


def _weibull_table_lines(fits: dict) -> list[str]:
    """One row per lithology: the linearised and the maximum-likelihood Weibull fits."""
    lines = []
    for lith, lin in fits.get("weibull_linearised", {}).items():
        mle = fits.get("weibull_mle", {}).get(lith, {})
        if not lin.get("ok"):
            lines.append(f"| {lith} | – | fit not possible: {lin.get('reason')} | | | | | |")
            continue
        m, b0 = lin["params"]["m"], lin["params"]["Br0"]
        mle_text = (f"{_g(mle['params']['m']['value'])} {_ci(mle['params']['m'])} | "
                    f"{_g(mle['params']['lambda']['value'])} {_ci(mle['params']['lambda'])} | "
                    f"{_g(mle.get('ks_pvalue'), '.2f')}" if mle.get("ok") else f"not possible: {mle.get('reason')} | | ")
        lines.append(f"| {lith} | {lin['n']} | {_g(m['value'])} {_ci(m)} | {_g(b0['value'])} {_ci(b0)} | "
                     f"{_r2_text(lin)} | {mle_text} |")
    return lines


def _weibull_m_lines(fits: dict) -> list[str]:
    """The Weibull modulus m against the mean specific energy and against Emin,ref."""
    me = fits.get("weibull_m_vs_energy", {})
    fit = me.get("fit", {})
    if fit.get("ok"):
        c1 = fit["params"]["c1"]
        sign = "positive" if c1["value"] > 0 else "negative"
        lines = [f"m against mean g h: slope {_g(c1['value'])} per J/kg {_ci(c1)}, R² = {_g(fit['r2'], '.3f')}. "
                 "The paper reads its inset as higher specific impact energy giving lower dispersion, i.e. a larger m "
                 f"(a positive slope); the slope here is {sign}."]
    else:
        lines = [f"m against mean g h: line fit not possible: {fit.get('reason', 'no data')}."]
    fit_e = me.get("fit_against_e_min_ref", {})
    if fit_e.get("ok"):
        c1 = fit_e["params"]["c1"]
        lines.append(f"m against the lithology's Emin,ref (Table 3): slope {_g(c1['value'])} per J/kg {_ci(c1)}, "
                     f"R² = {_g(fit_e['r2'], '.3f')} ({fit_e['n']} lithologies).")
    elif me.get("points"):
        lines.append(f"m against Emin,ref (Table 3): line fit not possible: {fit_e.get('reason', 'no data')}.")
    return lines


def _weibull_lines(names: set, fits: dict) -> list[str]:
    """The Weibull analysis (Eqs. 14-17): figure, table, R² against the paper's, m's trends, histograms."""
    lines = ["## Weibull analysis of Br (paper Eqs. 14-17)", "", _fig(names, "weibull",
             "Linearised Weibull plot ln ln(1/Ps) against ln Br (Bernard median rank), inset m against mean g h."),
             "| lithology | n | m lin. [95 %] | Br0 lin. [95 %] | R² lin. [95 %] | m MLE [95 %] | λ MLE [95 %] | KS p |",
             "|---|---|---|---|---|---|---|---|", *_weibull_table_lines(fits)]
    r2s = [f["r2"] for f in fits.get("weibull_linearised", {}).values() if f.get("ok") and f.get("r2") is not None]
    pw = PAPER["weibull_linearised"]["r2_min"]
    if r2s:
        lines += ["", f"Paper: linearised R² > {pw} for every lithology; here R² ranges "
                  f"{min(r2s):.4f} to {max(r2s):.4f} ({sum(r > pw for r in r2s)} of {len(r2s)} above {pw}). "
                  "The paper gives m only graphically (inset), so m is not compared numerically."]
    return lines + _weibull_m_lines(fits) + ["", _fig(names, "br_histograms", "Histograms of Br per lithology with "
                                            "the fitted Weibull densities (solid: maximum likelihood; dashed: linearised).")]


def render_report(breakage: pd.DataFrame, fits: dict, figure_paths=()) -> str:
    """The Markdown text of the report: one function per section."""
    names = {Path(p).name for p in figure_paths}
    lines = _header_lines(breakage, fits)
    if "energy_budget.png" in names:
        lines += ["", _fig(names, "energy_budget", "Where the blocks' energy went: per point, the mean over its runs "
                           "of each part's share of the energy in (run.json summary.energy_budget; fines kinetic: "
                           "the kinetic energy the fines below the fragment cut-off take out of the scene).")]
    lines += _method_lines(breakage, fits.get("settings", {}))
    lines += _saturation_lines(names, figure_paths, fits) + _master_curve_lines(names, breakage, fits)
    lines += _weibull_lines(names, fits)
    lines += ["", "## Fragment size distributions", "",
              _fig(names, "size_distributions", "Cumulative mass passing against d for every run (colour: l); "
                                                "F0 dotted, Fu dashed."), "",
              "Files: `breakage.csv` (one row per run), `fits.json` (every constant, interval, R², method and the "
              "paper's values), `figures/`.", ""]
    return "\n".join(lines)


def write_report(out_dir, breakage: pd.DataFrame, fits: dict, figure_paths=()) -> Path:
    """Write ``out_dir/report.md`` atomically and return its path."""
    return write_text_atomic(Path(out_dir) / "report.md", render_report(breakage, fits, figure_paths))
