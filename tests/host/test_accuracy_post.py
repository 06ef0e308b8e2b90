"""Post-processing of ``rockfrag accuracy`` (workflows/studies/accuracy.py) on hand-made tables."""
import math

import numpy as np
import pandas as pd
import pytest

from workflows.analysis.run_measures import d50_m
from workflows.studies.accuracy import (MIN_NOISE_BR, SCENES, knob_summary, noise_floor, quick_study, recommend,
                                restrict, settings, setting_fields)
from workflows.analysis.distributions import RunDistributions


def _dist(sizes, F):
    s = np.asarray(sizes, float)
    return RunDistributions(s, np.zeros_like(s), np.asarray(F, float), np.zeros_like(s), s[0], s[-1], 2.5)


def test_d50_interpolates_in_log_size():
    assert d50_m(_dist([0.01, 0.1, 1.0], [0.0, 0.5, 1.0])) == pytest.approx(0.1)
    assert d50_m(_dist([0.01, 1.0], [0.0, 1.0])) == pytest.approx(0.1)       # half-way in log
    assert math.isnan(d50_m(_dist([0.01, 1.0], [0.0, 0.4])))


def _rows(scene, knob, value, seeds, br, wall, ref=False, finest=False):
    return [dict(scene=scene, knob=knob, value=value, is_reference=ref, is_finest=finest, seed=s, status="completed",
                 Br=b, d50_m=0.1, d50_rel_error=0.0, wall_s=wall, run_dir=f"{scene}/{knob}/{value}/{s}", message="")
            for s, b in zip(seeds, br)]


def test_recommendation_is_the_cheapest_value_within_the_noise_floor():
    rows = (_rows("A", "k", "coarse", [1], [0.52], 1.0)
            + _rows("A", "k", "mid", [1, 2, 3], [0.50, 0.53, 0.47], 3.0, ref=True)
            + _rows("A", "k", "fine", [1], [0.505], 10.0, finest=True))
    df = pd.DataFrame(rows)
    df["Br_error"] = df["Br"] - 0.505
    floors = noise_floor(df)
    assert floors["A"]["Br_std"] == pytest.approx(np.std([0.50, 0.53, 0.47], ddof=1))
    summ = knob_summary(df, floors)
    assert summ["k"]["coarse"]["acceptable"] and summ["k"]["coarse"]["mean_cost_vs_finest"] == pytest.approx(0.1)
    rec = recommend(summ)
    assert rec["k"]["value"] == "coarse"
    # outside the noise floor: the next cheapest acceptable value
    df.loc[df["value"] == "coarse", "Br"] = 0.9
    assert recommend(knob_summary(df, floors))["k"]["value"] == "mid"
    # a value that failed somewhere is never recommended
    df.loc[df["value"] == "mid", "status"] = "failed"
    assert recommend(knob_summary(df, noise_floor(df.assign(is_reference=df["value"] == "fine"))))["k"]["value"] == "fine"
    assert MIN_NOISE_BR > 0


def test_ladder_varies_one_knob_at_a_time():
    study = quick_study()
    sets = settings(study)
    ref = {k.name: k.reference for k in study.knobs}
    assert len({s.scene.name for s in sets}) == 3 and {s.scene for s in sets} == set(SCENES)
    for s in sets:
        fid = s.point.fidelity
        D = s.scene.block_size_m
        other = dict(study.reference, **{s.knob: s.value})   # the reference with this one knob changed
        assert setting_fields(other, s.scene, study.window_fraction) == fid
        assert fid["breakage_enabled"] is True and fid["min_fragment_size_m"] > 0
        if s.knob != "min_fragment_fraction":
            assert fid["min_fragment_size_m"] == pytest.approx(ref["min_fragment_fraction"] * D)
    names = [s.point.name for s in sets if s.is_reference]
    assert len(set(names)) == 3 * len(study.seeds_reference)   # the reference is one point per scene and seed


def test_restrict_refuses_unknown_names():
    with pytest.raises(ValueError, match="scene must be one of"):
        restrict(quick_study(), scenes=["granite_D1_h1"])
    with pytest.raises(ValueError, match="knob must be one of"):
        restrict(quick_study(), knobs=["dt"])
    with pytest.raises(ValueError, match="seeds_reference"):
        restrict(quick_study(), seeds_reference=1)


def test_noise_band_is_the_95_percent_band_of_a_difference_of_means():
    from workflows.studies.accuracy import noise_band
    assert noise_band(0.1, 1, 1) == pytest.approx(1.96 * 0.1 * math.sqrt(2.0))
    assert noise_band(0.1, 1, 3) == pytest.approx(1.96 * 0.1 * math.sqrt(1.0 + 1.0 / 3.0))
    assert noise_band(0.0, 1, 1) == pytest.approx(1.96 * MIN_NOISE_BR * math.sqrt(2.0))   # floored sigma
    assert noise_band(float("nan"), 3, 3) > 0 and math.isnan(noise_band(0.1, 0, 3))
