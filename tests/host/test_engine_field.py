"""The engine field: validated before anything runs, out of a YADE run's identity, on every command
that runs scenes (no engine is started here)."""
from __future__ import annotations

import pytest

from workflows.cli.main import main as rockfrag
from workflows.run import liggghts_engine
from workflows.scene.specs import RockfallSpec, scene_from_dict
from workflows.sweep.sweepfile import parse_sweep

SWEEP = ('[sweep]\nscene = "rockfall"\nlithologies = ["limestone"]\n[grid]\nblock_size_m = [0.5]\n'
         'height_m = [4.0]\n[replicates]\nseeds = [1]\n')


def test_the_default_engine_leaves_a_runs_identity_as_it_was():
    yade = RockfallSpec("limestone", 0.5, 4.0, 1)
    assert "engine" not in yade.to_dict() and "bed_tiles" not in yade.to_dict()
    assert scene_from_dict(yade.to_dict()) == yade
    lig = yade.replace(engine="liggghts")
    assert lig.to_dict()["engine"] == "liggghts" and scene_from_dict(lig.to_dict()) == lig
    a = parse_sweep(SWEEP).points()[0]
    b = parse_sweep(SWEEP + '[fidelity]\nengine = "yade"\n').points()[0]
    c = parse_sweep(SWEEP + '[fidelity]\nengine = "liggghts"\n').points()[0]
    assert a.name == b.name != c.name           # yade named as before; liggghts a run of its own


def test_a_bad_engine_is_refused_in_one_line(tmp_path, capsys):
    with pytest.raises(ValueError, match="engine must be one of 'yade', 'liggghts', got 'lammps'"):
        RockfallSpec("limestone", 0.5, 4.0, 1, engine="lammps").validate()
    out = tmp_path / "run"
    assert rockfrag(["run", "rockfall", "--lithology", "limestone", "--block-size", "0.5", "--height", "4",
                     "--engine", "lammps", "--out", str(out)]) == 2
    assert "--engine must be one of yade, liggghts, got 'lammps'" in capsys.readouterr().err
    assert not (out / "run.json").exists()
    f = tmp_path / "s.toml"
    f.write_text(SWEEP + '[fidelity]\nengine = "yade"\n')
    assert rockfrag(["sweep", str(f), "--engine", "liggghts", "--list"]) == 2
    assert "conflicts with the sweep file's engine" in capsys.readouterr().err


def test_the_liggghts_scene_py_runs_the_kinds_module_and_mpirun_takes_the_threads():
    text = liggghts_engine.scene_script(RockfallSpec("limestone", 0.5, 4.0, 1).to_params())
    assert "from liggghts_scripts import rockfall, runtime" in text and "runtime.execute(rockfall.main)" in text
    assert liggghts_engine.command("scene.py", 1) == [liggghts_engine.PYTHON, "scene.py"]
    assert liggghts_engine.command("scene.py", 2)[:4] == ["mpirun", "--oversubscribe", "-np", "2"]
    with pytest.raises(ValueError, match="no monitor hooks"):
        liggghts_engine.check_spec(RockfallSpec("limestone", 0.5, 4.0, 1), monitors=[{"module": "m"}])
