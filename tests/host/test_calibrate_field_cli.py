"""rockfrag calibrate-field refuses bad input before anything runs."""
from workflows.cli import main as cli_main


def test_calibrate_field_cli_refuses_bad_input(tmp_path, capsys):
    out = str(tmp_path / "cf")
    assert cli_main(["calibrate-field", "--event", "nowhere", "--out", out]) == 2
    assert "--event must be one of vallirana, omells, lluca, got 'nowhere'" in capsys.readouterr().err
    assert cli_main(["calibrate-field", "--replicates", "0", "--out", out]) == 2
    assert "--replicates must be in" in capsys.readouterr().err
    assert cli_main(["calibrate-field", "--bed-size-ratio", "1", "--out", out]) == 2
    assert "--bed-size-ratio must be in" in capsys.readouterr().err
    assert cli_main(["calibrate-field", "--ibsd", "x.csv", "--out", out]) == 2
    assert "exactly one --event" in capsys.readouterr().err
