"""Does the calibration's offline criterion reproduce the full runs? Paired, run by run, on a validation.

    rockfrag surrogate-check VALIDATE_DIR CALIBRATE_FIELD_DIR [--draws 200] [--csv PATH]

VALIDATE_DIR is a ``rockfrag validate`` output, CALIBRATE_FIELD_DIR a ``rockfrag calibrate-field`` one
whose ``histories.csv`` holds the record runs of the same blocks (same IBSD seeds). For every completed
full run (one in-situ block at one strength) the offline criterion of the calibration
(``analysis.field_surrogate.first_breakage``) is evaluated on that block's recorded events with the
run's own strength, size law and t10 rule, and compared with what the run did:

* the breakage decision and t10 of the block's first breakage;
* pieces at or above the event's detection volume (``piece_counts.pieces_at_least``): ``final`` (what
  ``rockfrag validate`` counts), ``first_generation`` (the block's own progeny as if no fragment had
  broken again: :func:`first_generation`) and the offline expectation (mean of ``--draws`` progeny
  draws at the offline t10, ``breakage_plugin.sample_fragment_volumes`` as the callback calls it);
* the ensemble median (members assembled as ``rockfrag validate`` does): full, first generation, and
  its 5 / 50 / 95 % points when every run's progeny is drawn again offline (same members, same
  breakages): how far the full runs' median is from the criterion's by the progeny draws alone;
  and the median with the runs that the ``impact_over`` run end stopped before a breakage the
  offline criterion finds given their offline mean pieces (what that estimate costs).

Nothing is run in YADE; ``--csv`` writes one row per run. docs/validation.md quotes its output.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from breakage_plugin import as_material, as_size_law, breakage_t10, sample_fragment_volumes

from ..analysis import field_validation as fv
from ..analysis.field_surrogate import first_breakage
from ..analysis.piece_counts import pieces_at_least
from .t10_rule_offline import records_from_histories
from .validation import read_block_result, stratified_strengths


def first_generation(run_dir, density_kg_per_m3: float) -> tuple:
    """(body volumes, fines class uppers, fines class volumes) of a run's first generation, m and m3.

    The block's own progeny as if no fragment had broken again: the generation-1 bodies of
    ``fragments.csv`` with the generation-1 parents of ``ledger.csv`` (their volume from their mass),
    and the fines of the block's own breakage only (``fines.csv`` rows of a generation-0 parent). A run
    whose block did not break returns the block (its generation-0 body).
    """
    d = Path(run_dir)
    frags = pd.read_csv(d / "fragments.csv")
    ledger = pd.read_csv(d / "ledger.csv") if (d / "ledger.csv").exists() else pd.DataFrame(
        columns=["generation", "parent_id", "parent_mass_kg"])
    fines = pd.read_csv(d / "fines.csv") if (d / "fines.csv").exists() else pd.DataFrame(
        columns=["parent_id", "class_upper_m", "mass_kg"])
    rebroken = ledger[ledger["generation"] == 1]["parent_mass_kg"].to_numpy(dtype=float) / density_kg_per_m3
    bodies = np.concatenate([frags.loc[frags["generation"] <= 1, "volume_m3"].to_numpy(dtype=float), rebroken])
    own = fines[fines["parent_id"].isin(ledger.loc[ledger["generation"] == 0, "parent_id"])]
    return (bodies, own["class_upper_m"].to_numpy(dtype=float),
            own["mass_kg"].to_numpy(dtype=float) / density_kg_per_m3)


def _final(run_dir, density_kg_per_m3: float) -> tuple:
    """What ``rockfrag validate`` counts of a run (``validation.read_block_result``)."""
    b = read_block_result(run_dir, np.nan, density_kg_per_m3)
    return b.fragment_volumes_m3, b.fines_class_upper_m, b.fines_class_volume_m3


def check_event(event: fv.FieldEvent, sweep_dir: Path, histories: dict, replicates: int, draws: int) -> tuple:
    """(one row per completed run of an event's validation sweep, paired with the offline criterion;
    the (runs, draws) array of offline piece counts)."""
    v_min = float(event.min_measured_volume_m3)
    rows, offline = [], []
    for run in sorted((sweep_dir / "runs").iterdir()):
        if not (run / "completed.json").exists() or not (run / "fragments.csv").exists():
            continue
        p = json.loads((run / "params.json").read_text())
        mat = as_material(p["material"])
        b = p["breakage"]
        law = as_size_law(b["size_law"], mat)
        seed, index = int(p["seed"]) // 1000, int(p["seed"]) % 1000
        hist = histories.get((seed, index))
        if hist is None:
            raise ValueError(f"{run}: no record of IBSD seed {seed} block {index} in histories.csv")
        u = float(b["initial_strength"])
        broke, pb = first_breakage(hist.energies_j_per_kg, hist.d_m, mat, law, np.array([u]))
        t10_off = breakage_t10(pb[0], u, mat, b["t10_rule"]) if broke[0] else np.nan
        ledger = pd.read_csv(run / "ledger.csv")
        own = ledger[ledger["generation"] == 0]
        rho = mat.density_kg_per_m3
        draw = np.ones(draws)
        if broke[0]:
            for k in range(draws):
                s = sample_fragment_volumes(hist.volume_m3, t10_off, mat, b["min_fragment_size_m"],
                                            np.random.default_rng([k, int(p["seed"]), 5]))
                draw[k] = pieces_at_least(np.asarray(s.volumes_m3), np.asarray(s.fines_class_upper_m),
                                          np.asarray(s.fines_class_volume_m3), v_min)
        rep = stratified_strengths(seed, index, replicates)
        rows.append({
            "event": event.name, "run": run.name, "ibsd_seed": seed, "block": index,
            "replicate": int(np.argmin(np.abs(rep - u))) if rep is not None else 0, "strength": u,
            "full_broke": bool(len(own)), "offline_broke": bool(broke[0]),
            "full_t10": float(own["t10"].iloc[0]) if len(own) else np.nan, "offline_t10": float(t10_off),
            "rebroken_fragments": int((ledger["generation"] >= 1).sum()),
            "end_reason": json.loads((run / "completed.json").read_text()).get("summary", {}).get("end_reason", ""),
            "pieces_final": pieces_at_least(*_final(run, rho), v_min),
            "pieces_first_generation": pieces_at_least(*first_generation(run, rho), v_min),
            "pieces_offline_mean": float(draw.mean())})
        offline.append(draw)
    return pd.DataFrame(rows), np.array(offline)


def summary_lines(df: pd.DataFrame, draws: np.ndarray) -> list:
    """What the paired check found for one event (see the module docstring); ``draws``: check_event's."""
    both = df[df["full_broke"] & df["offline_broke"]]
    t10 = (both["full_t10"] / both["offline_t10"] - 1).abs().max() if len(both) else np.nan
    members = ["ibsd_seed", "replicate"]
    full = np.median(df.groupby(members)["pieces_final"].sum())
    first = np.median(df.groupby(members)["pieces_first_generation"].sum())
    redraw = [np.median(df.assign(x=col).groupby(members)["x"].sum()) for col in draws.T]
    q = np.percentile(redraw, [5, 50, 95])
    ended = df["offline_broke"] & ~df["full_broke"] & (df["end_reason"] == "impact_over")
    mended = np.median(df.assign(x=df["pieces_final"].where(~ended, df["pieces_offline_mean"]))
                       .groupby(members)["x"].sum())
    differ = df[df["full_broke"] != df["offline_broke"]]
    return [
        f"{df['event'].iloc[0]}: {len(df)} runs; broke in full runs {int(df['full_broke'].sum())}, offline "
        f"{int(df['offline_broke'].sum())}, both {len(both)}; t10 largest relative difference {t10:.1e}",
        f"  decisions that differ: {len(differ)}" + "".join(
            f"; {r.run} (strength {r.strength:.3f}, broke {'offline' if r.offline_broke else 'in the full run'} only, "
            f"full run ended by {r.end_reason})" for r in differ.itertuples()),
        f"  broken in both: pieces summed, first generation {both['pieces_first_generation'].sum():.0f} against "
        f"offline mean {both['pieces_offline_mean'].sum():.0f}; final {both['pieces_final'].sum():.0f} "
        f"({int((both['rebroken_fragments'] > 0).sum())} runs with a fragment broken again)",
        f"  ensemble median of {df.groupby(members).ngroups} members: full {full:.1f}, first generation {first:.1f}; "
        f"progeny drawn again offline {q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} (5/50/95 %, {len(redraw)} draws), "
        f"full at or above in {np.mean(np.asarray(redraw) >= full):.0%}",
        f"  with the {int(ended.sum())} runs the run end stopped before their breakage at their offline mean: "
        f"median {mended:.1f}",
    ]


def run_check(validate_dir, calibrate_field_dir, draws: int = 200, csv=None, out=print) -> list:
    """The paired check of every event of ``validate_dir`` (module docstring): one table per event,
    its summary printed; ``csv``: one row per run. ValueError for directories that cannot be paired."""
    vdir, cdir = Path(validate_dir), Path(calibrate_field_dir)
    if draws < 1:
        raise ValueError(f"--draws must be >= 1, got {draws!r}")
    missing = [str(f) for f in (vdir / "validation.json", cdir / "histories.csv") if not f.is_file()]
    if missing:
        raise ValueError(f"{', '.join(missing)} not found (a rockfrag validate and a rockfrag calibrate-field directory)")
    meta = json.loads((vdir / "validation.json").read_text())
    if int(meta.get("replicates", 1)) < 2:
        raise ValueError(f"{vdir} is not a stratified ensemble (replicates {meta.get('replicates')}): its runs drew "
                         "their own strengths, which this check reads from initial_strength")
    records = records_from_histories(cdir / "histories.csv")
    known = fv.load_events()
    tables = []
    for name in meta["events"]:
        hist = {(b.ibsd_seed, b.index): b for _, blocks in records.get(name, []) for b in blocks}
        df, drawn = check_event(known[name], vdir / name / "sweep", hist, int(meta["replicates"]), draws)
        out("\n".join(summary_lines(df, drawn)))
        tables.append(df)
    if csv:
        pd.concat(tables).to_csv(csv, index=False, float_format="%.6g")
    return tables
