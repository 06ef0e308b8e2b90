"""The rest rule "window" (yade_scripts/run_end.py RestRule, an option beside the default "contact") in
real YADE, on the tiny breaking rockfall of test_break_at_strength.py: the run ends by physics, every
body the rule judged at rest is "rest" in fragments.csv (though a rattling piece may touch nothing at
that instant) and is slower than the rest speed, and the window is the free-flight bound 2 v_rest / g.
The rule's own logic (a body at the apex of a flight is never at rest; one rattling on a pile is, where
"contact" loses it) is in its doctest."""
import json
import shutil

import pandas as pd
import pytest

from workflows.run.rundir import read_run_json
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

pytestmark = pytest.mark.yade
if shutil.which("yade") is None:  # pragma: no cover
    pytest.fail("yade is not installed: run bash .ci/setup", pytrace=False)

SCENE = dict(breakage_enabled=True, min_fragment_size_m=0.1, bed_size_ratio=4.0, bed_extent_factor=2.0,
             bed_depth_factor=0.5, bed_base_depth_factor=0.0, vtk_frames=0)


def test_the_window_rule_ends_the_run_by_physics_with_every_piece_slow(tmp_path):
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, end_rest_rule="window", **SCENE)
    res = run_scene(spec, tmp_path / "run", timeout_s=900)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    end = json.loads((res.run_dir / "params.json").read_text())["end"]
    assert end["rest_rule"] == "window"
    assert end["rest_window_s"] == pytest.approx(2.0 * end["rest_speed_m_per_s"] / 9.81, rel=1e-3)
    s = read_run_json(res.run_dir)["summary"]
    assert s["end_reason"] == "rest" and not s.get("cut"), s
    assert s["end_time_s"] > end["rest_window_s"]                  # nothing is at rest before its window
    assert s["end_counts"]["moving"] == 0
    frag = pd.read_csv(res.run_dir / "fragments.csv")
    assert len(frag) >= 2 and set(frag["state"]) <= {"rest", "run_out"}
    inside = frag[frag["state"] == "rest"]
    assert (inside["speed_m_per_s"] < end["rest_speed_m_per_s"]).all()
    # the default rule's run of the same scene has no rest_rule in its params (the names of the runs made before stay)
    assert "rest_rule" not in RockfallSpec("limestone", 0.3, 20.0, 1, **SCENE).own_params()["end"]
