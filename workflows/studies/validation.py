"""``rockfrag validate``: the three Catalonia rockfalls of Table 1, run through the sweep driver.

For each event, every in-situ block (the IBSD: the user's CSV, or the
synthetic rule of :mod:`workflows.analysis.field_validation`) is one rockfall run
(``RockfallSpec``, breakage enabled): a block of its equivalent diameter D
arrives with the speed of a free fall from the event's total impact height
onto a granular bed of its lithology. The runs of one event form one sweep
(``workflows.sweep.driver.run_sweep``: run directories named by their parameter
hash, resume, one YADE process per core, Dask through the same executors);
the fragments (and fines) of all its blocks form the simulated RBSD, compared
with Table 1 (``validation.csv``, the validation figure).

Bed of an event (``bed="shared"``, the default): one bed serves every block
of the event, so it is settled once (beds are cached by their parameters):
particles of D_max / ``bed_size_ratio`` (at most half the smallest block, as the
scene requires D / d_bed >= 2), side ``bed_extent_factor`` D_max and
depth ``bed_depth_factor`` D_max, D_max the largest block. Smaller blocks
therefore meet a bed that is relatively coarser (their D / d_bed is below
``bed_size_ratio``) and relatively wider. ``bed="per-block"`` gives every
block its own bed scaled to it (the paper's D/10), at the price of one bed
settling per block. The defaults are coarser than the paper's (D/10, beyond
20 D) so that the three events run on a 2-core machine in an afternoon; they
are recorded in every run's params.json and in validation.json.

Every block gets its own seed (``seed * 1000 + block index``, blocks ordered
largest first), so blocks have different shapes and breakage draws.

The prediction is an ensemble (docs/validation.md): IBSD seeds (``seeds``, default the
field calibration's 1-5) times ``replicates`` runs of every in-situ block that differ only
in the block's strength, one strength in each of R equal strata of [0, 1) (Latin
hypercube sampling, McKay et al. 1979), so an event's count is a predictive distribution
and ``validation.csv`` gives its median (with its 5-95 % range and a bootstrap interval of
the median); ``validation_members.csv`` has every member.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from breakage_plugin import load_material

from ..analysis import field_comparison as fc
from ..analysis import field_validation as fv
from ..analysis.reading import read_fines, read_fragments
from ..core.atomic_io import write_text_atomic
from ..core.physics import d_eq_from_volume
from ..present.inset_figure import plot_inset
from ..present.validation_figure import plot_validation
from ..run.rundir import read_run_json
from ..scene.fidelity import DEFAULT_FIDELITY, base_grain_factor
from ..scene.kinds import rockfall
from ..sweep import state as st
from ..sweep.driver import run_sweep
from ..sweep.executors import LocalExecutor
from ..sweep.sweepfile import MAX_POINTS, Sweep, SweepPoint
from .shared_bed import distinct_sizes, shared_bed_fidelity

__all__ = ["VALIDATION_FIDELITY", "DEFAULT_SEEDS", "DEFAULT_REPLICATES", "LHS_STRATA", "check_replicates", "block_seed", "stratified_strengths",
           "event_points", "event_sweep", "collect_blocks", "read_block_result", "ensemble_row", "run_validation", "ValidationResult"]

#: default fidelity of the validation runs (see the module docstring and docs/validation.md)
#: the bed's extent and depth are the one fidelity's (workflows/scene/fidelity.py), made for D_max;
#: its grain is the event's ground
VALIDATION_FIDELITY = {
    "bed_size_ratio": 5.0,                              # D_max / bed particle diameter (the ground; paper: 10)
    "bed_extent_factor": DEFAULT_FIDELITY.bed_extent_D,  # bed side / D_max
    "bed_depth_factor": DEFAULT_FIDELITY.bed_depth_D,    # bed depth / D_max
    "bed_base_depth_factor": DEFAULT_FIDELITY.bed_base_depth_D,   # its coarser base's depth / D_max
    # "bed_base_grain_factor": the one fidelity's rule on the event's ground, made for D_max (event_points)
}
#: default smallest simulated fragment, fraction of its block's D: the one fidelity's
DEFAULT_MIN_FRAGMENT_FRACTION = DEFAULT_FIDELITY.min_fragment_D
#: IBSD seeds of the ensemble: the field calibration's (rockfrag calibrate-field --ibsd-seeds 5), fixed before any fit
DEFAULT_SEEDS = (1, 2, 3, 4, 5)
#: strata of one Latin hypercube of strengths; R above it runs replicated batches of this many
#: (replicated Latin hypercube, Iman 1981: each batch a stratified sample of its own), so R = 20
#: runs are the first batch of any larger R and an ensemble can be extended without re-running
LHS_STRATA = 20
#: strength replicates per in-situ block: the ensemble median's 5-95 % sampling range is about
#: +-25 % at R = 20 (the count tolerance itself), +-20 / 10 / 15 % at R = 40 and +-16 / 9 / 14 %
#: at R = 60 (Vallirana / Els Omells / Lluca; offline, workflows/studies/ensemble_precision.py;
#: docs/validation.md): 40 halves the spread of 20 at Els Omells for twice the runs, 60 buys
#: little more at the other two for three times
DEFAULT_REPLICATES = 40


def check_replicates(replicates, name: str = "replicates") -> int:
    """``replicates`` as an int: at least 1, and above :data:`LHS_STRATA` a multiple of it (whole batches);
    a ValueError naming ``name`` and the value otherwise."""
    try:
        r = int(replicates)
    except (TypeError, ValueError):
        r = 0
    if r < 1 or r != float(replicates):
        raise ValueError(f"{name} must be an integer >= 1, got {replicates!r}")
    if r > LHS_STRATA and r % LHS_STRATA:
        raise ValueError(f"{name} above {LHS_STRATA} must be a multiple of {LHS_STRATA} (batches of {LHS_STRATA} "
                         f"strata), got {replicates!r}")
    return r


def stratified_strengths(seed: int, index: int, replicates: int):
    """Strengths u of the ``replicates`` runs of block ``index``: one uniform draw in each of R equal strata
    of [0, 1), in random order (Latin hypercube), from a generator of (seed, index); None for R = 1 (the
    run draws its own, as every run does). R above :data:`LHS_STRATA` must be a multiple of it and is
    that many strata per batch, batch b from a generator of (seed, index, b) (batch 0 is R = 20's)."""
    r = check_replicates(replicates)
    if r == 1:
        return None
    out = []
    for b in range(max(1, r // LHS_STRATA)):
        n = min(r, LHS_STRATA)
        rng = np.random.default_rng([int(seed), int(index), 11] + ([b] if b else []))
        out.append((rng.permutation(n) + rng.random(n)) / n)
    return np.concatenate(out)


def block_seed(seed: int, index: int) -> int:
    """Seed of in-situ block ``index`` (0 = largest) of a validation with base ``seed``."""
    return int(seed) * 1000 + int(index)


def event_points(event: fv.FieldEvent, ibsd: fv.IBSD, seed: int = 1, bed: str = "shared",
                 timeout_s: float | None = 7200.0, fidelity: dict | None = None,
                 min_fragment_fraction: float | None = None, replicates: int = 1) -> list:
    """One ``SweepPoint`` per in-situ block (largest first) and replicate, named like every sweep point.

    Replicate-major: points ``[r * n, (r + 1) * n)`` are replicate r of the n blocks; with
    ``replicates`` > 1 each has its block's stratified strength (:func:`stratified_strengths`,
    spec field ``initial_strength``) and otherwise the same run (seed, shape, bed) up to the block's
    breakage; the given strength keys the run's breakage stream, so each replicate draws its own
    progeny (yade_scripts/draws.py).

    ``fidelity``: extra RockfallSpec fields for every block (overriding
    :data:`VALIDATION_FIDELITY`); breakage is always enabled.
    ``min_fragment_fraction``: minimum simulated fragment size as a fraction of
    each block's D (sets ``min_fragment_size_m`` per block; None: the scene's
    default, 0.1 D); smaller fragments are recorded as fines.
    """
    if bed not in ("shared", "per-block"):
        raise ValueError(f"bed must be 'shared' or 'per-block', got {bed!r}")
    fid = dict(VALIDATION_FIDELITY)
    fid.update(fidelity or {})
    fid["breakage_enabled"] = True
    vols = np.sort(np.asarray(ibsd.volumes_m3, dtype=float))[::-1]
    sizes = distinct_sizes(d_eq_from_volume(vols))
    d_max = float(sizes.max())
    # shared bed particle: D_max / bed_size_ratio, but at most half the smallest block (the scene needs D/d >= 2)
    d_bed = min(d_max / fid["bed_size_ratio"], float(sizes.min()) / 2.0)
    # the base's grain: the one fidelity's rule on this ground for the bed's block, D_max (every block the same)
    fid.setdefault("bed_base_grain_factor", base_grain_factor(d_bed / d_max))
    h = float(event.total_impact_height_m)
    blocks = []   # (size, fidelity) of every block, the same for all its replicates
    for d in sizes:
        d = float(d)
        f = dict(fid)
        if bed == "shared":
            (d, f["bed_size_ratio"], f["bed_extent_factor"], f["bed_depth_factor"],
             f["bed_base_depth_factor"]) = shared_bed_fidelity(
                d, d_bed, d_max * fid["bed_extent_factor"], d_max * fid["bed_depth_factor"],
                d_max * fid.get("bed_base_depth_factor", 0.0))
            f["bed_free_zone_factor"] = min(f.get("bed_free_zone_factor", 2.0), f["bed_extent_factor"])
        if min_fragment_fraction is not None:
            if not (0 < min_fragment_fraction < 1):
                raise ValueError(f"min_fragment_fraction must be in (0, 1), got {min_fragment_fraction!r}")
            f["min_fragment_size_m"] = float(min_fragment_fraction) * d
        blocks.append((d, f))
    strengths = [stratified_strengths(seed, i, replicates) for i in range(len(blocks))]
    points = []
    for r in range(int(replicates)):
        for i, (d, f) in enumerate(blocks):
            if strengths[i] is not None:
                f = {**f, "initial_strength": float(strengths[i][r])}
            axes = {"block_size_m": d, "height_m": h}
            s = block_seed(seed, i)
            points.append(SweepPoint(rockfall.NAME, event.lithology, axes, s, f, timeout_s).named())
    return points


def event_sweep(event: fv.FieldEvent, ibsd: fv.IBSD, seed: int = 1, bed: str = "shared",
                timeout_s: float | None = 7200.0, fidelity: dict | None = None,
                min_fragment_fraction: float | None = None, replicates: int = 1, points: list | None = None):
    """The sweep of one event: the points of :func:`event_points` (one per block and replicate), or the
    ``points`` given (the ensemble's, all IBSD seeds in one sweep)."""
    pts = points if points is not None else event_points(event, ibsd, seed, bed, timeout_s, fidelity,
                                                         min_fragment_fraction, replicates)
    sweep = Sweep(
        name=f"validate_{event.name}", kind=rockfall.NAME, lithologies=[event.lithology],
        grid={"block_size_m": [p.axes["block_size_m"] for p in pts], "height_m": [float(event.total_impact_height_m)]},
        seeds=[p.seed for p in pts], fidelity=dict(pts[0].fidelity) if pts else {}, timeout_s=timeout_s,
        description=(f"field validation, {event.location} (Table 1 case {event.case}): one rockfall run per "
                     f"in-situ block; {ibsd.describe()}; bed {bed}"),
        _points=pts,
    )
    return sweep


def collect_blocks(points: list, sweep_dir, density_kg_per_m3: float) -> list:
    """A :class:`field_validation.BlockResult` per point from its run directory (failed ones flagged)."""
    out = []
    for p in points:
        run_dir = st.runs_dir(sweep_dir) / p.name
        v0 = math.pi / 6.0 * p.axes["block_size_m"] ** 3
        state, reason = st.result_state(sweep_dir, p.name)   # a cut run is counted apart, not used
        # a block ground entirely into fines leaves a fragments.csv without bodies: the sweep calls
        # that output invalid, but the run completed and its fines are the block's RBSD
        all_fines = (state == st.INVALID and "no body" in reason
                     and (read_run_json(run_dir) or {}).get("status") == "completed")
        if state != st.COMPLETED and not all_fines:
            out.append(fv.BlockResult(v0, np.empty(0), 0.0, str(run_dir), status=state))
            continue
        out.append(read_block_result(run_dir, v0, density_kg_per_m3, no_bodies=all_fines))
    return out


def read_block_result(run_dir, initial_volume_m3: float, density_kg_per_m3: float,
                      no_bodies: bool = False) -> fv.BlockResult:
    """What a completed run's block became: its final bodies (fragments.csv) and fines by size class
    (fines.csv), volumes from ``density_kg_per_m3``; ``no_bodies``: a block ground entirely into fines."""
    fines = read_fines(run_dir)
    vols = np.empty(0) if no_bodies else read_fragments(run_dir)["volume_m3"].to_numpy(dtype=float)
    return fv.BlockResult(initial_volume_m3, vols, float(fines["mass_kg"].sum()) / density_kg_per_m3, str(run_dir),
                          fines_class_upper_m=fines["class_upper_m"].to_numpy(dtype=float),
                          fines_class_volume_m3=fines["mass_kg"].to_numpy(dtype=float) / density_kg_per_m3)


#: validation.csv columns that an ensemble adds (after fv.VALIDATION_COLUMNS)
ENSEMBLE_COLUMNS = ["members", "ibsd_seeds", "replicates", "simulated_blocks_p05", "simulated_blocks_p95",
                    "simulated_blocks_median_ci90_lo", "simulated_blocks_median_ci90_hi",
                    "simulated_largest_m3_p05", "simulated_largest_m3_p95", "share_members_within_tolerance",
                    "simulated_blocks_batch_medians"]


def _batch_medians(members: list, batches) -> str:
    """Median count of each batch's completed members, space-separated ("" without batches)."""
    if batches is None:
        return ""
    by = {}
    for m, b in zip(members, batches):
        if fv.runs_used(m):
            by.setdefault(int(b), []).append(m["simulated_blocks"])
    return " ".join(f"{np.median(by[k]):.4g}" for k in sorted(by))


def ensemble_row(members: list, seeds, replicates: int, n_boot: int = 2000, batches=None) -> dict:
    """One row of ``validation.csv`` from the member rows (``fv.compare_event``) of one event.

    The ``simulated_*`` and ``rel_diff_*`` columns are medians over the members (the point
    prediction: the predictive median, as calibrate-field reports it), with the 5-95 % range
    of the count and the largest piece, a 90 % bootstrap interval of the median count (its
    Monte-Carlo precision), and the share of members within both tolerances; the tolerance
    flags judge the medians. ``runs``, ``runs_failed``, ``runs_cut`` and ``wall_time_s`` are sums.
    ``batches``: each member's Latin-hypercube batch (:data:`LHS_STRATA`); the median count of
    each batch is ``simulated_blocks_batch_medians`` (their spread: the precision of a stratified
    ensemble, which the bootstrap of independent members overstates).
    """
    ok = [m for m in members if fv.runs_used(m)]
    row = dict(members[0])
    med = lambda k: float(np.median([m[k] for m in ok])) if ok else math.nan  # noqa: E731
    for k in row:
        if (k.startswith("simulated_") or k.startswith("rel_diff_")) and not isinstance(row[k], bool):
            row[k] = med(k)
    for k in ("ibsd_blocks", "ibsd_total_volume_m3", "ibsd_max_volume_m3"):
        row[k] = med(k)
    for k in ("runs", "runs_failed", "runs_cut", "wall_time_s"):
        row[k] = sum(m[k] for m in members)
    n = np.array([m["simulated_blocks"] for m in ok], dtype=float)
    v = np.array([m["simulated_largest_m3"] for m in ok], dtype=float)
    rep_n, rep_v = row["reported_blocks"], row["reported_largest_m3"]
    boot = np.median(np.random.default_rng(0).choice(n, (n_boot, n.size)), axis=1) if n.size else np.array([math.nan])
    within = [m["within_25pct_blocks"] and m["within_factor_1p5_largest"] for m in ok]
    row.update({
        "within_25pct_blocks": bool(ok) and bool(fv.count_within(row["simulated_blocks"], rep_n)),
        "within_factor_1p5_largest": bool(ok) and bool(fv.largest_within(row["simulated_largest_m3"], rep_v)),
        "ibsd_source": members[0]["ibsd_source"] if len({m["ibsd_source"] for m in members}) == 1 else
        f"{'synthetic' if row['ibsd_synthetic'] else 'file'}, IBSD seeds {', '.join(map(str, seeds))} "
        f"(<event>/ibsd_seed<S>.csv)",
        "members": len(members), "ibsd_seeds": " ".join(map(str, seeds)), "replicates": int(replicates),
        "simulated_blocks_p05": float(np.quantile(n, 0.05)) if n.size else math.nan,
        "simulated_blocks_p95": float(np.quantile(n, 0.95)) if n.size else math.nan,
        "simulated_blocks_median_ci90_lo": float(np.quantile(boot, 0.05)),
        "simulated_blocks_median_ci90_hi": float(np.quantile(boot, 0.95)),
        "simulated_largest_m3_p05": float(np.quantile(v, 0.05)) if v.size else math.nan,
        "simulated_largest_m3_p95": float(np.quantile(v, 0.95)) if v.size else math.nan,
        "share_members_within_tolerance": float(np.mean(within)) if within else math.nan,
        "simulated_blocks_batch_medians": _batch_medians(members, batches),
    })
    return row


@dataclass
class ValidationResult:
    out_dir: Path
    rows: list
    files: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    wall_s: float = 0.0
    comparison: list = field(default_factory=list)    # rows of validation_comparison.csv, four per event

    @property
    def ok(self) -> bool:
        return not self.failed

    def summary_lines(self) -> list:
        lines = [f"validation: {len(self.rows)} event(s) in {self.wall_s:.0f} s -> {self.out_dir}"]
        for r in self.rows:
            ens = (f"median of {r['members']} members (IBSD seeds {r['ibsd_seeds']} x {r['replicates']} strengths; "
                   f"5-95 % {r['simulated_blocks_p05']:.0f}-{r['simulated_blocks_p95']:.0f}, median's 90 % "
                   f"{r['simulated_blocks_median_ci90_lo']:.0f}-{r['simulated_blocks_median_ci90_hi']:.0f}) "
                   if r.get("members", 1) > 1 else "")
            lines.append(
                f"  {r['event']}: {'SYNTHETIC IBSD' if r['ibsd_synthetic'] else 'IBSD from file'} "
                f"({r['ibsd_blocks']:.0f} blocks); pieces >= {r['detection_volume_m3']:g} m3 (bodies and fines): "
                f"simulated {r['simulated_blocks']:.0f} {ens}vs measured {r['reported_measured_blocks']} "
                f"(estimated {r['reported_estimated_blocks']}; bodies alone {r['simulated_bodies_blocks']:.0f}); "
                f"largest {r['simulated_largest_m3']:.3g} vs {r['reported_largest_m3']:g} m3; "
                f"within 25 % / factor 1.5: {'yes' if r['within_25pct_blocks'] else 'NO'} / "
                f"{'yes' if r['within_factor_1p5_largest'] else 'NO'}; runs failed {r['runs_failed']}/{r['runs']}, cut {r['runs_cut']}")
        for ev in dict.fromkeys(c["event"] for c in self.comparison):
            lines.append("  " + fc.verdict_line([c for c in self.comparison if c["event"] == ev]))
        for name, msg in self.failed:
            lines.append(f"  FAILED {name}: {msg}")
        lines += [f"  wrote {f}" for f in self.files]
        return lines


def _parse_seeds(seed, seeds) -> list:
    if seeds is None:
        seeds = [seed] if seed is not None else list(DEFAULT_SEEDS)
    out = list(dict.fromkeys(int(x) for x in seeds))
    if not out or min(out) < 0:
        raise ValueError(f"seeds must be integers >= 0, got {seeds!r}")
    return out


def _plan_event(ev, ibsd_csv, seeds: list, replicates: int, bed: str, timeout_s, fidelity, min_fragment_fraction,
                ibsd_rule) -> tuple:
    """(event, its members [(IBSD seed, replicate, IBSD, points)], the one sweep of all their points)."""
    members = []
    for s in seeds:
        ibsd = fv.ibsd_for_event(ev, ibsd_csv, seed=s, **(ibsd_rule or {}))
        n_runs = len(ibsd.volumes_m3) * replicates * len(seeds)
        if n_runs > MAX_POINTS:   # before a point is planned: each is a run of its own
            raise ValueError(f"{ev.name}: {len(ibsd.volumes_m3):,} blocks x {len(seeds)} seed(s) x {replicates} "
                             f"replicate(s) = {n_runs:,} runs, more than a sweep's {MAX_POINTS:,} points")
        pts = event_points(ev, ibsd, seed=s, bed=bed, timeout_s=timeout_s, fidelity=fidelity,
                           min_fragment_fraction=min_fragment_fraction, replicates=replicates)
        n = len(pts) // replicates
        members += [(s, r, ibsd, pts[r * n:(r + 1) * n]) for r in range(replicates)]
    sweep = event_sweep(ev, members[0][2], bed=bed, timeout_s=timeout_s, points=[p for *_, pts in members for p in pts])
    return ev, members, sweep


def _runs_wall_s(points, sweep_dir) -> float:
    """The sum of the runs' own wall times (run.json ``wall_s``; a run without one counts 0)."""
    total = 0.0
    for p in points:
        info = read_run_json(st.runs_dir(sweep_dir) / p.name) or {}
        try:
            total += float(info.get("wall_s") or 0.0)
        except (TypeError, ValueError):
            pass
    return total


def _compare_members(ev, members: list, sweep_dir) -> tuple:
    """(one validation row per member, (event, IBSD, blocks) of the first member, the completed runs used,
    each member's quantities of the comparison that can fail: ``field_comparison.member_quantities``)."""
    density = load_material(ev.lithology).density_kg_per_m3
    rows, first, used, quantities = [], None, set(), []
    for s, r, ibsd, pts in members:
        blocks = collect_blocks(pts, sweep_dir, density)
        used |= {Path(b.run_dir).name for b in blocks if b.status == "completed"}
        rows.append(fv.compare_event(ev, ibsd, blocks, wall_time_s=_runs_wall_s(pts, sweep_dir)))
        quantities.append(fc.member_quantities(ev, blocks))
        first = first or (ev, ibsd, blocks)
    return rows, first, used, quantities


def _not_run(points, sweep_dir, used) -> list:
    """(name, why) of the points of a ``run=False`` call that have no completed run to read (a cut run
    is there but not used)."""
    why = {st.CUT: "cut by the time guard, not used"}
    return [(p.name, why.get(s, f"{s}, not run (run=False, --no-run)")) for p in points if p.name not in used
            for s in [st.result_state(sweep_dir, p.name)[0]]]


def _meta(events, seeds, replicates, bed, fidelity, min_fragment_fraction, plans, wall_s, walls) -> dict:
    """validation.json: the settings of the call, the IBSDs, the wall times."""
    return {
        "events": events, "seeds": seeds, "replicates": replicates,
        "strengths": "stratified: one per stratum of [0, 1) per block (validation.stratified_strengths)"
                     if replicates > 1 else "drawn by each run",
        "bed": bed, "fidelity": {**VALIDATION_FIDELITY, **(fidelity or {})},
        "min_fragment_fraction": min_fragment_fraction,
        "ibsd": {ev.name: [{"seed": s, "synthetic": ib.synthetic, "source": ib.source, "blocks": len(ib.volumes_m3)}
                           for s, r, ib, _ in ms if r == 0] for ev, ms, _ in plans},
        "wall_s_this_call": wall_s, "wall_s_per_event_this_call": walls,
        "note": "wall_time_s in validation.csv is the sum of the runs' own wall times (run.json); "
                "simulated_* columns are medians over the members (validation_members.csv)",
    }


def run_validation(events: list, out_dir, ibsd_csv=None, seed: int | None = None, executor=None, bed: str = "shared",
                   timeout_s: float | None = 7200.0, fidelity: dict | None = None, retry_failed: bool = False,
                   progress: bool = True, ibsd_rule: dict | None = None,
                   min_fragment_fraction: float | None = DEFAULT_MIN_FRAGMENT_FRACTION,
                   seeds=None, replicates: int = 1, run: bool = True) -> ValidationResult:
    """Validate ``events`` (names from data/field_events.toml); see the module docstring.

    ``seeds`` (IBSD seeds; ``seed`` is one of them) times ``replicates`` (stratified strengths)
    members per event. Writes, under ``out_dir``: ``<event>/ibsd_seed<S>.csv`` (the IBSD of each
    seed, marked when synthetic; ``<event>/ibsd.csv`` for a user's), ``<event>/sweep/`` (the
    runs and manifest of all members), ``validation.csv`` (one row per event: the ensemble's
    medians), ``validation_members.csv`` (one row per member), ``validation.json`` (settings,
    wall times), ``validation_comparison.csv`` (the comparison that can fail, four rows per event:
    ``analysis/field_comparison.py``) and the figure ``validation.png``/``.svg``. A run in which YADE
    crashed is relaunched by the runner (``run.retry``, the one retry policy); nothing here runs a
    failed point again unless ``retry_failed``. ``run=False`` runs nothing: it reads the runs already
    in ``out_dir`` (a point without a completed run is listed as failed).
    """
    t0 = time.monotonic()
    out_dir = Path(out_dir)
    known = fv.load_events()
    for e in events:
        if e not in known:
            raise ValueError(f"event must be one of {', '.join(known)}, got {e!r}")
    if ibsd_csv is not None and len(events) != 1:
        raise ValueError("ibsd_csv (--ibsd) holds the blocks of one event: give exactly one event (--event)")
    seeds = _parse_seeds(seed, seeds)
    if not isinstance(replicates, int):
        raise ValueError(f"replicates must be an integer >= 1, got {replicates!r}")
    check_replicates(replicates)
    plans = [_plan_event(known[name], ibsd_csv, seeds, replicates, bed, timeout_s, fidelity, min_fragment_fraction,
                         ibsd_rule) for name in events]
    for ev, _, _ in plans:
        if not run and not (out_dir / ev.name / "sweep" / "runs").is_dir():
            raise ValueError(f"no runs in {out_dir / ev.name / 'sweep'}: run without --no-run (run=False) first")
    rows, member_rows, results, failed, walls, comparison = [], [], [], [], {}, []
    for ev, members, sweep in plans:
        edir = out_dir / ev.name
        if not run:
            pass          # the IBSD files are the runs' own, written when they were made
        elif ibsd_csv is not None:
            fv.write_ibsd_csv(members[0][2], edir / "ibsd.csv")
        else:
            for s in seeds:
                fv.write_ibsd_csv(next(m[2] for m in members if m[0] == s), edir / f"ibsd_seed{s}.csv")
        te = time.monotonic()
        # a run whose YADE crashed was relaunched by the runner (run.retry); a failure here is final
        res = run_sweep(sweep, edir / "sweep", executor=executor or LocalExecutor(), retry_failed=retry_failed,
                        progress=progress) if run else None
        walls[ev.name] = time.monotonic() - te
        per_event, first, used, quantities = _compare_members(ev, members, edir / "sweep")
        member_rows += [{"ibsd_seed": s, "replicate": r + 1, **row, **q}
                        for (s, r, _, _), row, q in zip(members, per_event, quantities)]
        results.append(first)     # the figure's panels a and b: the first member
        failed += [(f"{ev.name}/{n}", m) for n, m in (res.failed if run else _not_run(sweep.points(), edir / "sweep",
                                                                                      used)) if n not in used]
        rows.append(ensemble_row(per_event, seeds, replicates, batches=[r // LHS_STRATA for _, r, _, _ in members]))
        mine = fc.compare_members(ev, quantities)
        comparison += mine
        rows[-1]["comparison"] = "pass" if fc.verdict(mine) else "fail (" + ", ".join(
            c["quantity"] for c in mine if not c["passes"]) + ")"
    files = [fv.write_validation_csv(rows, out_dir / "validation.csv", extra_columns=ENSEMBLE_COLUMNS + ["comparison"]),
             fc.write_comparison_csv(comparison, out_dir / "validation_comparison.csv")]
    mcols = (["event", "ibsd_seed", "replicate"] + [c for c in fv.VALIDATION_COLUMNS if c != "event"]
             + list(fc.QUANTITIES))
    p = out_dir / "validation_members.csv"
    write_text_atomic(p, pd.DataFrame(member_rows, columns=mcols).to_csv(index=False, float_format="%.6g"))
    files.append(p)
    files += plot_validation(results, out_dir / "validation", ensemble=[(ev, [m for m in member_rows
                                                                               if m["event"] == ev.name])
                                                                         for ev, _, _ in plans])
    files += plot_inset([(ev, np.concatenate([m[2].volumes_m3 for m in {m[0]: m for m in members}.values()]),
                          next(c for c in comparison if c["event"] == ev.name and c["quantity"] == "large_pieces"))
                         for ev, members, _ in plans], out_dir / "validation_inset")
    meta = _meta(events, seeds, replicates, bed, fidelity, min_fragment_fraction, plans, time.monotonic() - t0, walls)
    write_text_atomic(out_dir / "validation.json", json.dumps(meta, indent=2, default=str) + "\n")
    files.append(out_dir / "validation.json")
    return ValidationResult(out_dir, rows, files, failed, time.monotonic() - t0, comparison)
