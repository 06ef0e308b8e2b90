"""Br with Hardin's ultimate distribution (default), the model's and the fractal one."""
import math

import pandas as pd
import pytest

from analysis_fixtures import seal_run, write_run
from workflows.analysis.analyze import AnalysisOptions, analyze_run
from workflows.analysis.distributions import DEFAULT_ULTIMATE

MODEL = AnalysisOptions(ultimate="model")


@pytest.mark.parametrize("lith", ["limestone", "ls_sandstone", "hs_sandstone"])
def test_one_breakage_at_a_is_br_one_with_the_model_fu_and_above_one_with_the_fractal(tmp_path, lith):
    rd = write_run(tmp_path / lith, lith, 1.0, 50.0, 1, 1.0, ultimate="model")   # Fc = progeny at t10 = A
    row, dist = analyze_run(rd, MODEL)
    assert row["ultimate"] == "model" and dist.ultimate == "model"
    assert row["Br"] == pytest.approx(1.0, abs=0.03)
    frac, _ = analyze_run(rd, AnalysisOptions(ultimate="fractal"))
    assert frac["Br"] > 1.05                      # the progeny at A is finer than a fractal Fu near the top
    half = write_run(tmp_path / f"{lith}_half", lith, 1.0, 50.0, 1, 0.5, ultimate="model")
    assert 0.4 < analyze_run(half, MODEL)[0]["Br"] < 0.6
    with pytest.raises(ValueError, match="ultimate"):
        AnalysisOptions(ultimate="weibull")


def test_hardin_fu_is_the_default_and_bounds_br_where_the_model_fu_does_not(tmp_path):
    assert DEFAULT_ULTIMATE == "hardin" and AnalysisOptions().ultimate == "hardin"
    # a fraction w ground below dm, the rest one core of d_eq (1 - w)^(1/3) D: Br = w plus the
    # core's own shrinkage, (1 - w) ln(D / d_core) / ln(dM/dm); Bp = ln(dM/dm) for one block
    for w in (1.0, 0.5, 0.0):
        row, dist = analyze_run(write_run(tmp_path / f"w{w}", "limestone", 1.0, 50.0, 1, w, ultimate="hardin"))
        core = (1 - w) * math.log(1 / (1 - w) ** (1 / 3)) / math.log(1e3) if w < 1 else 0.0
        assert row["ultimate"] == "hardin" and row["Br"] == pytest.approx(w + core, abs=1e-3)   # the grid step
        assert row["Bp"] == pytest.approx(math.log(1e3), rel=1e-6)
    # a run broken once at t10 = A and then ground finer (all its pieces at a hundredth of the block):
    # finer than the model's Fu near the top, so Br > 1 there; Hardin's Br stays in [0, 1]
    rd = tmp_path / "reground"
    write_run(rd, "limestone", 1.0, 50.0, 1, 1.0, ultimate="model")
    frags = pd.read_csv(rd / "fragments.csv")
    n = int(frags["volume_m3"].sum() / (math.pi / 6 * 0.01 ** 3))   # pieces of about D / 100
    vol = frags["volume_m3"].sum() / n                              # the mass of the block, all of it
    d = (6 * vol / math.pi) ** (1 / 3)
    frags = pd.DataFrame(dict(id=range(1, n + 1), parent_id=0, generation=2, volume_m3=vol,
                              mass_kg=vol * 2710.0, d_eq_m=d, x_m=0.0, y_m=0.0, z_m=0.0,
                              vx_m_per_s=0.0, vy_m_per_s=0.0, vz_m_per_s=0.0))
    frags.to_csv(rd / "fragments.csv", index=False)
    seal_run(rd, initial_rock_mass_kg=float(frags["mass_kg"].sum() + pd.read_csv(rd / "fines.csv")["mass_kg"].sum()))
    assert analyze_run(rd, MODEL)[0]["Br"] > 1.0
    assert 0.0 <= analyze_run(rd)[0]["Br"] <= 1.0
