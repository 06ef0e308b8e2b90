"""The run-end criterion "impact_over" (an option; the default is "rest", test_break_at_strength.py) in real YADE: it stops a small rockfall once no rock
body can break any more, long before its time limit, and says why in run.json, also while
the block's one impact event is still open; the time step can follow the fastest body
("current") and grows once the impact has slowed the scene."""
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

TINY = dict(bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, max_time_s=0.05, breakage_enabled=True,
            fragment_representation="clump", event_rule="impact", end_criterion="impact_over")


def test_impact_over_stops_early_and_records_why(tmp_path):
    spec = RockfallSpec("limestone", 0.2, 2.0, 1, timestep_overlap_speed="current", **{**TINY, "max_time_s": 0.1})   # its one impact event lasts about 28 ms
    res = run_scene(spec, tmp_path / "run", timeout_s=300, bed_cache_dir=tmp_path / "beds")
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    info = read_run_json(res.run_dir)
    s = info["summary"]
    assert s["end_criterion"] == "impact_over" and s["end_reason"] == "impact_over", s
    assert s["end_time_s"] < 0.5 * spec.max_time_s                 # the impact was over well before the limit
    assert s["end_counts"]["active"] == 0 and sum(s["end_counts"].values()) >= 1
    assert info["loop"]["loop_steps"] == info["steps"] and info["cpu_s"] > 0
    params = json.loads((res.run_dir / "params.json").read_text())
    assert params["end"]["criterion"] == "impact_over" and params["fidelity"]["overlap_speed"] == "current"
    # with the overlap bound at the current speed the step ends no smaller than it started
    assert info["dt_s"] >= info["timestep"]["dt_s"] * (1 - 1e-12)


def test_an_open_impact_ends_the_run_from_its_own_ratio(tmp_path):
    """Under one event per impact a block ploughing into the bed keeps its event open; the run
    ends once the impact's own ratio (loading work over the energy lost since it began) shows it
    cannot break, long before the time limit; the open event is closed at the end (truncated)."""
    spec = RockfallSpec("limestone", 0.2, 1.0, 1, **{**TINY, "max_time_s": 0.3})
    res = run_scene(spec, tmp_path / "run", timeout_s=300, bed_cache_dir=tmp_path / "beds")
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    s = read_run_json(res.run_dir)["summary"]
    assert s["end_reason"] == "impact_over" and s["end_counts"]["cannot_break"] == 1, s
    assert s["end_time_s"] < 0.3 * spec.max_time_s      # measured: 0.06 s
    rules = pd.read_csv(res.run_dir / "event_rules.csv")
    primary = rules[rules["primary"] == 1]
    # measured: the block rebounds once (two impacts, 7.7 and 1.9 J of loading work); the last one is open
    assert 1 <= len(primary) <= 3 and (primary["rule"] == "impact").all() and primary["truncated"].iloc[-1] == 1
    assert (primary["truncated"].iloc[:-1] == 0).all()
    ev = pd.read_csv(res.run_dir / "events.csv")
    assert len(ev) == len(primary) and (ev["broke"] == 0).all()
    assert (ev["specific_energy_j_per_kg"] < ev["e_min_j_per_kg"]).all()
