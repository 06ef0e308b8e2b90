"""A new scene kind is one module: the test's own kind, registered, runs through the commands.

``fixtures/sphere_drop_kind.py`` declares a tiny kind (a rock sphere dropped on a wall, a few
hundred steps) in one module; once it is registered, ``rockfrag run sphere-drop`` and
``rockfrag sweep`` (a sweep file with ``scene = "sphere-drop"``) run it in real YADE and the
run directories are complete by the same rules as the built-in kinds' (``run.rundir``).
"""
from __future__ import annotations

import csv
import importlib.util
import json
import sys
from pathlib import Path

import pytest

from workflows.cli import main as cli_main
from workflows.run.rundir import check_outputs, read_run_json

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "sphere_drop_kind.py"


@pytest.fixture
def sphere_drop():
    spec = importlib.util.spec_from_file_location("sphere_drop_kind", FIXTURE)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod     # its dataclass looks its module up while it is made
    spec.loader.exec_module(mod)
    mod.register()
    yield mod
    mod.unregister()
    del sys.modules[spec.name]


def _bounced(run_dir: Path) -> float:
    """The sphere's vertical velocity at the end over its impact velocity (fragments.csv, params.json)."""
    with open(run_dir / "fragments.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1
    v0 = json.loads((run_dir / "params.json").read_text())["impact_velocity_m_per_s"]
    return float(rows[0]["vz_m_per_s"]) / v0


def test_rockfrag_run_runs_the_registered_kind(sphere_drop, tmp_path):
    out = tmp_path / "run"
    rc = cli_main(["run", "sphere-drop", "--lithology", "limestone", "--diameter", "0.02", "--velocity", "2",
                   "--seed", "1", "--out", str(out), "--quiet"])
    assert rc == 0
    assert check_outputs(out) is None
    info = read_run_json(out)
    assert info["status"] == "completed" and info["scene"] == "sphere-drop" and info["spec"]["engine"] == "yade"
    done = json.loads((out / "completed.json").read_text())
    assert done["summary"]["end_reason"] == "max_time" and 100 <= done["steps"] <= 2000
    assert abs(done["mass_balance"]["rel"]) < 1e-12      # the mass of rock_size_m, any kind
    # it hit the wall and came back up, slower (the rock contact's dashpot: restitution < 1)
    assert 0.0 < _bounced(out) < 1.0
    assert (out / "figures" / "final.png").is_file()        # the kind's title and framing


def test_rockfrag_sweep_runs_the_registered_kind(sphere_drop, tmp_path):
    sweep_file = tmp_path / "drops.toml"
    sweep_file.write_text('[sweep]\nname = "drops"\nscene = "sphere-drop"\nlithologies = ["limestone"]\n'
                          'timeout_s = 300\n\n[grid]\ndiameter_m = [0.02]\nvelocity_m_per_s = [1.0, 2.0]\n\n'
                          '[replicates]\nseeds = [1]\n')
    out = tmp_path / "sweep"
    args = ["sweep", str(sweep_file), "--out", str(out), "--workers", "1", "--no-progress", "--no-figures"]
    assert cli_main(args) == 0
    with open(out / "points.csv", newline="") as fh:
        points = list(csv.DictReader(fh))
    assert [p["status"] for p in points] == ["completed", "completed"]
    assert {"diameter_m", "velocity_m_per_s"} <= set(points[0])       # the kind's own axes
    for p in points:
        assert p["name"].startswith("spheredrop_limestone_d0.02_v"), p["name"]
        assert check_outputs(out / p["run_dir"]) is None
        assert 0.0 < _bounced(out / p["run_dir"]) < 1.0
    assert cli_main(args) == 0        # resumed: both complete, nothing runs again
    assert json.loads((out / "sweep.json").read_text())["counts"] == {"completed": 2}
