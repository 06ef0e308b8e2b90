"""How precise is the median of a validation ensemble? Offline, on a calibrate-field directory.

    .venv/bin/python -m workflows.studies.ensemble_precision DIR [--replicates 20] [--trials 60] [--independent]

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

import argparse
import json
import sys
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", type=Path, help="a rockfrag calibrate-field output directory")
    ap.add_argument("--replicates", type=int, default=20)
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--independent", action="store_true", help="independent strengths instead of stratified")
    a = ap.parse_args(argv)
    if a.replicates < 1 or a.trials < 1:
        print("error: --replicates and --trials must be >= 1", file=sys.stderr)
        return 2
    try:
        check_replicates(a.replicates, "--replicates")      # the validation's batches of strata
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for f in ("histories.csv", "field_fit.json"):
        if not (a.dir / f).is_file():
            print(f"error: {a.dir / f} not found (run rockfrag calibrate-field --out {a.dir} first)", file=sys.stderr)
            return 2
    fit = json.loads((a.dir / "field_fit.json").read_text())
    rule, mff = fit["settings"]["t10_rule"], fit["settings"]["min_fragment_fraction"]
    per_event = fit["fits"]["tavares"]["per_event"]
    known = fv.load_events()
    for name, per in records_from_histories(a.dir / "histories.csv").items():
        ev = known[name]
        mat = load_material(ev.lithology)
        d0 = per_event[name]["value"]
        law = SizeLaw("tavares", d0_m=d0, phi=1.0)
        med = np.array([ensemble_median(per, mat, law, float(ev.min_measured_volume_m3), mff, a.replicates, rule,
                                        k + 1, a.independent) for k in range(a.trials)])
        q = np.quantile(med, [0.05, 0.5, 0.95])
        within = np.mean(fv.count_within(med, ev.rbsd_measured_blocks))
        print(f"{name}: d0 {d0:.4g} m, {len(per)} IBSDs x R = {a.replicates} "
              f"({'independent' if a.independent else 'stratified'}): ensemble median 5/50/95 % "
              f"{q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} (Table 1: {ev.rbsd_measured_blocks}; within 25 % in "
              f"{100 * within:.0f} % of {a.trials} ensembles)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
