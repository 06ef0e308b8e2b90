"""How precise is the median of a validation ensemble? Offline, on a calibrate-field directory.

    .venv/bin/python -m workflows.studies.ensemble_precision DIR [--replicates 20] [--trials 60] [--independent]

For each event, at the d0 that DIR's ``field_fit.json`` fitted on it, ``--trials`` ensembles
of ``rockfrag validate``'s shape (every IBSD seed of DIR's ``histories.csv`` times R strength
replicates per block, stratified as :func:`validation.stratified_strengths` draws them, or
independent with ``--independent``) are simulated with the field surrogate
(``analysis.field_surrogate``: first breakage, t10 rule of the fit), and the 5 / 50 / 95 %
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

from breakage_plugin import SizeLaw, breakage_t10, load_material, sample_fragment_volumes

from ..analysis import field_validation as fv
from ..analysis.field_surrogate import first_breakage
from ..analysis.piece_counts import pieces_at_least
from .t10_rule_offline import records_from_histories
from .validation import stratified_strengths


def ensemble_median(per_ibsd: list, mat, law, v_min_m3: float, replicates: int, rule: str, trial: int,
                    independent: bool, rng) -> float:
    """Median count of one simulated ensemble (all IBSDs x ``replicates`` strengths per block)."""
    counts = []
    for _, blocks in per_ibsd:
        ok = [b for b in blocks if b.status == "completed"]
        if independent:
            u = rng.random((replicates, len(ok)))
        else:
            u = np.stack([stratified_strengths(1000 * trial + b.ibsd_seed, b.index, replicates)
                          if replicates > 1 else rng.random(1) for b in ok], axis=1)
        res = [first_breakage(b.energies_j_per_kg, b.d_m, mat, law, u[:, j]) for j, b in enumerate(ok)]
        for r in range(replicates):
            bodies, ups, vols = [], [], []
            for j, b in enumerate(ok):
                broke, pb = res[j][0][r], res[j][1][r]
                if not broke:
                    bodies.append(np.array([b.volume_m3]))
                    continue
                smp = sample_fragment_volumes(b.volume_m3, breakage_t10(pb, u[r, j], mat, rule), mat, 0.25 * b.d_m, rng)
                bodies.append(np.asarray(smp.volumes_m3))
                ups.append(np.asarray(smp.fines_class_upper_m))
                vols.append(np.asarray(smp.fines_class_volume_m3))
            counts.append(pieces_at_least(np.concatenate(bodies), np.concatenate(ups) if ups else np.empty(0),
                                          np.concatenate(vols) if vols else np.empty(0), v_min_m3))
    return float(np.median(counts))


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
    for f in ("histories.csv", "field_fit.json"):
        if not (a.dir / f).is_file():
            print(f"error: {a.dir / f} not found (run rockfrag calibrate-field --out {a.dir} first)", file=sys.stderr)
            return 2
    fit = json.loads((a.dir / "field_fit.json").read_text())
    rule = fit["settings"]["t10_rule"]
    per_event = fit["fits"]["tavares"]["per_event"]
    known = fv.load_events()
    rng = np.random.default_rng(5)
    for name, per in records_from_histories(a.dir / "histories.csv").items():
        ev = known[name]
        mat = load_material(ev.lithology)
        d0 = per_event[name]["value"]
        law = SizeLaw("tavares", d0_m=d0, phi=1.0)
        med = np.array([ensemble_median(per, mat, law, float(ev.min_measured_volume_m3), a.replicates, rule, k + 1,
                                        a.independent, rng) for k in range(a.trials)])
        q = np.quantile(med, [0.05, 0.5, 0.95])
        within = np.mean(np.abs(med / ev.rbsd_measured_blocks - 1) <= 0.25)
        print(f"{name}: d0 {d0:.4g} m, {len(per)} IBSDs x R = {a.replicates} "
              f"({'independent' if a.independent else 'stratified'}): ensemble median 5/50/95 % "
              f"{q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} (Table 1: {ev.rbsd_measured_blocks}; within 25 % in "
              f"{100 * within:.0f} % of {a.trials} ensembles)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
