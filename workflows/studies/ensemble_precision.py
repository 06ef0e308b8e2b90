"""How precise is the median of a validation ensemble? Offline, on a calibrate-field directory.

    rockfrag ensemble-precision DIR [--replicates 20] [--trials 60] [--independent]

For each event, at the d0 that DIR's ``field_fit.json`` fitted on it, ``--trials`` ensembles
of ``rockfrag validate``'s shape (every IBSD seed of DIR's ``histories.csv`` times R strength
replicates per block, stratified as :func:`validation.stratified_strengths` draws them, or
independent with ``--independent``) are simulated with the field surrogate
(``analysis.field_surrogate``: first breakage, the fit's t10 rule and minimum fragment size), and the 5 / 50 / 95 %
points of their median count are printed: the sampling precision of the validation's point
prediction. It is how ``validation.DEFAULT_REPLICATES`` was chosen (docs/validation.md).
Nothing is run in YADE and nothing is written.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from breakage_plugin import SizeLaw, load_material

from ..analysis import field_validation as fv
from ..analysis.field_surrogate import simulate_event
from .t10_rule_offline import records_from_histories
from .validation import check_replicates, stratified_strengths


def ensemble_median(per_ibsd: list, mat, law, v_min_m3: float, min_fragment_fraction: float, replicates: int,
                    rule: str, trial: int, independent: bool) -> float:
    """Median count of one simulated ensemble (all IBSDs x ``replicates`` strengths per block), trial ``trial``."""
    def stratified(blocks, r):
        return np.stack([stratified_strengths(1000 * trial + b.ibsd_seed, b.index, r) for b in blocks], axis=1)

    out = simulate_event([blocks for _, blocks in per_ibsd], mat, law, v_min_m3, min_fragment_fraction, replicates,
                         seed=trial, t10_rule=rule, strengths=None if independent or replicates == 1 else stratified)
    return float(np.median(out.pieces))


def run_precision(directory, replicates: int, trials: int, independent: bool, out=print) -> None:
    """Print, per event of a calibrate-field ``directory``, the 5 / 50 / 95 % points of the median count of
    ``trials`` simulated ensembles (module docstring); ValueError for a directory without its files."""
    directory = Path(directory)
    check_replicates(replicates, "--replicates")      # the validation's batches of strata
    if trials < 1:
        raise ValueError(f"--trials must be >= 1, got {trials!r}")
    for f in ("histories.csv", "field_fit.json"):
        if not (directory / f).is_file():
            raise ValueError(f"{directory / f} not found (run rockfrag calibrate-field --out {directory} first)")
    fit = json.loads((directory / "field_fit.json").read_text())
    rule, mff = fit["settings"]["t10_rule"], fit["settings"]["min_fragment_fraction"]
    per_event = fit["fits"]["tavares"]["per_event"]
    known = fv.load_events()
    for name, per in records_from_histories(directory / "histories.csv").items():
        ev = known[name]
        mat = load_material(ev.lithology)
        d0 = per_event[name]["value"]
        law = SizeLaw("tavares", d0_m=d0, phi=1.0)
        med = np.array([ensemble_median(per, mat, law, float(ev.min_measured_volume_m3), mff, replicates, rule,
                                        k + 1, independent) for k in range(trials)])
        q = np.quantile(med, [0.05, 0.5, 0.95])
        within = np.mean(fv.count_within(med, ev.rbsd_measured_blocks))
        out(f"{name}: d0 {d0:.4g} m, {len(per)} IBSDs x R = {replicates} "
            f"({'independent' if independent else 'stratified'}): ensemble median 5/50/95 % "
            f"{q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} (Table 1: {ev.rbsd_measured_blocks}; within 25 % in "
            f"{100 * within:.0f} % of {trials} ensembles)")
