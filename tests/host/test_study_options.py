"""``rockfrag study --max-points N --set NAME=VALUE``: the preset cut and changed, bad values refused
in one line before anything runs (the small form of README's main job, tests/yade/test_readme_commands.py)."""
import argparse

import pytest

from workflows.cli import main as cli_main
from workflows.cli.study import _trimmed_preset
from workflows.studies.study import load_preset


def _args(max_points=None, sets=()):
    return argparse.Namespace(preset="quick", max_points=max_points, overrides=list(sets), engine=None)


def test_no_option_leaves_the_preset_to_the_study():
    assert _trimmed_preset(_args()) is None


def test_first_points_with_a_field_set_after_the_presets_overrides():
    full = load_preset("quick").points()
    sweep = _trimmed_preset(_args(3, ["max_time_s=0.01", "min_fragment_size_m=0.3"]))
    pts = sweep.points()
    assert [(p.lithology, p.axes, p.seed) for p in pts] == [(p.lithology, p.axes, p.seed) for p in full[:3]]
    # the preset's own override sets min_fragment_size_m per block size: --set comes after it
    assert all(p.fidelity["min_fragment_size_m"] == 0.3 and p.fidelity["max_time_s"] == 0.01 for p in pts)
    assert all(p.name != q.name for p, q in zip(pts, full))          # another spec, another run name
    assert "first 3 points; --set max_time_s=0.01" in sweep.description
    assert [p.name for p in _trimmed_preset(_args(2)).points()] == [p.name for p in full[:2]]


@pytest.mark.parametrize("argv, message", [
    (["--max-points", "0"], "--max-points must be at least 1, got 0"),
    (["--set", "bogus=1"], "--set bogus: not a field of the rockfall scene"),
    (["--set", "height_m=3"], "--set height_m: an axis of the preset's grid"),
    (["--set", "max_time_s=-1"], "--set: max_time_s must be > 0"),
    (["--set", "max_time_s=1", "--set", "max_time_s=2"], "--set max_time_s is given twice"),
])
def test_bad_values_are_one_line_and_nothing_is_written(tmp_path, capsys, argv, message):
    out = tmp_path / "study"
    assert cli_main(["study", "--out", str(out)] + argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
