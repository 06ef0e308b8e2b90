"""The accuracy study's figures (|error| against wall time per knob) and its Markdown tables.

Both take the tables of ``studies.accuracy`` (accuracy.csv as a DataFrame, the noise
floors, the accuracy.json document); docs/accuracy.md shows them with their command.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib.ticker
import numpy as np
import pandas as pd

from ..analysis.noise import MIN_NOISE_BR, NOISE_Z
from .canvas import pyplot, save_figure

#: what figure() can draw: error column, noise-floor key, minimum floor, y label, title
FIGURE_METRICS = {
    "Br": ("Br_error", "Br_std", MIN_NOISE_BR, "|Br - Br(finest)|", "Br error"),
    "e_event": ("e_event_paired_rel_error", "e_event_rel_std", 0.0, "|E1 / E1(finest, same seed) - 1|",
                "first-block event energy E1, relative error paired by seed"),
}


def figure(df: pd.DataFrame, floors: dict, path: Path, metric: str = "Br") -> Path:
    """|error| against wall time, one panel per knob: noise floor (std over seeds) dashed, the
    band of a one-seed difference (1.96 sqrt(2) std) dotted. ``metric``: a key of FIGURE_METRICS."""
    plt = pyplot()
    knobs = list(dict.fromkeys(df["knob"]))
    n = len(knobs)
    cols = 4
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    scenes = list(dict.fromkeys(df["scene"]))
    colors = dict(zip(scenes, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    ok = df[df["status"] == "completed"]
    col, floor_key, floor_min, ylabel, title = FIGURE_METRICS[metric]
    for ax, kb in zip(axes.flat, knobs):
        g = ok[ok["knob"] == kb]
        for sc in scenes:
            gs = g[g["scene"] == sc]
            if not len(gs):
                continue
            m = gs.groupby("value", sort=False).agg(wall=("wall_s", "mean"), err=(col, "mean")).dropna()
            ax.scatter(m["wall"], m["err"].abs(), color=colors[sc], label=sc, s=25)
            for val, r in m.iterrows():
                ax.annotate(str(val), (r["wall"], abs(r["err"])), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
            fl = floors.get(sc, {}).get(floor_key, float("nan"))
            fl = max(fl if fl == fl and fl is not None else 0.0, floor_min)
            if fl > 0:
                ax.axhline(fl, color=colors[sc], ls="--", lw=0.8)
                ax.axhline(NOISE_Z * math.sqrt(2.0) * fl, color=colors[sc], ls=":", lw=0.8)
        failed = df[(df["knob"] == kb) & (df["status"] != "completed")]
        if len(failed):
            ax.text(0.02, 0.95, "not completed: " + ", ".join(sorted(set(failed["value"]))), transform=ax.transAxes,
                    fontsize=7, va="top", color="red")
        ax.set_title(kb, fontsize=9)
        if not ((g["wall_s"] > 0) & g[col].notna()).any():   # no error measured yet: no log axis
            ax.text(0.5, 0.5, "no error measured (finest value not run)", transform=ax.transAxes, ha="center",
                    fontsize=8)
            continue
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("wall time of the stepping loop (s)", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"rockfrag accuracy: {title} against cost per knob (dashed: std over the reference seeds; "
                 "dotted: 95% band of a one-seed difference)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    save_figure(fig, path.with_suffix(""), formats=("png",), dpi=110)
    plt.close(fig)
    return path


def _fmt(x, spec=".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "**no**"
    if isinstance(x, (int, float, np.integer, np.floating)):
        return format(float(x), spec)
    return str(x)


def markdown(df: pd.DataFrame, doc: dict) -> str:
    """accuracy.md: noise floors, per knob and value the worst-scene error, band and cost, the
    recommendation, and every run (the tables docs/accuracy.md carries)."""
    out = [f"# rockfrag accuracy: {doc['study']['name']} ladder", "",
           f"{doc['n_runs']} runs, {doc['n_failed']} not completed. Br error = mean Br - mean Br of the knob's "
           "finest value; E1 = the largest specific stressing energy of the original block's events (J/kg), "
           "the quantity the breakage draw is taken on; paired = against the finest value's run of the same seed "
           "(same block, same draws: the knob's own effect); band = 1.96 x noise floor x sqrt(1/n + 1/n_finest); "
           "cost = loop wall time / the finest value's.", "", "## Noise floor (reference setting, seeds)", "",
           "| scene | n | Br mean | Br std | d50 mean (m) | d50 rel std | E1 mean (J/kg) | E1 rel std | Emin (J/kg) "
           "| loop wall (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for sc, f in doc["noise_floor"].items():
        out.append(f"| {sc} | {f['n']} | {_fmt(f['Br_mean'])} | {_fmt(f['Br_std'])} | {_fmt(f['d50_mean_m'])} | "
                   f"{_fmt(f['d50_rel_std'])} | {_fmt(f.get('e_event_mean_j_per_kg'))} | "
                   f"{_fmt(f.get('e_event_rel_std'))} | {_fmt(f.get('e_min_j_per_kg'))} | {_fmt(f['wall_s_mean'])} |")
    out += ["", "## Per knob and value (every scene)", "",
            "| knob | value | scene | n ok / n | Br error | band | within | E1 rel error | band | within | "
            "paired Br error | paired E1 rel error | d50 rel error | cost vs finest |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for kb, vals in doc["knobs"].items():
        for val, v in vals.items():
            tag = " (finest)" if v["is_finest"] else (" (reference)" if v["is_reference"] else "")
            for sc, p in v["scenes"].items():
                out.append(f"| {kb} | {val}{tag} | {sc} | {p['n_completed']} / {p['n']} | {_fmt(p['Br_error'])} | "
                           f"{_fmt(p['noise_band_Br'])} | {_fmt(p['within_noise']) if not v['is_finest'] else ''} | "
                           f"{_fmt(p.get('e_event_rel_error'))} | {_fmt(p.get('noise_band_e_event_rel'))} | "
                           f"{_fmt(p.get('e_event_within_noise')) if not v['is_finest'] else ''} | "
                           f"{_fmt(p.get('Br_paired_error'))} | {_fmt(p.get('e_event_paired_rel_error'))} | "
                           f"{_fmt(p['d50_rel_error'])} | {_fmt(p['cost_vs_finest'])} |")
    out += ["", "## Recommended (cheapest value within the band in every scene, else the finest)", "",
            "| knob | value | worst abs Br error | cost vs finest | why |", "|---|---|---|---|---|"]
    for kb, r in doc["recommended"].items():
        out.append(f"| {kb} | {r['value']} | {_fmt(r.get('worst_abs_Br_error'))} | {_fmt(r.get('cost_vs_finest'))} | "
                   f"{r['why']} |")
    out += ["", "## Recommended by the first-block event energy E1 (within its band in every scene)", "",
            "| knob | value | cost vs finest | why |", "|---|---|---|---|"]
    for kb, r in doc.get("recommended_by_e_event", {}).items():
        out.append(f"| {kb} | {r['value']} | {_fmt(r.get('cost_vs_finest'))} | {r['why']} |")
    out += ["", "## Bed parts", ""] + [f"- {line}" for line in doc["bed_parts"]]
    cols = ["scene", "knob", "value", "seed", "status", "Br", "d50_m", "n_fragments", "largest_fragment_fraction",
            "e_event_j_per_kg", "mass_closure_rel", "energy_closure_rel", "steps", "wall_s"]
    runs = df.drop_duplicates("run_dir")
    out += ["", "## Every run", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in runs.iterrows():
        out.append("| " + " | ".join(_fmt(r[c]) if c not in ("scene", "knob", "value", "status", "seed")
                                     else str(r[c]) for c in cols) + " |")
    return "\n".join(out) + "\n"
