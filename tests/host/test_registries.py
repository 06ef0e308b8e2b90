"""One registry per extension point: scene kinds, engines, size laws (no YADE here).

Each registry is asked by every module that needs to know its entries; these tests check the
registries' answers and errors, that a kind's name is written only in its own module (and the
registry's), and that the engine field leaves the names of the runs made before it alone.
"""
from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from breakage_plugin import load_material
from breakage_plugin.size_law import LAWS, MATERIAL_FIELDS, PARAMETERS, SizeLaw
from workflows.cli import main as cli_main
from workflows.run import engines
from workflows.run.runner import _same_spec, run_scene
from workflows.scene import kind as kinds
from workflows.scene.identity import _canonical, params_hash, spec_identity
from workflows.scene.kinds.rockfall import RockfallSpec
from workflows.scene.spec_base import SceneSpec
from workflows.sweep.sweepfile import SweepFileError, parse_sweep

REPO = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------- scene kinds
def test_the_built_in_kinds_and_a_bad_name():
    assert kinds.names() == ("drop-weight", "rockfall")
    assert kinds.get("rockfall").spec_class is RockfallSpec
    with pytest.raises(ValueError, match="scene must be one of drop-weight, rockfall, got 'avalanche'"):
        kinds.get("avalanche")
    with pytest.raises(ValueError, match="got \\['rockfall'\\]"):
        kinds.get(["rockfall"])


def test_a_kind_is_registered_once_and_says_its_spec():
    rf = kinds.get("rockfall")
    with pytest.raises(ValueError, match="registered twice"):
        kinds.register(dataclasses.replace(rf, help="another"))
    with pytest.raises(ValueError, match="spec class says kind = 'rockfall'"):
        dataclasses.replace(rf, name="rockfall2")
    with pytest.raises(ValueError, match="without a run-name letter"):
        dataclasses.replace(rf, axis_letters={"block_size_m": "D"})


def _string_constants(path: Path) -> set:
    return {n.value for n in ast.walk(ast.parse(path.read_text(), str(path)))
            if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def kind_names_outside_their_modules(root: Path) -> list:
    """(file, name) for every string constant equal to a kind's name in workflows/ outside the
    kind's own module and the registry (scene/kind.py)."""
    own = {"scene/kind.py"} | {f"scene/kinds/{p.name}" for p in (root / "scene" / "kinds").glob("*.py")}
    out = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel in own:
            continue
        out += [(rel, s) for s in sorted(_string_constants(path) & set(kinds.names()))]
    return out


def test_a_kind_is_named_only_in_its_own_module_and_the_registry(tmp_path):
    assert kind_names_outside_their_modules(REPO / "workflows") == []
    # the check finds a planted comparison of kind names
    (tmp_path / "scene" / "kinds").mkdir(parents=True)
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "planted.py").write_text('def f(spec):\n    return spec.kind == "rockfall"\n')
    assert kind_names_outside_their_modules(tmp_path) == [("run/planted.py", "rockfall")]


# --------------------------------------------------------------------------- engines
def test_the_engine_registry_and_a_bad_engine(tmp_path):
    assert engines.names() == ("yade", "liggghts") and engines.get("yade") is engines.YADE
    assert engines.YADE.command("scene.py", 1) == ["yade", "-j1", "-x", "-n", "scene.py"]
    with pytest.raises(ValueError, match="engine must be one of 'yade', 'liggghts', got 'lammps'"):
        engines.get("lammps")
    spec = RockfallSpec("limestone", 1.0, 10.0, engine="nope")
    with pytest.raises(ValueError, match="got 'nope'"):
        run_scene(spec, tmp_path / "run")
    assert not (tmp_path / "run").exists()       # refused before anything was written


def test_engine_is_checked_in_sweep_files_and_on_the_command_line(tmp_path, capsys):
    text = (REPO / "data" / "sweeps" / "quick.toml").read_text()
    with pytest.raises(SweepFileError, match="fidelity.engine.*engine must be one of 'yade', 'liggghts', got 'nope'"):
        parse_sweep(text.replace("[fidelity]", '[fidelity]\nengine = "nope"'), path="q.toml")
    with pytest.raises(SweepFileError, match="but --engine asks for 'yade'"):
        parse_sweep(text.replace("[fidelity]", '[fidelity]\nengine = "other"'), path="q.toml", engine="yade")
    assert cli_main(["sweep", str(REPO / "data" / "sweeps" / "quick.toml"), "--engine", "nope", "--list"]) == 2
    assert "--engine: engine must be one of 'yade', 'liggghts', got 'nope'" in capsys.readouterr().err
    assert cli_main(["run", "rockfall", "--lithology", "limestone", "--block-size", "1", "--height", "10",
                     "--engine", "yade", "--set", "engine=yade", "--out", str(tmp_path / "r")]) == 2
    assert "--set engine conflicts with --engine yade" in capsys.readouterr().err


def test_the_default_engine_leaves_the_run_identity_as_it_was():
    # a run as made before the later fields existed (on a rigid floor: no coarser base)
    spec = RockfallSpec("limestone", 0.5, 16.5, seed=1, bed_base_depth_factor=0.0)
    assert params_hash(spec_identity(RockfallSpec("limestone", 0.5, 16.5, seed=1))) != params_hash(spec_identity(spec))
    later = ("engine", "bed_tiles", "bed_base_depth_factor", "bed_base_grain_factor", "fragment_release", "end_rest_rule",
             "breakage_draws")
    without = {k: v for k, v in dataclasses.asdict(spec).items() if k not in later}
    assert spec_identity(spec) == {"scene": "rockfall", "params": _canonical(without)}
    other = spec.replace(engine="liggghts")
    assert params_hash(spec_identity(other)) != params_hash(spec_identity(spec))
    assert params_hash(spec_identity(spec.replace(end_rest_rule="window"))) != params_hash(spec_identity(spec))
    assert params_hash(spec_identity(spec.replace(breakage_draws="lineage"))) != params_hash(spec_identity(spec))
    # a completed run recorded before the field existed is the same run
    old = {k: v for k, v in spec.to_dict().items() if k not in later}
    assert _same_spec(old, spec) and not _same_spec(old, other) and not _same_spec(None, spec)


# --------------------------------------------------------------------------- size laws
def test_each_size_law_parameter_is_a_material_and_a_spec_field():
    mat_fields = {f.name for f in dataclasses.fields(load_material("limestone"))}
    spec_fields = {f.name for f in dataclasses.fields(SceneSpec)}
    for name, p in PARAMETERS.items():
        assert MATERIAL_FIELDS[name] == f"size_law_{name}" in mat_fields and f"size_law_{name}" in spec_fields
    assert set(LAWS) == {"vogel_peukert", "paper", "power", "tavares"}
    with pytest.raises(ValueError, match="phi must lie in \\(0, 3\\]"):
        SizeLaw("tavares", d0_m=0.1, phi=0.0)
    with pytest.raises(ValueError, match="unknown size law parameter\\(s\\) \\['gamma'\\] for 'tavares'"):
        SizeLaw("tavares", d0_m=0.1, phi=1.0, gamma=0.5)


def test_the_field_families_are_the_laws_with_a_fit(tmp_path, capsys):
    from workflows.analysis.field_fit import DEFAULT_FAMILIES, FAMILIES, FIXED_LAWS

    assert set(FAMILIES) == {n for n, law in LAWS.items() if law.fit} == {"tavares", "power"}
    assert DEFAULT_FAMILIES == ("tavares", "power") and FIXED_LAWS == ("paper", "vogel_peukert")
    assert cli_main(["calibrate-field", "--family", "paper", "--out", str(tmp_path / "cf"), "--no-run"]) == 2
    assert "--family must be one of power, tavares, got 'paper'" in capsys.readouterr().err


# --------------------------------------------------------------------------- study commands
def test_event_energy_is_a_command(tmp_path, capsys):
    assert cli_main(["event-energy", str(tmp_path / "nowhere")]) == 2
    assert "is not a directory" in capsys.readouterr().err
    assert cli_main(["event-energy", str(tmp_path)]) == 0      # no runs: an empty table
