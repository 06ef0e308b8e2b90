"""The engines agree on an elastic sphere drop on a fixed sphere bed (real YADE and real LIGGGHTS).

Shown to fail on a wrong model (by hand, once): with LIGGGHTS' restitution mapped from 0.9
instead of the lithology's 0.48 (contact_model.ContactMap.restitution), the fixed-bed rebound
differed by +258 % (peak force +29 %) and the test failed.
"""
from __future__ import annotations

from workflows.studies.engine_check import TOLERANCE, run_check


def test_fixed_bed_drop_agrees_within_5_percent(tmp_path):
    s = run_check(tmp_path, "limestone", cases=("fixed",))
    pair = s["pairs"][0]
    assert abs(pair["rebound_height_m_rel_diff"]) <= TOLERANCE, pair
    assert abs(pair["peak_force_n_rel_diff"]) <= TOLERANCE, pair
    runs = {r["engine"] + "_" + r["law"]: r for r in s["runs"]}
    # a real rebound, below the drop's energy: 0 < h < v^2 / 2g
    assert 0.0 < runs["liggghts_hertz"]["rebound_height_m"] < 1.0 / (2 * 9.81)
    # YADE's scene law (linear, k = E R*) is stiffer than Hertz at these overlaps: a larger peak force
    assert runs["yade_scene"]["peak_force_n"] > 2.0 * runs["yade_hertz"]["peak_force_n"]
