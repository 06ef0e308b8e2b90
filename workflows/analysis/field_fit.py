"""The field calibration's statistics: likelihood of Table 1 under the size law, fits and intervals.

What is fitted, and on what
---------------------------
Only what the field measured: for each event of Table 1, the number of blocks at or above
its smallest measured volume (``rbsd_measured_blocks``) and the largest measured block.
The free parameter is the field-scale parameter of a size-law family
(``breakage_plugin/size_law.py``): d0 of ``"tavares"`` (phi fixed at 1, Vogel-Peukert
below d0) or gamma of ``"power"``. Every other constant is Table 3's. The IBSD is the
documented synthetic rule for a fixed list of seeds (default 1-5, fixed before any fit and
never chosen for its result) or the user's ``--ibsd``; the synthetic IBSD is an unknown
input, so the fit averages over those draws instead of picking one.

Model of one event (``field_surrogate``): the recorded stressing events of every in-situ
block (``studies/field_records``, runs exactly like ``rockfrag validate``'s, with breakage
recorded but not applied), the criterion evaluated offline, the progeny sampled;
replicates over strengths, progeny draws and IBSD seeds give the predictive distribution
of (N, V_max).

Likelihood: the field values are one observation each, with an observation error taken
log-normal and independent, sigma_N for the count and sigma_V for the largest volume
(defaults :data:`COUNT_SIGMA`, :data:`VOLUME_SIGMA`, documented assumptions); the
likelihood of an event is the predictive density of the observation, estimated from the
replicates as mean_r phi_N(ln N_obs - ln N_r) phi_V(ln V_obs - ln V_r) (a kernel estimate
whose kernel IS the observation error, so it is unbiased for that error model). Events are
independent: the log-likelihoods add. The maximum is found on a grid of the parameter and
the 95% interval is the profile-likelihood set 2 (l_max - l) <= 3.84 (chi-square, 1 dof),
its ends interpolated between grid points; an interval that reaches the grid's end is
reported open on that side, one with fewer than three grid points inside is flagged
``grid_limited``. The Monte-Carlo standard error of l at the maximum is reported.

Fits: shared by the three lithologies (all events), each lithology on its own event, and
the held-out test (fit a shared value on two events, predict the third, each event in
turn), reported whatever it shows. The size laws without a parameter (:data:`FIXED_LAWS`:
the paper's literal Eq. 8 and Vogel-Peukert) fit nothing, so each event is held out from
them already: their predictions are rows of the same table (``fitted_on`` "nothing"). Beside
them, each family at its laboratory-only value (``laboratory_size_effect``: Table 3 and a
published laboratory size effect, no field data; ``fitted_on`` "laboratory"; NaN with the
reason where no value can be derived). Every row also carries the comparison that can fail
(``field_comparison``: the four non-input quantities' median and 5-95 % over the same
replicates, their bands and verdicts, and ``comparison_passes``), and whether the predicted
count is within 50 % of Table 1's (``blocks_within_50pct``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from breakage_plugin import DEFAULT_T10_RULE, SizeLaw, load_material
from breakage_plugin.size_law import LAWS

from ..scene.fidelity import DEFAULT_FIDELITY
from ..scene.spec_base import DEFAULT_SIZE_LAW

from . import field_comparison as fcmp
from . import field_validation as fv
from .field_surrogate import EventOutcomes, outcomes_of, replicate_blocks, simulate_event
from .laboratory_size_effect import load_laboratory_values

__all__ = ["FAMILIES", "DEFAULT_FAMILIES", "FIXED_LAWS", "COUNT_SIGMA", "VOLUME_SIGMA", "DEFAULT_IBSD_SEEDS", "CHI2_1_95", "Family", "event_loglik",
           "profile_interval", "FieldFit", "fit_field"]

#: observation error of a field count (log scale): Table 1's two counts of Vallirana, ln(63 / 57)
COUNT_SIGMA = math.log(63.0 / 57.0)
#: observation error of the largest measured volume (log scale): assumed, a volume from three
#: tape-measured axes of +-8% each (3 x 0.08 ~ 0.25); not given by the paper
VOLUME_SIGMA = 0.25
DEFAULT_IBSD_SEEDS = (1, 2, 3, 4, 5)
#: size laws without a field parameter (breakage_plugin/size_law.py: no ``fit``), in name order, predicted
#: in the held-out table beside the fitted families
FIXED_LAWS = tuple(sorted(name for name, law in LAWS.items() if law.fit is None))
DEFAULT_REPLICATES = 200      # per IBSD draw and parameter value
CHI2_1_95 = 3.841458820694124


@dataclass(frozen=True)
class Family:
    """A size-law family with its one field-scale parameter and the grid it is scanned on."""

    law: str
    parameter: str
    grid: tuple
    log_scale: bool
    fixed: dict = field(default_factory=dict)

    def size_law(self, value: float) -> SizeLaw:
        return SizeLaw(self.law, **{self.parameter: float(value)}, **self.fixed)


#: the families the field calibration fits: every size law with a ``fit`` (breakage_plugin/size_law.py)
FAMILIES = {name: Family(name, law.fit.parameter, law.fit.grid, law.fit.log_scale, dict(law.fit.fixed))
            for name, law in LAWS.items() if law.fit is not None}
#: a held-out count agrees with Table 1's when within this relative distance of it (the issue's aim)
HELD_OUT_COUNT_TOLERANCE = 0.5
#: the families fitted when none are named: the scenes' default size law's first, then the others
DEFAULT_FAMILIES = tuple(sorted(FAMILIES, key=lambda name: name != DEFAULT_SIZE_LAW))


def event_loglik(out: EventOutcomes, n_obs: float, v_obs_m3: float, sigma_n: float = COUNT_SIGMA,
                 sigma_v: float = VOLUME_SIGMA) -> tuple:
    """(log-likelihood, its Monte-Carlo standard error) of one event's observation (module docstring)."""
    if out.pieces.size == 0:
        return -math.inf, math.nan
    zn = (math.log(n_obs) - np.log(np.maximum(out.pieces, 1e-300))) / sigma_n
    zv = (math.log(v_obs_m3) - np.log(np.maximum(out.largest_m3, 1e-300))) / sigma_v
    logk = -0.5 * (zn ** 2 + zv ** 2) - math.log(2.0 * math.pi * sigma_n * sigma_v)
    m = float(logk.max())
    w = np.exp(logk - m)
    mean = float(w.mean())
    se = float(w.std(ddof=1) / (mean * math.sqrt(w.size))) if w.size > 1 and mean > 0 else math.nan
    return m + math.log(mean), se


def profile_interval(grid, loglik, log_scale: bool) -> dict:
    """Maximum on the grid and the 95% profile-likelihood interval (ends interpolated; None = open)."""
    x = np.asarray(grid, dtype=float)
    ll = np.asarray(loglik, dtype=float)
    if not np.any(np.isfinite(ll)):
        return {"value": None, "ci95": [None, None], "loglik_max": None, "interval_is_connected": False}
    i = int(np.nanargmax(ll))
    thr = ll[i] - CHI2_1_95 / 2.0
    inside = np.isfinite(ll) & (ll >= thr)
    t = np.log(x) if log_scale else x

    def cross(j_out, j_in):
        a, b = ll[j_out], ll[j_in]
        f = 0.0 if not np.isfinite(a) else (thr - a) / (b - a)
        v = t[j_out] + f * (t[j_in] - t[j_out])
        return float(math.exp(v)) if log_scale else float(v)

    lo_j, hi_j = i, i
    while lo_j > 0 and inside[lo_j - 1]:
        lo_j -= 1
    while hi_j < len(x) - 1 and inside[hi_j + 1]:
        hi_j += 1
    lo = None if lo_j == 0 else cross(lo_j - 1, lo_j)
    hi = None if hi_j == len(x) - 1 else cross(hi_j + 1, hi_j)
    connected = bool(np.all(inside[lo_j:hi_j + 1])) and int(inside.sum()) == hi_j - lo_j + 1
    # fewer than three grid points inside: the interval's width is set by the grid and the
    # Monte-Carlo noise of the profile as much as by the data
    return {"value": float(x[i]), "ci95": [lo, hi], "loglik_max": float(ll[i]), "interval_is_connected": connected,
            "grid_points_inside": int(hi_j - lo_j + 1), "grid_limited": bool(hi_j - lo_j + 1 < 3)}


def _summary(out: EventOutcomes, n_obs: float, v_obs: float) -> dict:
    """Median and 5-95% of the predicted count and largest piece; share of replicates within the tolerances."""
    within = fv.count_within(out.pieces, n_obs) & fv.largest_within(out.largest_m3, v_obs)
    q = lambda a, p: float(np.quantile(a, p)) if a.size else math.nan  # noqa: E731
    return {"median_blocks": q(out.pieces, 0.5), "p05_blocks": q(out.pieces, 0.05), "p95_blocks": q(out.pieces, 0.95),
            "median_largest_m3": q(out.largest_m3, 0.5), "p05_largest_m3": q(out.largest_m3, 0.05),
            "p95_largest_m3": q(out.largest_m3, 0.95), "mean_broken": float(out.n_broken.mean()) if out.n_broken.size else math.nan,
            "share_within_tolerance": float(within.mean()) if within.size else math.nan}


def _held_out_row(family: str, parameter: str, ev, fitted_on: str, value, ci95, out: EventOutcomes | None,
                  members: list, basis: str = "") -> dict:
    """One row of held_out.csv: event ``ev`` predicted by ``family`` at ``value`` fitted on ``fitted_on``, with the
    comparison that can fail on ``members`` (the same replicates' :func:`field_comparison.member_quantities`).
    ``out`` None: no value to predict with (a laboratory row without a mapping), every prediction NaN."""
    if out is None:
        out = EventOutcomes(np.empty(0), np.empty(0), np.empty(0, int), np.empty(0, int))
    sm = _summary(out, ev.rbsd_measured_blocks, ev.max_measured_volume_m3)
    n_obs = float(ev.rbsd_measured_blocks)
    within = bool(abs(sm["median_blocks"] - n_obs) <= HELD_OUT_COUNT_TOLERANCE * n_obs)
    cmp = fcmp.flat_comparison(fcmp.compare_members(ev, members)) if members else {"comparison_passes": False}
    return {"family": family, "parameter": parameter, "held_out_event": ev.name, "fitted_on": fitted_on,
            "fitted_value": value, "ci95_lo": ci95[0], "ci95_hi": ci95[1],
            "predicted_blocks": sm["median_blocks"], "predicted_blocks_p05": sm["p05_blocks"],
            "predicted_blocks_p95": sm["p95_blocks"], "reported_blocks": int(ev.rbsd_measured_blocks),
            "predicted_largest_m3": sm["median_largest_m3"], "predicted_largest_m3_p05": sm["p05_largest_m3"],
            "predicted_largest_m3_p95": sm["p95_largest_m3"], "reported_largest_m3": float(ev.max_measured_volume_m3),
            "share_within_tolerance": sm["share_within_tolerance"], "blocks_within_50pct": within,
            **cmp, "basis": basis}


def _laboratory_rows(families, names, evs, predict) -> list:
    """held_out.csv rows of each family at its laboratory-only value (``laboratory_size_effect``), every event;
    a family with no laboratory value gets NaN rows with the reason."""
    lab = load_laboratory_values()
    rows = []
    for fam_name in families:
        fam = FAMILIES[fam_name]
        lv = lab.get(fam_name)
        for n in names:
            if lv is None or not lv.exists:
                why = lv.basis if lv is not None else "no laboratory value: family not in data/laboratory_size_effect.toml"
                rows.append(_held_out_row(fam_name, fam.parameter, evs[n], "laboratory", math.nan,
                                          (math.nan, math.nan), None, [], why))
                continue
            out, m = predict(n, fam.size_law(lv.value))
            rows.append(_held_out_row(fam_name, fam.parameter, evs[n], "laboratory", lv.value, (math.nan, math.nan),
                                      out, m, lv.basis))
    return rows


@dataclass
class FieldFit:
    profile: pd.DataFrame                 # family, value, event, loglik, mc_se, predictions
    fits: dict                            # family -> {"shared": ..., "per_event": {event: ...}}
    held_out: pd.DataFrame
    adopted: str
    settings: dict
    outcomes: dict = field(default_factory=dict)   # (family, value, event) -> EventOutcomes (kept for figures)


def fit_field(records: dict, families=DEFAULT_FAMILIES, n_replicates: int = DEFAULT_REPLICATES,
              sigma_n: float = COUNT_SIGMA, sigma_v: float = VOLUME_SIGMA, seed: int = 1,
              min_fragment_fraction: float = DEFAULT_FIDELITY.min_fragment_D, progress=None, t10_rule: str = DEFAULT_T10_RULE,
              fixed_laws=FIXED_LAWS) -> FieldFit:
    """Scan each family's grid, fit shared / per-event / held-out values (module docstring).

    ``records``: {event: [(ibsd, [BlockHistory, ...]), ...]} from ``studies.field_records.run_records``.
    """
    known = fv.load_events()
    evs = {name: known[name] for name in records}
    rows, outcomes = [], {}
    for fam_name in families:
        fam = FAMILIES[fam_name]
        for value in fam.grid:
            law = fam.size_law(value)
            for name, per in records.items():
                ev = evs[name]
                mat = load_material(ev.lithology)
                out = simulate_event([blocks for _, blocks in per], mat, law, float(ev.min_measured_volume_m3),
                                     min_fragment_fraction, n_replicates, seed, t10_rule)
                ll, se = event_loglik(out, ev.rbsd_measured_blocks, ev.max_measured_volume_m3, sigma_n, sigma_v)
                outcomes[(fam_name, value, name)] = out
                rows.append({"family": fam_name, "parameter": fam.parameter, "value": value, "event": name,
                             "lithology": ev.lithology, "loglik": ll, "mc_se": se,
                             **_summary(out, ev.rbsd_measured_blocks, ev.max_measured_volume_m3)})
            if progress:
                progress(f"calibrate-field: {fam_name} {fam.parameter} = {value:.4g} done")
    prof = pd.DataFrame(rows)

    def predict(n, law):
        """(EventOutcomes, the comparison's quantities per replicate) of event ``n`` under ``law``, from one
        pass over the replicates simulate_event draws (the same draws, so the same events)."""
        reps = list(replicate_blocks([blocks for _, blocks in records[n]], load_material(evs[n].lithology), law,
                                     min_fragment_fraction, n_replicates, seed, t10_rule))
        return outcomes_of(reps, float(evs[n].min_measured_volume_m3)), fcmp.replicate_members(evs[n], reps)

    fits, held = {}, []
    names = list(records)
    for fam_name in families:
        fam = FAMILIES[fam_name]
        p = prof[prof.family == fam_name]
        piv = p.pivot(index="value", columns="event", values="loglik").loc[list(fam.grid)]

        def fit_on(subset):
            ll = piv[subset].sum(axis=1).to_numpy()
            return profile_interval(fam.grid, ll, fam.log_scale)

        shared = fit_on(names)
        shared["mc_se_at_max"] = float(np.sqrt(sum(
            float(p[(p.value == shared["value"]) & (p.event == n)].mc_se.iloc[0]) ** 2 for n in names))) \
            if shared["value"] is not None else None
        per_event = {n: {**fit_on([n]), "lithology": evs[n].lithology} for n in names}
        fits[fam_name] = {"parameter": fam.parameter, "fixed": dict(fam.fixed), "shared": shared,
                          "per_event": per_event}
        for n in names:
            rest = [m for m in names if m != n]
            if not rest:
                continue
            f = fit_on(rest)
            out, m = predict(n, fam.size_law(f["value"]))
            held.append(_held_out_row(fam_name, fam.parameter, evs[n], " ".join(rest), f["value"], f["ci95"], out, m))
    for law in fixed_laws:     # nothing fitted: every event is held out from these laws
        for n in names:
            out, m = predict(n, law)
            held.append(_held_out_row(law, "", evs[n], "nothing", math.nan, (math.nan, math.nan), out, m))
    held += _laboratory_rows(families, names, evs, predict)
    best = max(fits, key=lambda f: fits[f]["shared"]["loglik_max"] if fits[f]["shared"]["loglik_max"] is not None
               else -math.inf)
    settings = {"families": list(families), "fixed_laws": list(fixed_laws), "n_replicates_per_ibsd": n_replicates,
                "sigma_n": sigma_n, "sigma_v": sigma_v, "seed": seed, "min_fragment_fraction": min_fragment_fraction, "t10_rule": t10_rule,
                "events": names,
                "ibsd": {n: [{"seed": ib.seed, "synthetic": ib.synthetic, "blocks": len(ib.volumes_m3),
                              "failed_records": sum(b.status != "completed" for b in bl)}
                             for ib, bl in records[n]] for n in names}}
    return FieldFit(prof, fits, pd.DataFrame(held), best, settings, outcomes)
