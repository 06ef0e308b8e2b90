"""Field validation, the pure parts: Table 1 events, IBSDs, the comparison, validation.csv, the figure.

The three Catalonia events of the paper's Table 1 are read from
``data/field_events.toml``. The in-situ block size distribution (IBSD) of an
event comes from the user's CSV (column ``volume_m3``, one row per block) or,
because the paper does not publish it, from a **synthetic** rule
(:func:`synthetic_ibsd`); every output says which.

Synthetic IBSD rule ("anchored truncated power law", seeded)
------------------------------------------------------------
What Table 1 fixes: the total volume V (IBSD = RBSD) and the largest measured
RBSD block v_max. The brief asks that no in-situ block be larger than v_max;
a fragment cannot be larger than its parent either, so the largest in-situ
block is set to exactly v_max (the only value satisfying both). The remaining
volume R = V - v_max is filled with blocks drawn from a truncated power law,
the fractal fragmentation model of Turcotte (1986): the number of blocks
larger than v is N(>v) ~ v^(-D_f/3) on [v_lo, v_max], with D_f = 2.5 (a
common fractal dimension of rock-mass fragmentation) and v_lo = 0.1 v_max.
Blocks are drawn (inverse-CDF, ``numpy.random.default_rng(seed)``) until their
sum reaches R; then all drawn blocks are scaled by R / sum (<= 1), so the
total is exact and no block exceeds v_max. The number of blocks is thus an
outcome of the rule, not an input. This is the "pinned" anchor (the default):
a law that breaks nothing then meets the largest-piece tolerance. The
"unpinned" anchor draws every block from the same law on [0.1 V, V] within the
total volume V, so the largest block is the law's and may exceed v_max.

Comparison with Table 1
-----------------------
Simulated RBSD = every rock body at the end of every block's run plus the fines
(the mass below the scenes' minimum simulated size, recorded per size class).
The field counted every block it found at or above its smallest measured volume
(``min_measured_volume_m3``), so ``simulated_blocks`` counts every piece at or
above it, bodies and fines alike (fines by their size classes,
``piece_counts.pieces_at_least``); ``simulated_bodies_blocks`` counts the bodies
alone, ``simulated_bodies_all`` every body. ``simulated_largest_m3`` is the
largest piece. Relative differences are (simulated - reported) / reported; the
``within_*`` columns apply the tolerances 25% (count) and a factor 1.5 (largest).

Normalised impact velocity (the figure's second panel): v* = v / sqrt(g D),
with v = sqrt(2 g H) the free-fall speed from the event's total impact height
H and D the block's equivalent-sphere diameter, so v* = sqrt(2 H / D). The
paper's definition (after Guccione et al. 2025) is not given; this one is an
assumption of this project. "Blocks larger than 5% of their initial size"
counts fragments whose VOLUME exceeds 5% of their in-situ block's volume.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import pandas as pd

from breakage_plugin import data_dir, known_materials

from ..core.atomic_io import write_text_atomic
from ..core.physics import G_M_PER_S2, d_eq_from_volume
from ..core.tables import fail_row, numeric_column, read_csv_table, require_columns
from .piece_counts import largest_piece_m3, pieces_at_least
from ..scene.bounds import BOUNDS, COUNTS


__all__ = [
    "FieldEvent",
    "IBSD",
    "load_events",
    "load_event",
    "read_ibsd_csv",
    "synthetic_ibsd",
    "IBSD_ANCHORS",
    "ibsd_for_event",
    "impact_velocity_m_per_s",
    "normalised_impact_velocity",
    "count_large_fragments",
    "BlockResult",
    "compare_event",
    "COUNT_TOLERANCE",
    "LARGEST_FACTOR",
    "count_within",
    "largest_within",
    "VALIDATION_COLUMNS",
    "write_validation_csv",
]

#: the validation's tolerances: a count within 25 % of Table 1's, the largest block within a factor 1.5
COUNT_TOLERANCE = 0.25
LARGEST_FACTOR = 1.5


def count_within(simulated, reported):
    """|simulated / reported - 1| <= :data:`COUNT_TOLERANCE` (element-wise for arrays; NaN is never within)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(np.asarray(simulated, dtype=float) / float(reported) - 1.0) <= COUNT_TOLERANCE


def largest_within(simulated_m3, reported_m3):
    """max(simulated / reported, reported / simulated) <= :data:`LARGEST_FACTOR` (element-wise; NaN never within)."""
    v = np.asarray(simulated_m3, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.maximum(v / float(reported_m3), float(reported_m3) / v) <= LARGEST_FACTOR


#: default parameters of the synthetic IBSD rule
DEFAULT_FRACTAL_DIMENSION = 2.5
DEFAULT_MIN_VOLUME_RATIO = 0.1
LARGE_FRAGMENT_FRACTION = 0.05


# --------------------------------------------------------------------------- events
@dataclass(frozen=True)
class FieldEvent:
    """One column of the paper's Table 1 (SI units)."""

    name: str
    case: str
    location: str
    failure_mechanism: str
    material: str
    lithology: str
    total_volume_rbsd_m3: float
    total_volume_ibsd_m3: float
    rbsd_estimated_blocks: int
    rbsd_measured_blocks: int
    min_measured_volume_m3: float
    max_measured_volume_m3: float
    total_impact_height_m: float
    runout_distance_m: float


def load_events(path=None) -> dict:
    """All events of ``data/field_events.toml`` (or ``path``) as {name: FieldEvent}, in file order."""
    path = Path(path) if path is not None else data_dir() / "field_events.toml"
    with open(path, "rb") as fh:
        table = tomllib.load(fh)
    names = [f.name for f in fields(FieldEvent) if f.name != "name"]
    rocks = set(known_materials())
    out = {}
    for key, entry in table.items():
        missing = [n for n in names if n not in entry]
        if missing:
            raise ValueError(f"{path}: event {key!r} lacks {', '.join(missing)}")
        ev = FieldEvent(name=key, **{n: entry[n] for n in names})
        if ev.lithology not in rocks:
            raise ValueError(f"{path}: event {key!r} has unknown lithology {ev.lithology!r}")
        out[key] = ev
    return out


def load_event(name: str, path=None) -> FieldEvent:
    """One event by name; ValueError listing the known names."""
    events = load_events(path)
    if name not in events:
        raise ValueError(f"event must be one of {', '.join(events)}, got {name!r}")
    return events[name]


# --------------------------------------------------------------------------- IBSD
@dataclass(frozen=True)
class IBSD:
    """Block volumes of one event's in-situ distribution, and where they come from."""

    volumes_m3: np.ndarray
    synthetic: bool
    source: str         # the CSV path, or the rule with its parameters
    seed: int | None = None

    @property
    def total_volume_m3(self) -> float:
        return float(np.sum(self.volumes_m3))

    def describe(self) -> str:
        kind = "SYNTHETIC (not field data)" if self.synthetic else "from file"
        return f"IBSD {kind}: {len(self.volumes_m3)} blocks, {self.total_volume_m3:.4g} m3; {self.source}"


def read_ibsd_csv(path) -> np.ndarray:
    """Block volumes (m3) from a CSV with a column ``volume_m3`` (one row per in-situ block).

    Errors name the file, the row (1-based data row) and the column.
    """
    src = str(Path(path))
    df = read_csv_table(path, "IBSD file")
    most = COUNTS["ibsd_blocks"]
    if len(df) > most.hi:   # before any work on them: each block is a run
        raise ValueError(f"{src}: {len(df):,} blocks, more than {most.hi:,} ({most.why})")
    require_columns(df, ("volume_m3",), src)
    vol = numeric_column(df, "volume_m3", src)
    if (vol <= 0).any():
        fail_row(src, "volume_m3", vol, vol <= 0, "a block volume must be > 0")
    b = BOUNDS["volume_m3"]
    out = (vol < b.lo) | (vol > b.hi)
    if out.any():   # each block is one rockfall run: its size must be one the scene takes
        fail_row(src, "volume_m3", vol, out, f"a block volume must be >= {b.lo:.3g} and <= {b.hi:.4g} m3 ({b.why})")
    return vol


#: where the synthetic IBSD's largest block comes from: "pinned" sets it to Table 1's largest measured
#: piece (the default); "unpinned" draws every block from the law within the event's total volume
IBSD_ANCHORS = ("pinned", "unpinned")


def _draw_filling(rest: float, v_lo: float, v_hi: float, b: float, rng, max_blocks: int, ratio: float) -> np.ndarray:
    """Blocks drawn (inverse CDF) from N(>v) ~ v^-b on [v_lo, v_hi] until their sum reaches ``rest``, then
    all scaled by rest / sum (<= 1): the total is exact and no block exceeds v_hi."""
    lo_b, hi_b = v_lo ** -b, v_hi ** -b
    drawn, acc = [], 0.0
    while acc < rest:
        if len(drawn) >= max_blocks:
            raise ValueError(f"synthetic_ibsd: more than max_blocks={max_blocks} blocks needed; "
                             f"raise min_volume_ratio (got {ratio:g})")
        v = (lo_b - rng.random() * (lo_b - hi_b)) ** (-1.0 / b)
        drawn.append(v)
        acc += v
    return np.asarray(drawn) * (rest / acc)


def synthetic_ibsd(event: FieldEvent, seed: int = 1,
                   fractal_dimension: float = DEFAULT_FRACTAL_DIMENSION,
                   min_volume_ratio: float = DEFAULT_MIN_VOLUME_RATIO,
                   max_blocks: int = 10000, anchor: str = "pinned") -> IBSD:
    """The synthetic IBSD of ``event`` by the truncated power law (module docstring), sorted, largest first.

    ``anchor`` "pinned" (the default): the largest block is Table 1's largest measured piece v_max and
    the rest is drawn on [min_volume_ratio v_max, v_max]. "unpinned": every block is drawn on
    [min_volume_ratio V, V], V the event's total volume, so the largest block is the law's, not Table
    1's, and may be larger than v_max. The volumes add up to ``total_volume_ibsd_m3`` (relative 1e-12).
    """
    if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if not (math.isfinite(fractal_dimension) and 0 < fractal_dimension < 3):
        raise ValueError(f"fractal_dimension must be in (0, 3), got {fractal_dimension!r}")
    if not (math.isfinite(min_volume_ratio) and 0 < min_volume_ratio < 1):
        raise ValueError(f"min_volume_ratio must be in (0, 1), got {min_volume_ratio!r}")
    if anchor not in IBSD_ANCHORS:
        raise ValueError(f"anchor must be one of {', '.join(IBSD_ANCHORS)}, got {anchor!r}")
    total = float(event.total_volume_ibsd_m3)
    v_max = float(event.max_measured_volume_m3)
    b = fractal_dimension / 3.0
    rng = np.random.default_rng(int(seed))
    if anchor == "unpinned":
        rule = (f"synthetic: truncated power law within the total volume (largest block not pinned), "
                f"N(>v) ~ v^-(D_f/3) with D_f = {fractal_dimension:g} on [{min_volume_ratio:g} V, V], "
                f"V = {total:g} m3, seed {int(seed)}")
        vols = np.sort(_draw_filling(total, min_volume_ratio * total, total, b, rng, max_blocks,
                                     min_volume_ratio))[::-1]
        vols *= total / math.fsum(vols)
        return IBSD(np.minimum(vols, total), True, rule, int(seed))
    rule = (f"synthetic: anchored truncated power law, largest block = Table 1 max measured volume "
            f"{v_max:g} m3, N(>v) ~ v^-(D_f/3) with D_f = {fractal_dimension:g} on "
            f"[{min_volume_ratio:g} v_max, v_max], total {total:g} m3, seed {int(seed)}")
    if total <= v_max:
        return IBSD(np.array([total]), True, rule, int(seed))
    drawn = _draw_filling(total - v_max, min_volume_ratio * v_max, v_max, b, rng, max_blocks, min_volume_ratio)
    vols = np.sort(np.concatenate(([v_max], drawn)))[::-1]
    vols *= total / math.fsum(vols)  # exact closure to rounding
    vols = np.minimum(vols, v_max)
    return IBSD(vols, True, rule, int(seed))


def ibsd_for_event(event: FieldEvent, ibsd_csv=None, seed: int = 1, **rule_kw) -> IBSD:
    """The user's IBSD (``ibsd_csv``) when given, else :func:`synthetic_ibsd`."""
    if ibsd_csv is not None:
        vols = np.sort(read_ibsd_csv(ibsd_csv))[::-1]
        return IBSD(vols, False, f"file {ibsd_csv}", None)
    return synthetic_ibsd(event, seed=seed, **rule_kw)


# --------------------------------------------------------------------------- kinematics
def impact_velocity_m_per_s(height_m):
    """Free-fall speed sqrt(2 g H) (m/s) from height ``height_m``."""
    h = np.asarray(height_m, dtype=float)
    if not np.all(np.isfinite(h) & (h >= 0)):
        raise ValueError(f"height_m must be finite and >= 0, got {height_m!r}")
    return np.sqrt(2.0 * G_M_PER_S2 * h)


def normalised_impact_velocity(height_m, block_size_m):
    """v* = sqrt(2 g H) / sqrt(g D) = sqrt(2 H / D) (this project's definition; see module docstring)."""
    d = np.asarray(block_size_m, dtype=float)
    if not np.all(np.isfinite(d) & (d > 0)):
        raise ValueError(f"block_size_m must be finite and > 0, got {block_size_m!r}")
    return impact_velocity_m_per_s(height_m) / np.sqrt(G_M_PER_S2 * d)


def count_large_fragments(fragment_volumes_m3, initial_volume_m3: float,
                          fraction: float = LARGE_FRAGMENT_FRACTION) -> int:
    """Number of fragments whose volume exceeds ``fraction`` of the in-situ block's volume."""
    v = np.asarray(fragment_volumes_m3, dtype=float)
    return int(np.count_nonzero(v > fraction * float(initial_volume_m3)))


# --------------------------------------------------------------------------- comparison
@dataclass
class BlockResult:
    """What one in-situ block became: its final rock bodies and its fines.

    ``fines_class_upper_m`` / ``fines_class_volume_m3``: the fines by size class
    (the breakage callback's classes: class j holds sizes in (upper/2, upper]).
    """

    initial_volume_m3: float
    fragment_volumes_m3: np.ndarray
    fines_volume_m3: float = 0.0
    run_dir: str = ""
    status: str = "completed"
    fines_class_upper_m: np.ndarray = field(default_factory=lambda: np.empty(0))
    fines_class_volume_m3: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def n_large(self) -> int:
        return count_large_fragments(self.fragment_volumes_m3, self.initial_volume_m3)


VALIDATION_COLUMNS = [
    "event", "reported_blocks", "simulated_blocks", "reported_largest_m3", "simulated_largest_m3",
    "within_25pct_blocks", "within_factor_1p5_largest",
    "case", "location", "lithology", "ibsd_synthetic", "ibsd_source", "ibsd_blocks",
    "ibsd_total_volume_m3", "ibsd_max_volume_m3", "total_impact_height_m", "runs", "runs_failed", "runs_cut",
    "reported_estimated_blocks", "reported_measured_blocks",
    "simulated_bodies_blocks", "simulated_bodies_all", "detection_volume_m3",
    "rel_diff_blocks_vs_measured", "rel_diff_blocks_vs_estimated",
    "reported_min_volume_m3", "simulated_min_volume_m3", "rel_diff_min_volume",
    "reported_max_volume_m3", "simulated_max_volume_m3", "rel_diff_max_volume",
    "reported_total_volume_m3", "simulated_total_volume_m3", "simulated_fines_volume_m3",
    "rel_diff_total_volume", "simulated_large_fragments", "wall_time_s",
]


def runs_used(row: dict) -> bool:
    """Whether a validation row (:func:`compare_event`) rests on at least one completed run.

    >>> runs_used({"runs": 3, "runs_failed": 1, "runs_cut": 2}), runs_used({"runs": 3, "runs_failed": 1, "runs_cut": 1})
    (False, True)
    """
    return row["runs"] - row["runs_failed"] - row.get("runs_cut", 0) > 0


def _rel(sim, rep):
    if sim is None or not np.isfinite(sim) or rep == 0:
        return math.nan
    return (float(sim) - float(rep)) / float(rep)


def compare_event(event: FieldEvent, ibsd: IBSD, blocks: list, wall_time_s: float = math.nan) -> dict:
    """One row of ``validation.csv`` (keys :data:`VALIDATION_COLUMNS`) from the per-block results.

    ``blocks``: one :class:`BlockResult` per in-situ block that was simulated
    (failed runs and runs the time guard cut have status != "completed": counted, not used).
    """
    ok = [b for b in blocks if b.status == "completed"]
    n_cut = sum(b.status == "cut" for b in blocks)
    frags = np.concatenate([np.asarray(b.fragment_volumes_m3, float) for b in ok]) if ok else np.empty(0)
    fines = float(sum(b.fines_volume_m3 for b in ok))
    detect = float(event.min_measured_volume_m3)
    n_det = int(np.count_nonzero(frags >= detect))
    smin = float(frags.min()) if frags.size else math.nan
    smax = float(frags.max()) if frags.size else math.nan
    stot = float(frags.sum() + fines) if ok else math.nan
    ups = np.concatenate([np.asarray(b.fines_class_upper_m, float) for b in ok]) if ok else np.empty(0)
    vols = np.concatenate([np.asarray(b.fines_class_volume_m3, float) for b in ok]) if ok else np.empty(0)
    n_all = pieces_at_least(frags, ups, vols, detect) if ok else math.nan
    largest = largest_piece_m3(frags, ups, vols) if ok else math.nan
    rep_n, rep_v = int(event.rbsd_measured_blocks), float(event.max_measured_volume_m3)
    return {
        "event": event.name, "reported_blocks": rep_n, "simulated_blocks": n_all,
        "reported_largest_m3": rep_v, "simulated_largest_m3": largest,
        "within_25pct_blocks": bool(ok) and bool(count_within(n_all, rep_n)),
        "within_factor_1p5_largest": bool(ok) and bool(largest_within(largest, rep_v)),
        "case": event.case, "location": event.location, "lithology": event.lithology,
        "ibsd_synthetic": bool(ibsd.synthetic), "ibsd_source": ibsd.source, "ibsd_blocks": len(ibsd.volumes_m3),
        "ibsd_total_volume_m3": ibsd.total_volume_m3, "ibsd_max_volume_m3": float(np.max(ibsd.volumes_m3)),
        "total_impact_height_m": float(event.total_impact_height_m),
        "runs": len(blocks), "runs_failed": len(blocks) - len(ok) - n_cut, "runs_cut": n_cut,
        "reported_estimated_blocks": int(event.rbsd_estimated_blocks),
        "reported_measured_blocks": int(event.rbsd_measured_blocks),
        "simulated_bodies_blocks": n_det, "simulated_bodies_all": int(frags.size), "detection_volume_m3": detect,
        "rel_diff_blocks_vs_measured": _rel(n_all, event.rbsd_measured_blocks) if ok else math.nan,
        "rel_diff_blocks_vs_estimated": _rel(n_all, event.rbsd_estimated_blocks) if ok else math.nan,
        "reported_min_volume_m3": float(event.min_measured_volume_m3), "simulated_min_volume_m3": smin,
        "rel_diff_min_volume": _rel(smin, event.min_measured_volume_m3),
        "reported_max_volume_m3": float(event.max_measured_volume_m3), "simulated_max_volume_m3": smax,
        "rel_diff_max_volume": _rel(smax, event.max_measured_volume_m3),
        "reported_total_volume_m3": float(event.total_volume_rbsd_m3), "simulated_total_volume_m3": stot,
        "simulated_fines_volume_m3": fines,
        "rel_diff_total_volume": _rel(stot, event.total_volume_rbsd_m3),
        "simulated_large_fragments": int(sum(b.n_large for b in ok)),
        "wall_time_s": float(wall_time_s),
    }


def write_validation_csv(rows: list, path, extra_columns=()) -> Path:
    """``validation.csv``: one row per event, columns :data:`VALIDATION_COLUMNS` (then ``extra_columns``), atomically.

    A comment line first says whether any IBSD is synthetic.
    """
    df = pd.DataFrame(rows, columns=VALIDATION_COLUMNS + list(extra_columns))
    synth = [r["event"] for r in rows if r["ibsd_synthetic"]]
    head = ("# IBSD SYNTHETIC (not field data) for: " + ", ".join(synth) + "\n") if synth else \
        "# IBSD from user files for every event\n"
    write_text_atomic(Path(path), head + df.to_csv(index=False, float_format="%.6g"))
    return Path(path)


def write_ibsd_csv(ibsd: IBSD, path) -> Path:
    """The IBSD actually used (one row per block, largest first), with its source as a comment."""
    text = f"# {ibsd.describe()}\nvolume_m3,d_eq_m\n" + "".join(
        f"{v:.9g},{d:.6g}\n" for v, d in zip(ibsd.volumes_m3, d_eq_from_volume(ibsd.volumes_m3)))
    write_text_atomic(Path(path), text)
    return Path(path)


def event_dict(event: FieldEvent) -> dict:
    """The event as a plain dict (for JSON reports)."""
    return asdict(event)
