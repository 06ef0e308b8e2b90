"""LIGGGHTS in the engine registry: its entry, its scene.py and command, what it refuses before anything
is written, and bed_tiles out of a run's identity at 1 (no engine is started here)."""
from __future__ import annotations

import pytest

from workflows.run import engines, liggghts_engine
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec
from workflows.sweep.sweepfile import parse_sweep

SWEEP = ('[sweep]\nscene = "rockfall"\nlithologies = ["limestone"]\n[grid]\nblock_size_m = [0.5]\n'
         'height_m = [4.0]\n[replicates]\nseeds = [1]\n')


def test_liggghts_is_an_entry_of_the_engine_registry():
    e = engines.get("liggghts")
    assert e is engines.LIGGGHTS and e.input_name == "scene.py" and e.title == "LIGGGHTS"
    text = e.write_input(RockfallSpec("limestone", 0.5, 4.0, 1).to_params())
    assert "from liggghts_scripts import rockfall, runtime" in text and "runtime.execute(rockfall.main)" in text
    assert e.command("scene.py", 1) == [liggghts_engine.PYTHON, "scene.py"]
    assert e.command("scene.py", 2)[:4] == ["mpirun", "--oversubscribe", "-np", "2"]
    assert e.env(2)["OMP_NUM_THREADS"] == "1" and "PYTHONPATH" not in e.env(1)


def test_what_liggghts_does_not_run_is_refused_before_anything_is_written(tmp_path):
    spec = RockfallSpec("limestone", 0.5, 4.0, 1, engine="liggghts")
    with pytest.raises(ValueError, match="takes no monitor hooks"):
        run_scene(spec, tmp_path / "run", monitors=[{"module": "stability_monitor", "config_file": "m.json"}])
    assert not (tmp_path / "run").exists()


def test_bed_tiles_at_one_and_the_default_engine_leave_run_names_as_they_were():
    a = parse_sweep(SWEEP).points()[0]
    b = parse_sweep(SWEEP + '[fidelity]\nbed_tiles = 1\nengine = "yade"\n').points()[0]
    c = parse_sweep(SWEEP + '[fidelity]\nengine = "liggghts"\n').points()[0]
    d = parse_sweep(SWEEP + '[fidelity]\nbed_tiles = 2\n').points()[0]
    assert a.name == b.name and len({a.name, c.name, d.name}) == 3
    p = RockfallSpec("limestone", 0.5, 4.0, 1, bed_tiles=2).to_params()
    assert p["bed"]["extent_m"] == pytest.approx(2 * p["bed"]["tile_extent_m"]) and p["bed"]["tiles"] == 2
    with pytest.raises(ValueError, match="bed_tiles"):
        RockfallSpec("limestone", 0.5, 4.0, 1, bed_tiles=9).validate()
