"""Br with the model's ultimate distribution (default) and with the fractal one."""
import pytest

from analysis_fixtures import write_run
from workflows.analysis.analyze import AnalysisOptions, analyze_run


@pytest.mark.parametrize("lith", ["limestone", "ls_sandstone", "hs_sandstone"])
def test_one_breakage_at_a_is_br_one_with_the_model_fu_and_above_one_with_the_fractal(tmp_path, lith):
    rd = write_run(tmp_path / lith, lith, 1.0, 50.0, 1, 1.0, ultimate="model")   # Fc = progeny at t10 = A
    row, dist = analyze_run(rd)
    assert row["ultimate"] == "model" and dist.ultimate == "model"
    assert row["Br"] == pytest.approx(1.0, abs=0.03)
    frac, _ = analyze_run(rd, AnalysisOptions(ultimate="fractal"))
    assert frac["Br"] > 1.05                      # the progeny at A is finer than a fractal Fu near the top
    half = write_run(tmp_path / f"{lith}_half", lith, 1.0, 50.0, 1, 0.5, ultimate="model")
    assert 0.4 < analyze_run(half)[0]["Br"] < 0.6
    with pytest.raises(ValueError, match="ultimate"):
        AnalysisOptions(ultimate="weibull")
