"""The record of a run's tables: the scene's (yade_scripts/output_record.py, inside YADE) and the
host's (workflows/run/rundir.py) follow the same rules, and the host's check names the file and
the line of every kind of damage.

(Damage to the outputs of a real run, through the commands, is in tests/yade/test_error_corpus.py.)
"""
import json
import math

import pytest

from workflows.run import rundir
from yade_scripts import output_record

FRAG = "id,volume_m3,mass_kg,d_eq_m\n" + "".join(f"{i},0.001,{2.5 + i / 10!r},0.12\n" for i in range(1, 7))
FINES = "event,time_s,parent_id,class_upper_m,mass_kg\n0,0.001,1,0.02,0.25\n0,0.001,1,0.01,0.125\n"


def _run(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    (d / "fragments.csv").write_text(FRAG)
    (d / "fines.csv").write_text(FINES)
    (d / "energy.csv").write_text("step,time_s\n0,0.0\n10,1e-5\n")
    (d / "breakage.json").write_text(json.dumps({"initial_rock_mass_kg": 2.5 * 6 + 2.1 + 0.375}))
    params = {"block_size_m": 0.2, "material": {"density_kg_per_m3": 2710.0}}
    outputs = output_record.outputs_record(str(d))
    marker = {"status": "completed", "outputs": outputs,
              "mass_balance": output_record.mass_balance(outputs, params, str(d))}
    (d / "completed.json").write_text(json.dumps(marker))
    return d, marker


def test_both_sides_make_the_same_record(tmp_path):
    d, marker = _run(tmp_path)
    assert rundir.outputs_record(d) == marker["outputs"]
    assert marker["outputs"]["fragments.csv"]["rows"] == 6 and marker["outputs"]["fines.csv"]["rows"] == 2
    assert marker["outputs"]["fines.csv"]["mass_kg"] == 0.375
    assert marker["mass_balance"]["rel"] == pytest.approx(0.0, abs=1e-15)
    assert marker["mass_balance"]["initial_source"].startswith("breakage.json")
    assert rundir.check_recorded_outputs(d) is None


def test_initial_mass_without_breakage_is_the_rock_body(tmp_path):
    params = {"particle_size_m": 0.02, "material": {"density_kg_per_m3": 2710.0}}
    m0, source = output_record.initial_rock_mass_kg(params, str(tmp_path))
    assert m0 == pytest.approx(2710.0 * math.pi / 6 * 0.02 ** 3, rel=1e-15) and source.startswith("params.json")


@pytest.mark.parametrize("damage, words", [
    (lambda d: (d / "fragments.csv").write_text(FRAG.split("\n", 4)[0] + "\n" + "\n".join(FRAG.split("\n")[1:4]) + "\n"),
     "fragments.csv: 3 data rows (the file ends after line 4); completed.json records 6"),
    (lambda d: (d / "fragments.csv").write_text(FRAG.split("\n")[0] + "\n"),
     "fragments.csv: header only; completed.json records 6 data rows"),
    (lambda d: (d / "fragments.csv").write_text(""), "fragments.csv: empty"),
    (lambda d: (d / "fragments.csv").write_text(FRAG[:-9]), "fragments.csv: line 7 is cut short (no end of line)"),
    (lambda d: (d / "fragments.csv").write_text(FRAG.replace("0.12", "0.13", 1)), "fragments.csv: contents differ"),
    (lambda d: (d / "fines.csv").unlink(), "fines.csv: missing (completed.json records it)"),
    (lambda d: (d / "completed.json").write_text('{"status": "completed"}'), "completed.json: records no checksum"),
    (lambda d: (d / "completed.json").write_text("{torn"), "completed.json: missing, not valid JSON"),
    (lambda d: (d / "completed.json").write_text("[1, 2]"), "completed.json: missing, not valid JSON or not a JSON object"),
])
def test_damage_is_named_with_its_file_and_line(tmp_path, damage, words):
    d, _ = _run(tmp_path)
    damage(d)
    assert words in rundir.check_recorded_outputs(d)


def test_a_mass_balance_off_by_more_than_1e9_is_refused(tmp_path):
    """A record made again after the tables changed (a regenerated marker) is still held to the
    rock mass the run started with."""
    d, marker = _run(tmp_path)
    m0 = json.loads((d / "breakage.json").read_text())["initial_rock_mass_kg"]
    for rel, ok in ((5e-10, True), (2e-9, False)):
        (d / "breakage.json").write_text(json.dumps({"initial_rock_mass_kg": m0 * (1 + rel)}))
        outputs = output_record.outputs_record(str(d))
        marker.update(outputs=outputs, mass_balance=output_record.mass_balance(outputs, {}, str(d)))
        (d / "completed.json").write_text(json.dumps(marker))
        bad = rundir.check_recorded_outputs(d)
        assert (bad is None) == ok, bad
    assert "fragments.csv + fines.csv: mass balance off by" in bad and "tolerance 1e-09" in bad


def test_a_marker_without_a_mass_balance_is_held_to_the_inputs(tmp_path):
    """The host finds the initial mass in the run's own inputs (breakage.json, or params.json's
    size and density): a marker whose mass balance was dropped, or changed, does not bless lost mass."""
    d, marker = _run(tmp_path)
    m0 = marker["mass_balance"]["initial_rock_mass_kg"]
    marker["mass_balance"]["initial_rock_mass_kg"] = m0 * (1 + 2e-9)
    (d / "completed.json").write_text(json.dumps(marker))
    assert "completed.json: its mass balance starts from" in rundir.check_recorded_outputs(d)
    frag = FRAG.replace(f"{2.5 + 1 / 10!r}", f"{(2.5 + 1 / 10) * 0.5!r}", 1)   # half of one body's mass lost
    (d / "fragments.csv").write_text(frag)
    marker.update(outputs=output_record.outputs_record(str(d)), mass_balance=None)
    (d / "completed.json").write_text(json.dumps(marker))
    assert "mass balance off by -0.0744" in rundir.check_recorded_outputs(d)


def test_an_edited_input_is_named_with_its_field(tmp_path):
    """params.json, scene.py and bed.npz are recorded as the run read them; an edit after the run
    is refused naming the file and, for params.json, the field."""
    d, marker = _run(tmp_path)
    params = {"block_size_m": 0.2, "height_m": 10.0, "material": {"density_kg_per_m3": 2710.0}}
    (d / "params.json").write_text(json.dumps(params))
    (d / "scene.py").write_text("print('scene')\n")
    output_record.remember_read(str(d / "params.json"), (d / "params.json").read_bytes())
    marker.update(inputs=output_record.inputs_record(str(d)), params=output_record.params_read(str(d)))
    (d / "completed.json").write_text(json.dumps(marker))
    assert rundir.check_recorded_outputs(d) is None
    (d / "params.json").write_text(json.dumps({**params, "height_m": 20.0}))
    assert rundir.check_recorded_outputs(d).startswith("params.json: differs from what the run read: height_m is "
                                                       "20.0, the run read 10.0")
    (d / "params.json").write_text(json.dumps(params))
    (d / "scene.py").write_text("print('another scene')\n")
    assert rundir.check_recorded_outputs(d).startswith("scene.py: differs from what the run read")
    (d / "scene.py").unlink()
    assert rundir.check_recorded_outputs(d).startswith("scene.py: missing")
