"""The field comparison that can fail: four quantities of a simulated event that are not inputs, against Table 1.

The block count and the largest piece of ``validation.csv`` are what the size law was fitted
on, and the synthetic IBSD pins the largest in-situ block to Table 1's largest piece, so a
law that breaks nothing passes the largest-piece test. This comparison uses quantities no
input sets, each with a band (what counts as agreement) derived from Table 1 alone, since
the paper publishes no field curve (docs/validation.md, "The comparison that can fail"):

(a) ``large_pieces``: pieces whose volume exceeds 5 % of the volume of their own in-situ
    block, summed over the event. The paper's inset plots "the number of blocks (>5% of the
    initial size)" (caption of its validation figure); size is read as volume. Band
    [1, N]: v_max / V > 0.05 in every event, so Table 1's largest piece counts whatever
    its block; a piece above 5 % of a block above 20 v_min is above v_min, so it is one of
    the N measured pieces. The paper prints no number for it.
(b) ``rbsd_exponent``: b of N(>v) ~ v^-b above the smallest measured volume v_min, by
    maximum likelihood (Clauset, Shalizi & Newman 2009, Eq. 3.1: alpha = 1 + n / sum
    ln(v_i / v_min), b = alpha - 1), bodies and fines (fines by size class, expected
    counts and log sums). The paper gives no field exponent. From the record: if Table 1's
    N pieces are a power-law sample above v_min, b ln(v_max / v_min) is the largest of N
    unit exponentials, P(<= x) = (1 - e^-x)^N, so b_q = -ln(1 - q^(1/N)) / ln(v_max /
    v_min); field value b_0.5, band [b_0.05, b_0.95].
(c) ``fines_share``: the share of the event's volume in pieces below v_min. The field's
    power law continued below v_min holds N b v_min / ((1 - b) V) of the volume V (b < 1);
    field value at b_0.5, band [0, that share at b_0.95]: the field saw nothing below v_min
    and its RBSD total equals its IBSD total, so a deposit may end at v_min but holds no
    more fine volume than its own power law puts there.
(d) ``largest_ratio``: the event's largest piece over the volume of its own in-situ block.
    Band [v_max / V, 1]: Table 1's largest piece came from a block no larger than the event.
    The paper prints no number for it.

Each quantity is computed per member of the ensemble (one simulated event); the row of an
event gives the members' median, their 5-95 % range, the field value and the band, and the
median passes when it lies inside the band. An event passes when all four pass.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.atomic_io import write_text_atomic
from ..core.physics import d_eq_from_volume
from .field_surrogate import replicate_blocks
from .field_validation import BlockResult, FieldEvent
from .piece_counts import fines_pieces_at_least, largest_piece_m3

__all__ = ["QUANTITIES", "LARGE_PIECE_FRACTION", "CLASS_RATIO", "fines_volume_below", "fines_log_sum",
           "rbsd_exponent", "member_quantities", "field_exponent", "field_fines_share", "field_bands",
           "compare_members", "verdict", "verdict_line", "COMPARISON_COLUMNS", "write_comparison_csv",
           "no_breakage_blocks", "all_fines_blocks", "surrogate_members", "replicate_members", "flat_comparison"]

#: the four quantities, in the order of the table
QUANTITIES = ("large_pieces", "rbsd_exponent", "fines_share", "largest_ratio")
#: the inset's threshold: a piece above this fraction of its in-situ block's volume
LARGE_PIECE_FRACTION = 0.05
#: fines size classes: class j holds sizes in (upper_j / 2, upper_j] (the breakage callback's)
CLASS_RATIO = 2.0
#: quantiles of the field exponent that make its value and band
FIELD_QUANTILES = (0.05, 0.5, 0.95)


# --------------------------------------------------------------------------- fines classes
def fines_volume_below(class_upper_m, class_volume_m3, v_min_m3: float, class_ratio: float = CLASS_RATIO) -> float:
    """Fines volume in pieces below ``v_min_m3``: a class's mass is uniform in ln d (``piece_counts``)."""
    up = np.asarray(class_upper_m, dtype=float)
    vol = np.asarray(class_volume_m3, dtype=float)
    if up.size == 0:
        return 0.0
    d_min = float(d_eq_from_volume(v_min_m3))
    share = np.clip(np.log(np.minimum(d_min, up) / (up / class_ratio)) / math.log(class_ratio), 0.0, 1.0)
    return float(np.sum(vol * share))


def fines_log_sum(class_upper_m, class_volume_m3, v_min_m3: float, class_ratio: float = CLASS_RATIO) -> tuple:
    """(expected number of fines pieces >= v_min, expected sum of ln(v / v_min) over them).

    In a class of volume V on (a, u] the pieces per unit d are K d^-4, K = V / ln(u/a) * 6/pi;
    ln(v / v_min) = 3 ln(d / d_min), so the sum over d in [d_lo, u] is
    K [d_lo^-3 (ln(d_lo/d_min) + 1/3) - u^-3 (ln(u/d_min) + 1/3)], d_lo = max(a, d_min).
    """
    up = np.asarray(class_upper_m, dtype=float)
    vol = np.asarray(class_volume_m3, dtype=float)
    if up.size == 0:
        return 0.0, 0.0
    d_min = float(d_eq_from_volume(v_min_m3))
    keep = up > d_min
    up, vol = up[keep], vol[keep]
    d_lo = np.maximum(up / class_ratio, d_min)
    k = vol / math.log(class_ratio) * 6.0 / math.pi
    n = k * (d_lo ** -3.0 - up ** -3.0) / 3.0
    s = k * (d_lo ** -3.0 * (np.log(d_lo / d_min) + 1.0 / 3.0) - up ** -3.0 * (np.log(up / d_min) + 1.0 / 3.0))
    return float(np.sum(n)), float(np.sum(s))


def rbsd_exponent(body_volumes_m3, class_upper_m, class_volume_m3, v_min_m3: float) -> tuple:
    """(b, n): the maximum-likelihood b of N(>v) ~ v^-b above ``v_min_m3`` (Clauset et al. 2009, Eq. 3.1)
    and the number of pieces it rests on (bodies plus expected fines pieces); b is NaN without a piece
    above v_min. Its standard error is b / sqrt(n) (their Eq. 3.2)."""
    v = np.asarray(body_volumes_m3, dtype=float)
    v = v[v >= v_min_m3]
    n_f, s_f = fines_log_sum(class_upper_m, class_volume_m3, v_min_m3)
    n = v.size + n_f
    s = float(np.sum(np.log(v / v_min_m3))) + s_f
    return (n / s if s > 0 else math.nan), float(n)


# --------------------------------------------------------------------------- one simulated event
def _cat(blocks, attr) -> np.ndarray:
    arrs = [np.asarray(getattr(b, attr), dtype=float) for b in blocks]
    return np.concatenate(arrs) if arrs else np.empty(0)


#: relative rounding of a body's volume read back from its run (mass / density, summed cells)
VOLUME_ROUNDING = 1e-9


def _no_larger_than_its_block(ratio: float) -> float:
    """A piece's volume over its in-situ block's, with the read-back rounding of an unbroken block
    (0.0006000000000000004 m^3 for 0.0006) taken off: 1 + 1e-9 and below count as 1; a larger
    ratio is kept, so that a run that made volume fails the band.

    >>> _no_larger_than_its_block(1.0000000000000007), _no_larger_than_its_block(1.01)
    (1.0, 1.01)
    """
    return 1.0 if 1.0 < ratio <= 1.0 + VOLUME_ROUNDING else ratio


def member_quantities(event: FieldEvent, blocks: list) -> dict:
    """(a)-(d) of one simulated event from its per-block results (``BlockResult``; failed runs left out).

    NaN for every quantity when no run completed.
    """
    ok = [b for b in blocks if b.status == "completed"]
    if not ok:
        return {q: math.nan for q in QUANTITIES} | {"exponent_pieces": 0.0}
    v_min = float(event.min_measured_volume_m3)
    n_large = 0.0
    best, best_ratio = -math.inf, math.nan
    for b in ok:
        v0 = float(b.initial_volume_m3)
        bodies = np.asarray(b.fragment_volumes_m3, dtype=float)
        n_large += np.count_nonzero(bodies > LARGE_PIECE_FRACTION * v0)
        n_large += fines_pieces_at_least(b.fines_class_upper_m, b.fines_class_volume_m3, LARGE_PIECE_FRACTION * v0)
        top = largest_piece_m3(bodies, b.fines_class_upper_m, b.fines_class_volume_m3)
        if np.isfinite(top) and top > best:
            best, best_ratio = top, _no_larger_than_its_block(top / v0)
    bodies = _cat(ok, "fragment_volumes_m3")
    ups, vols = _cat(ok, "fines_class_upper_m"), _cat(ok, "fines_class_volume_m3")
    b_hat, n_tail = rbsd_exponent(bodies, ups, vols, v_min)
    total = float(bodies.sum() + vols.sum())
    below = float(bodies[bodies < v_min].sum()) + fines_volume_below(ups, vols, v_min)
    return {"large_pieces": float(n_large), "rbsd_exponent": b_hat,
            "fines_share": below / total if total > 0 else math.nan,
            "largest_ratio": float(best_ratio), "exponent_pieces": n_tail}


def surrogate_members(event: FieldEvent, histories_by_ibsd: list, mat, law, min_fragment_fraction: float,
                      n_replicates: int, seed: int = 1, t10_rule: str | None = None, strengths=None) -> list:
    """(a)-(d) of every simulated event of the field surrogate (``field_surrogate.replicate_blocks``, same
    arguments and so the same draws as its ``simulate_event``): one dict per IBSD and replicate."""
    kw = {} if t10_rule is None else {"t10_rule": t10_rule}
    return replicate_members(event, replicate_blocks(histories_by_ibsd, mat, law, min_fragment_fraction, n_replicates,
                                                     seed=seed, strengths=strengths, **kw))


def replicate_members(event: FieldEvent, replicates) -> list:
    """(a)-(d) of each simulated event of ``replicates`` (``field_surrogate.replicate_blocks``' items)."""
    return [member_quantities(event, blocks) for _, _, blocks, _ in replicates]


# --------------------------------------------------------------------------- Table 1's side
def field_exponent(event: FieldEvent, q: float = 0.5) -> float:
    """b at quantile ``q`` of the largest of Table 1's N pieces (module docstring, (b))."""
    n = int(event.rbsd_measured_blocks)
    span = math.log(float(event.max_measured_volume_m3) / float(event.min_measured_volume_m3))
    return -math.log(-math.expm1(math.log(q) / n)) / span


def field_fines_share(event: FieldEvent, b: float) -> float:
    """Share of the event's volume below v_min under the field's power law of exponent ``b``, N b v_min /
    ((1 - b) V); infinite for b >= 1 (the power law would put unbounded volume below v_min)."""
    if b >= 1.0:
        return math.inf
    return (event.rbsd_measured_blocks * b * event.min_measured_volume_m3
            / ((1.0 - b) * event.total_volume_rbsd_m3))


def field_bands(event: FieldEvent) -> dict:
    """{quantity: (field value, band low, band high, reason)} from Table 1 (module docstring)."""
    n = int(event.rbsd_measured_blocks)
    v_min, v_max = float(event.min_measured_volume_m3), float(event.max_measured_volume_m3)
    total = float(event.total_volume_rbsd_m3)
    b05, b50, b95 = (field_exponent(event, q) for q in FIELD_QUANTILES)
    return {
        "large_pieces": (math.nan, 1.0, float(n),
                         f"not printed by the paper; >= 1: v_max/V = {v_max / total:.2f} > 0.05; <= the {n} measured "
                         f"pieces (a piece above 5 % of a block above 20 v_min is above v_min)"),
        "rbsd_exponent": (b50, b05, b95,
                          f"no field exponent in the paper; Table 1's N = {n} pieces spanning v_max/v_min = "
                          f"{v_max / v_min:.3g}: 5-95 % of the exponents under which that span is the largest of "
                          f"N power-law draws"),
        "fines_share": (field_fines_share(event, b50), 0.0, field_fines_share(event, b95),
                        f"the field's power law continued below v_min = {v_min:g} m3 at b_0.5 (value) and b_0.95 "
                        f"(upper end); nothing was measured below v_min and the RBSD total equals the IBSD total"),
        "largest_ratio": (math.nan, v_max / total, 1.0,
                          f"not printed by the paper; the largest piece {v_max:g} m3 came from a block no larger "
                          f"than the event's {total:g} m3"),
    }


# --------------------------------------------------------------------------- the ensemble against the bands
def _summary(values) -> tuple:
    """(median, p05, p95, defined members): NaN median when half the members or more are undefined."""
    v = np.asarray(values, dtype=float)
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return math.nan, math.nan, math.nan, 0
    med = float(np.median(fin)) if 2 * fin.size > v.size else math.nan
    return med, float(np.quantile(fin, 0.05)), float(np.quantile(fin, 0.95)), int(fin.size)


COMPARISON_COLUMNS = ["event", "quantity", "simulated_median", "simulated_p05", "simulated_p95", "members",
                      "members_defined", "field_value", "band_lo", "band_hi", "passes", "band_reason"]


def compare_members(event: FieldEvent, members: list, bands: dict | None = None) -> list:
    """One row per quantity (keys :data:`COMPARISON_COLUMNS`) from the members' :func:`member_quantities`.

    ``bands``: {quantity: (value, lo, hi, reason)} replacing :func:`field_bands` (what a test
    loosens to show a wrong band lets a wrong law through)."""
    bands = {**field_bands(event), **(bands or {})}
    rows = []
    for q in QUANTITIES:
        med, p05, p95, n_def = _summary([m[q] for m in members])
        value, lo, hi, why = bands[q]
        rows.append({"event": event.name, "quantity": q, "simulated_median": med, "simulated_p05": p05,
                     "simulated_p95": p95, "members": len(members), "members_defined": n_def, "field_value": value,
                     "band_lo": lo, "band_hi": hi, "passes": bool(np.isfinite(med) and lo <= med <= hi),
                     "band_reason": why})
    return rows


def verdict(rows: list) -> bool:
    """True when every quantity of the event passes."""
    return bool(rows) and all(r["passes"] for r in rows)


def verdict_line(rows: list) -> str:
    """One line: the event, PASS or FAIL, and each quantity's median against its band."""
    parts = [f"{r['quantity']} {r['simulated_median']:.3g} in [{r['band_lo']:.3g}, {r['band_hi']:.3g}]: "
             f"{'yes' if r['passes'] else 'NO'}" for r in rows]
    return f"{rows[0]['event']}: comparison that can fail {'PASS' if verdict(rows) else 'FAIL'} ({'; '.join(parts)})"


def flat_comparison(rows: list) -> dict:
    """One flat dict of :func:`compare_members`' rows (a table row per prediction, as held_out.csv's):
    ``<quantity>_{median,p05,p95,field,band_lo,band_hi,passes}`` and ``comparison_passes`` (:func:`verdict`)."""
    out = {}
    for r in rows:
        q = r["quantity"]
        out.update({f"{q}_median": r["simulated_median"], f"{q}_p05": r["simulated_p05"],
                    f"{q}_p95": r["simulated_p95"], f"{q}_field": r["field_value"], f"{q}_band_lo": r["band_lo"],
                    f"{q}_band_hi": r["band_hi"], f"{q}_passes": r["passes"]})
    out["comparison_passes"] = verdict(rows)
    return out


def write_comparison_csv(rows: list, path):
    """The comparison table (one row per event and quantity), atomically, with a comment line on its source."""
    head = "# the comparison that can fail (workflows/analysis/field_comparison.py; docs/validation.md)\n"
    df = pd.DataFrame(rows, columns=COMPARISON_COLUMNS)
    write_text_atomic(Path(path), head + df.to_csv(index=False, float_format="%.6g"))
    return Path(path)


# --------------------------------------------------------------------------- the two laws that must fail
def no_breakage_blocks(volumes_m3) -> list:
    """What a law that breaks nothing leaves: every in-situ block whole."""
    return [BlockResult(float(v), np.array([float(v)])) for v in volumes_m3]


def all_fines_blocks(volumes_m3, top_fraction: float = 0.25, classes: int = 20) -> list:
    """What a law that grinds every block to fines leaves: its whole volume as fines, equal volume in each of
    ``classes`` factor-2 size classes below ``top_fraction`` of its size (mass uniform in ln d)."""
    out = []
    for v in volumes_m3:
        d = float(d_eq_from_volume(float(v)))
        ups = top_fraction * d / CLASS_RATIO ** np.arange(classes)
        out.append(BlockResult(float(v), np.empty(0), float(v), fines_class_upper_m=ups,
                               fines_class_volume_m3=np.full(classes, float(v) / classes)))
    return out
