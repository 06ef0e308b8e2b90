"""`rockfrag run` argument handling (no YADE: bad input must stop before it starts)."""
import pytest

from workflows.cli import build_parser, main
from workflows.cli.run import spec_from_args
from workflows.scene.specs import DropWeightSpec, RockfallSpec


def parse(argv):
    return build_parser().parse_args(argv)


def test_sub_command_forms_build_the_specs():
    a = parse(["run", "rockfall", "--lithology", "limestone", "--block-size", "1.0", "--height", "10", "--seed", "1",
               "--out", "D", "--set", "bed_far_field='fixed'", "--set", "timestep_safety=0.2"])
    assert a.out == "D" and not a.force
    assert spec_from_args(a) == RockfallSpec("limestone", 1.0, 10.0, 1, bed_far_field="fixed", timestep_safety=0.2,
                                             breakage_enabled=True)
    b = parse(["run", "drop-weight", "--lithology", "limestone", "--particle-size", "0.02", "--velocity", "2.5",
               "--seed", "1", "--out", "D", "--force"])
    assert b.force and spec_from_args(b) == DropWeightSpec("limestone", 0.02, 2.5, 1, breakage_enabled=True)


def test_breakage_is_on_unless_no_breakage():
    for kind, args in (("rockfall", ["--block-size", "1.0", "--height", "10"]),
                       ("drop-weight", ["--particle-size", "0.02", "--velocity", "2.5"])):
        on = spec_from_args(parse(["run", kind, "--lithology", "limestone", *args, "--out", "D"]))
        off = spec_from_args(parse(["run", kind, "--lithology", "limestone", *args, "--no-breakage", "--out", "D"]))
        assert on.breakage_enabled is True and off.breakage_enabled is False
        assert on.replace(breakage_enabled=False) == off
        # --set breakage_enabled is taken on its own; with --no-breakage it is refused in one line
        base = ["run", kind, "--lithology", "limestone", *args, "--out", "D"]
        assert spec_from_args(parse(base + ["--set", "breakage_enabled=false"])) == off
        with pytest.raises(ValueError, match="--set breakage_enabled conflicts with --no-breakage"):
            spec_from_args(parse(base + ["--no-breakage", "--set", "breakage_enabled=true"]))


def test_scene_file_form(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('scene = "drop-weight"\nlithology = "ls_sandstone"\nparticle_size_m = 0.01\nvelocity_m_per_s = 1.0\n')
    a = parse(["run", "--scene", str(f), "--out", str(tmp_path / "out")])
    assert spec_from_args(a) == DropWeightSpec("ls_sandstone", 0.01, 1.0)


@pytest.mark.parametrize("argv, word", [
    (["run", "rockfall", "--lithology", "limestone", "--block-size", "0", "--height", "10"], "block_size_m"),
    (["run", "rockfall", "--lithology", "limestone", "--block-size", "1", "--height", "-3"], "height_m"),
    (["run", "rockfall", "--lithology", "chalk", "--block-size", "1", "--height", "3"], "lithology"),
    (["run", "drop-weight", "--lithology", "limestone", "--particle-size", "0.02", "--velocity", "nan"], "velocity"),
    (["run", "rockfall", "--lithology", "limestone", "--block-size", "1", "--height", "3", "--set", "bogus=1"], "bogus"),
])
def test_bad_input_exits_2_naming_the_parameter(argv, word, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    assert word in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
