"""A block that breaks before the monitor's first check sees its contacts still gets a first contact
point (yade_scripts/rockfall.py ``RockfallMonitor._first_breakage``), so fragments.csv has the pieces'
travel.

The tiny rockfall of tests/yade/test_break_at_strength.py (limestone D 0.3 m, h 20 m, seed 1) touches
the bed at step ~400 and breaks at step 812. With the monitor checking every 1,000 steps its first
check finds the block already replaced: the point and time of its first breakage (ledger.csv's first
row) are then the first contact. Without that (the code before), ``first_contact_xyz_m`` is null and
every ``travel_m`` of fragments.csv is empty (the quick study's limestone D 1 m, h 60 m, seed 3).
"""
import json
import math
import shutil

import pandas as pd
import pytest

from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

pytestmark = pytest.mark.yade
if shutil.which("yade") is None:  # pragma: no cover
    pytest.fail("yade is not installed: run bash .ci/setup", pytrace=False)

SCENE = dict(breakage_enabled=True, min_fragment_size_m=0.1, bed_size_ratio=4.0, bed_extent_factor=2.0,
             bed_depth_factor=0.5, bed_base_depth_factor=0.0, vtk_frames=4)
CHECK_EVERY_STEPS = 1000


def test_a_block_broken_between_two_checks_has_its_first_breakage_as_first_contact(tmp_path):
    res = run_scene(RockfallSpec("limestone", 0.3, 20.0, 1, record_period_steps=CHECK_EVERY_STEPS, **SCENE),
                    tmp_path / "run", timeout_s=900)
    assert res.status == "completed", res.message
    led = pd.read_csv(res.run_dir / "ledger.csv")
    assert len(led) and led["step"].iloc[0] < CHECK_EVERY_STEPS      # it did break before the first check
    summary = json.loads((res.run_dir / "completed.json").read_text())["summary"]
    xyz = summary["first_contact_xyz_m"]
    assert xyz is not None, summary
    first = led.iloc[0]
    assert xyz == pytest.approx([first["contact_x_m"], first["contact_y_m"], first["contact_z_m"]], rel=1e-6)
    assert summary["first_contact_time_s"] == pytest.approx(first["time_s"], rel=1e-6)
    frag = pd.read_csv(res.run_dir / "fragments.csv")
    kept = frag[frag["state"].isin(["rest", "moving", "run_out"])]
    assert len(kept) and kept["travel_m"].notna().all()
    assert all(t > 0 and math.isfinite(t) for t in kept["travel_m"])
