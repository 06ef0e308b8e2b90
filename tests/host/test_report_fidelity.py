"""A size-law parameter used away from the fidelity it was fitted at is said so in the study's report
(workflows/present/report.py fitted_elsewhere_lines, workflows/scene/fidelity.py departures)."""
from types import SimpleNamespace

from breakage_plugin import DEFAULT_T10_RULE
from workflows.present import report
from workflows.scene.fidelity import DEFAULT_FIDELITY


def _material(fidelity, t10_rule=DEFAULT_T10_RULE):
    return SimpleNamespace(provenance={"size_law_d0_m": {"date": "2026-12-17", "fidelity": fidelity,
                                                         "t10_rule": t10_rule}})


def test_a_parameter_fitted_elsewhere_is_reported(monkeypatch):
    monkeypatch.setattr(report, "load_material", lambda lith: _material(
        {"bed_extent_D": 2.0, "bed_depth_D": 0.5, "min_fragment_D": 0.25, "bed_grain": "D_max/5"}))
    (line,) = report.fitted_elsewhere_lines(["limestone", "limestone"])
    assert "limestone: d0 was fitted at another fidelity" in line and "bed_depth_D 0.5 (now 1.0)" in line


def test_one_fitted_at_the_one_fidelity_is_not(monkeypatch):
    monkeypatch.setattr(report, "load_material", lambda lith: _material(DEFAULT_FIDELITY.as_dict()))
    assert report.fitted_elsewhere_lines(["limestone"]) == []


def test_a_fit_under_another_t10_rule_is_reported(monkeypatch):
    """The same fidelity under another t10 rule (the shipped d0 of 17 Dec: beyond_strength) is flagged too."""
    monkeypatch.setattr(report, "load_material", lambda lith: _material(DEFAULT_FIDELITY.as_dict(), "beyond_strength"))
    (line,) = report.fitted_elsewhere_lines(["limestone"])
    assert f"t10_rule beyond_strength (now {DEFAULT_T10_RULE})" in line
    monkeypatch.setattr(report, "load_material", lambda lith: _material(DEFAULT_FIDELITY.as_dict(), None))
    assert "t10_rule not recorded" in report.fitted_elsewhere_lines(["limestone"])[0]


def test_a_setting_added_since_the_fit_is_a_departure(monkeypatch):
    """A fit recorded before the coarser base existed was made on a rigid floor: not silently equal."""
    before = {k: v for k, v in DEFAULT_FIDELITY.as_dict().items() if not k.startswith("bed_base")}
    monkeypatch.setattr(report, "load_material", lambda lith: _material(before))
    (line,) = report.fitted_elsewhere_lines(["limestone"])
    assert "bed_base_depth_D not recorded (now 2.0)" in line


def test_no_recorded_fidelity_is_not_taken_for_the_one(monkeypatch):
    monkeypatch.setattr(report, "load_material", lambda lith: _material(None))
    assert "fidelity not recorded" in report.fitted_elsewhere_lines(["limestone"])[0]


def test_the_shipped_d0_were_fitted_at_the_one_fidelity():
    """data/materials.toml's d0 were fitted on record runs at the one fidelity (their provenance, written by
    calibrate-field from the runs' specs): no report flags them; a provenance of the former field bed would."""
    assert report.fitted_elsewhere_lines(["limestone", "ls_sandstone", "hs_sandstone"]) == []
