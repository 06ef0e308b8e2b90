"""The engines' side-by-side tables (workflows/analysis/engine_compare.py): pairs joined on the
point and seed, and a pair with a run its time guard cut kept in the pairs table but left out of
the medians and the summary (a cut run's outcome is not final)."""
from __future__ import annotations

import math

import pandas as pd

from workflows.analysis.engine_compare import KEY, MEASURES, compare, point_table, summary


def _runs(engine, rows):
    out = []
    for (seed, broke, e1, br, cut) in rows:
        r = {k: math.nan for k in MEASURES}
        r.update(engine=engine, lithology="limestone", block_size_m=0.5, height_m=60.0, seed=seed, broke=broke,
                 n_breakages=broke, e1_j_per_kg=e1, e1_over_gh=e1 / (9.81 * 60.0), br=br, cut=cut,
                 end_reason="max_time" if cut else "rest", run_dir=f"/{engine}/{seed}")
        out.append(r)
    return pd.DataFrame(out)


def test_cut_pairs_are_kept_marked_and_left_out_of_every_median():
    y = _runs("yade", [(1, 1, 10.0, 0.40, 0), (2, 1, 12.0, 0.42, 0), (3, 1, 11.0, 0.41, 1)])
    lg = _runs("liggghts", [(1, 1, 11.0, 0.41, 0), (2, 1, 13.2, 0.44, 0), (3, 0, 2.0, 0.0, 0)])
    pairs = compare(y, lg)
    assert len(pairs) == 3 and list(pairs.sort_values("seed")["either_cut"]) == [0, 0, 1]
    assert set(KEY) <= set(pairs.columns)
    s = summary(pairs)
    # the cut pair (seed 3: YADE stopped by its guard, LIGGGHTS unbroken) would count as a disagreement
    assert s["pairs"] == 2 and s["pairs_left_out_cut"] == 1 and s["outcome_agrees"] == 2
    assert math.isclose(s["e1_ratio_median"], 1.1, rel_tol=1e-12)
    pt = point_table(pairs)
    assert int(pt["n_seeds"].iloc[0]) == 2 and math.isclose(float(pt["br_yade"].iloc[0]), 0.41, rel_tol=1e-12)
