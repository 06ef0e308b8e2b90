"""Every job resolves to the one fidelity (workflows/studies/job_fidelity.py, workflows/scene/fidelity.py),
read from the jobs' own specs: a preset or field default that coarsens a numerical setting fails here."""
import pandas as pd
import pytest

from workflows.scene.fidelity import DEFAULT_FIDELITY
from workflows.studies import job_fidelity as jf
from workflows.studies import validation as vd
from workflows.studies.job_fidelity import NUMERICAL, agree, job_fidelities


def test_numerical_settings_are_the_fidelity_fields():
    assert list(NUMERICAL) == list(DEFAULT_FIDELITY.as_dict())


def test_every_job_resolves_to_the_one_fidelity():
    df = job_fidelities().set_index("job")
    assert {"rockfrag run", "study (quick)", "study --preset paper"} <= set(df.index)
    field = [j for j in df.index if j.startswith("validate / calibrate-field")]
    assert len(field) == 3
    # read from data/sweeps/*.toml, the scene's defaults and the field events' points, not restated here
    assert df.loc["study (quick)", "n_runs"] == 48 and df.loc["study --preset paper", "n_runs"] == 288
    assert agree(df.reset_index()), df.to_string()
    # the ground is each job's own (the grid's D/10, the quick study's D/4, an event's D_max/5)
    assert df.loc["study --preset paper", "bed_grain_over_D"] == 0.1
    assert df.loc["study (quick)", "bed_grain_over_D"] == 0.25


def test_a_coarser_preset_or_field_bed_is_caught(tmp_path, monkeypatch):
    """The check that holds main's jobs fails on the settings they had before (a 4 D x 0.5 D quick bed with
    0.2 D fragments, the paper preset at safety 0.6, the field's 2 D_max x 0.5 D_max bed)."""
    quick = tmp_path / "quick.toml"
    quick.write_text("""[sweep]
name = "q"
scene = "rockfall"
lithologies = ["limestone"]
[grid]
block_size_m = [0.5]
height_m = [6.0]
[fidelity]
bed_size_ratio = 4.0
bed_extent_factor = 4.0
bed_depth_factor = 0.5
min_fragment_size_m = 0.1
""")
    df = pd.DataFrame(jf._sweep_rows("q", quick))
    assert not agree(df)
    assert (df.bed_extent_D.iloc[0], df.bed_depth_D.iloc[0], df.min_fragment_D.iloc[0]) == (4.0, 0.5, 0.2)
    run = pd.DataFrame([jf.fidelity_row("r", jf.rockfall.RockfallSpec(lithology="limestone", block_size_m=1.0, height_m=10.0,
                                                               timestep_safety=0.6))])
    assert not agree(run)
    monkeypatch.setitem(vd.VALIDATION_FIDELITY, "bed_depth_factor", 0.5)
    assert not agree(pd.DataFrame(jf._field_rows("v")))


def test_a_base_coarser_than_the_filter_rule_is_caught(tmp_path):
    """The quick study's D/4 ground on the former default's base of D/2 grains (5 x the smallest fragment,
    where pieces sank: docs/convergence.md) departs from the one fidelity; on the D/10 ground the same
    factor is the rule's."""
    quick = tmp_path / "quick.toml"
    quick.write_text('[sweep]\nname = "q"\nscene = "rockfall"\nlithologies = ["limestone"]\n[grid]\n'
                     'block_size_m = [0.5]\nheight_m = [6.0]\n[fidelity]\nbed_size_ratio = 4.0\n'
                     'bed_base_grain_factor = 2.0\n')
    df = pd.DataFrame(jf._sweep_rows("q", quick))
    assert not agree(df)
    assert (df.bed_base_grain_factor.iloc[0], df.bed_base_grain_max_over_min_fragment.iloc[0]) == (2.0, 5.0)
    grid = pd.DataFrame([jf.fidelity_row("r", jf.rockfall.RockfallSpec(lithology="limestone", block_size_m=1.0,
                                                                       height_m=10.0, bed_base_grain_factor=2.0))])
    assert agree(grid) and grid.bed_base_grain_over_D.iloc[0] == 0.2


@pytest.mark.parametrize("key, value", [("timestep_safety", 0.6), ("bed_depth_D", 2.0), ("bed_far_field", "absorbing")])
def test_agree_compares_the_numerical_settings_only(key, value):
    row = DEFAULT_FIDELITY.as_dict()
    same = pd.DataFrame([{"job": "a", **row, "bed_grain_over_D": 0.1}, {"job": "b", **row, "bed_grain_over_D": 0.2}])
    assert agree(same)                      # the ground may differ
    other = same.copy()
    other.loc[1, key] = value
    assert not agree(other)
