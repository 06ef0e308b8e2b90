"""The field-validation figure: simulated RBSD against Table 1, blocks against v*.

Takes the per-event results of ``analysis.field_validation`` (events, IBSDs, per-block
results); docs/validation.md shows it with the command that makes it.
"""
from __future__ import annotations

import numpy as np

from ..analysis.field_validation import normalised_impact_velocity, runs_used
from ..analysis.piece_counts import pieces_at_least
from ..core.physics import d_eq_from_volume
from .canvas import pyplot, save_figure


def plot_validation(results: list, out_base, ensemble: list | None = None) -> list:
    """The validation figure, as ``out_base``.png and .svg; returns the paths.

    ``results``: tuples (FieldEvent, IBSD, [BlockResult]). Panel a: cumulative
    number of blocks N(>= V) against V (log-log) for the simulated RBSD (dots),
    the IBSD used (dashed steps) and Table 1's endpoints (the smallest and
    largest measured volume at the measured count and at 1; the field curves
    are not published). Panel b: blocks larger than 5% of their in-situ
    volume, per in-situ block, against v* = sqrt(2H/D), with each event's
    simulated and Table 1 block counts at the event's volume-weighted v*. ``ensemble``:
    [(FieldEvent, [member rows]), ...]; with more than one member, panels a and b show the
    first member and panel c every member's count (pieces at or above the smallest measured
    volume), their median, and Table 1's count with its 25 % band.
    """
    plt = pyplot()
    multi = bool(ensemble) and any(len(m) > 1 for _, m in ensemble)
    if multi:
        fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(18, 6.4))
    else:
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 6.4))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (ev, ibsd, blocks) in enumerate(results):
        _event_panels(ax, bx, ev, ibsd, blocks, colors[i % len(colors)])
    any_synth = any(ibsd.synthetic for _, ibsd, _ in results)
    if results:
        ax.set_xlim(left=0.01 * min(ev.min_measured_volume_m3 for ev, _, _ in results))
    ax.set_xlabel("block volume V (m$^3$)")
    ax.set_ylabel("cumulative number of blocks N(≥ V)")
    ax.set_title("a  RBSD: simulated against Table 1" + ("  [IBSD synthetic]" if any_synth else ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    bx.set_yscale("symlog", linthresh=1)
    bx.set_ylim(0, 2.0 * max([1.0] + [ev.rbsd_measured_blocks for ev, _, _ in results]
                             + [len(np.concatenate([b.fragment_volumes_m3 for b in bl] or [np.empty(0)]))
                                for _, _, bl in results]))
    bx.set_xlabel("normalised impact velocity v* = √(2H/D) (–)")
    bx.set_ylabel("number of blocks (–)")
    bx.set_title("b  blocks > 5% of in-situ volume (open, per block); event counts (filled)", fontsize=10)
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    if multi:
        _ensemble_panel(cx, ensemble, colors)
        ax.set_title(ax.get_title() + "\n(first member: IBSD seed %s, replicate 1)" % ensemble[0][1][0]["ibsd_seed"],
                     fontsize=10)
    fig.tight_layout()
    paths = save_figure(fig, out_base)
    plt.close(fig)
    return paths


def _event_panels(ax, bx, ev, ibsd, blocks, c) -> None:
    """One event on panel a (RBSD, bodies + fines, IBSD, Table 1's ends) and panel b (blocks against v*)."""
    ok = [b for b in blocks if b.status == "completed"]
    frags = np.sort(np.concatenate([b.fragment_volumes_m3 for b in ok]))[::-1] if ok else np.empty(0)
    if frags.size:
        ax.loglog(frags, np.arange(1, frags.size + 1), "o", ms=3.5, color=c,
                  label=f"{ev.location}: simulated RBSD ({frags.size} bodies)")
    ups = np.concatenate([b.fines_class_upper_m for b in ok]) if ok else np.empty(0)
    vols = np.concatenate([b.fines_class_volume_m3 for b in ok]) if ok else np.empty(0)
    if vols.size and vols.sum() > 0:   # N(>= v) of bodies and fines, down to two decades below detection
        top = max(float(frags.max()) if frags.size else 0.0, float(np.pi / 6 * ups.max() ** 3))
        vv = np.geomspace(0.01 * ev.min_measured_volume_m3, top, 80)
        nn = [pieces_at_least(frags, ups, vols, v) for v in vv]
        ax.loglog(vv, nn, ":", color=c, lw=1.3,
                  label=f"{ev.location}: bodies + fines (fines counted by size class)")
    iv = np.sort(ibsd.volumes_m3)[::-1]
    ax.step(iv, np.arange(1, iv.size + 1), "--", where="post", color=c, lw=1,
            label=f"{ev.location}: IBSD{' (synthetic)' if ibsd.synthetic else ''}")
    ax.loglog([ev.max_measured_volume_m3, ev.min_measured_volume_m3], [1, ev.rbsd_measured_blocks],
              "s", color=c, mfc="none", ms=8, mew=1.5,
              label=f"{ev.location}: Table 1 largest (N=1) and smallest (N={ev.rbsd_measured_blocks})")
    # panel b
    d0 = d_eq_from_volume([b.initial_volume_m3 for b in ok]) if ok else np.empty(0)
    if ok:
        vstar = normalised_impact_velocity(ev.total_impact_height_m, d0)
        bx.plot(vstar, [max(b.n_large, 0) for b in ok], "o", mfc="none", color=c, ms=5,
                label=f"{ev.location}: simulated, per in-situ block")
    d_w = float(np.sum(ibsd.volumes_m3 * d_eq_from_volume(ibsd.volumes_m3)) / np.sum(ibsd.volumes_m3))
    ve = float(normalised_impact_velocity(ev.total_impact_height_m, d_w))
    n_det = int(np.count_nonzero(frags >= ev.min_measured_volume_m3))
    bx.plot([ve], [ev.rbsd_measured_blocks], "s", color=c, ms=8,
            label=f"{ev.location}: Table 1 measured blocks (all sizes)")
    if ok:
        bx.plot([ve], [n_det], "o", color=c, ms=8,
                label=f"{ev.location}: simulated blocks >= {ev.min_measured_volume_m3:g} m3")


def _ensemble_panel(cx, ensemble: list, colors) -> None:
    """Panel c: every member's count per event (jittered dots), their median (bar), Table 1 (square, 25 % band)."""
    rng = np.random.default_rng(0)
    for i, (ev, members) in enumerate(ensemble):
        c = colors[i % len(colors)]
        n = np.array([m["simulated_blocks"] for m in members if runs_used(m)], dtype=float)
        rep = float(ev.rbsd_measured_blocks)
        cx.fill_between([i - 0.4, i + 0.4], 0.75 * rep, 1.25 * rep, color=c, alpha=0.18, lw=0)
        cx.plot(i + rng.uniform(-0.25, 0.25, n.size), np.maximum(n, 0.8), "o", ms=3, color=c, alpha=0.55,
                mfc="none")
        if n.size:
            cx.plot([i - 0.35, i + 0.35], [np.median(n)] * 2, "-", color=c, lw=3,
                    label=f"{ev.location}: median of {n.size} members, {np.median(n):.0f}")
        cx.plot([i], [rep], "s", color="k", ms=8, mfc="none", mew=1.5)
    cx.plot([], [], "s", color="k", mfc="none", mew=1.5, label="Table 1 measured count (band: +-25 %)")
    cx.set_yscale("log")
    cx.set_xticks(range(len(ensemble)), [ev.location for ev, _ in ensemble])
    cx.set_ylabel("pieces >= smallest measured volume (bodies and fines)")
    cx.set_title("c  the ensemble: one dot per member (IBSD seed x strength)", fontsize=10)
    cx.grid(True, which="both", axis="y", alpha=0.3)
    cx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=1)
