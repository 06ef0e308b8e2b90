"""rockfrag analyze end to end on synthetic run directories: tables, fits, figures, report."""
import json
import re

import pandas as pd
import pytest

from analysis_fixtures import SAT, seal_run, write_run, write_study
from workflows.analysis.analyze import BREAKAGE_COLUMNS
from workflows.present.analysis_outputs import analyze
from workflows.cli import main

FIGS = ["br_vs_l", "eta_collapse", "sensitivity_br_bp", "weibull", "br_histograms", "size_distributions"]


def _svg_text(path):
    return re.sub(r"\s+", " ", path.read_text())


def test_analyze_cli_writes_everything(tmp_path, capsys):
    runs = tmp_path / "runs"
    write_study(runs, lithologies=("limestone", "ls_sandstone"), sizes=(0.5, 2.0), heights=(1, 10, 50, 200),
                replicates=2, seed=3)
    write_run(runs / "broken_run", "limestone", 1.0, 10.0, 9, 0.3, status="failed")
    out = tmp_path / "out"
    rc = main(["analyze", str(runs), "--out", str(out), "--n-boot", "40"])
    assert rc == 0
    cap = capsys.readouterr()
    assert "warning: skipping run" in cap.err and "broken_run" in cap.err and "failed" in cap.err
    assert "master curve" in cap.out and "report:" in cap.out
    df = pd.read_csv(out / "breakage.csv")
    assert list(df.columns) == BREAKAGE_COLUMNS and len(df) == 32
    assert set(df["lithology"]) == {"limestone", "ls_sandstone"}
    assert (df["l"] == df["h_m"] / df["D_m"]).all()
    assert df["mass_balance_rel"].abs().max() < 1e-9
    assert ((df["Br"] > 0) & (df["Br"] < 1)).all() and (df["n_fragments"] >= 1).all()
    fits = json.loads((out / "fits.json").read_text())
    sat = fits["saturation"]["limestone"]
    assert sat["ok"] and sat["params"]["a"]["ci95"][0] < sat["params"]["a"]["value"] < sat["params"]["a"]["ci95"][1]
    assert fits["master_curve"]["paper"]["k1"] == 0.32 and fits["paper"]["master_curve"]["k2"] == -0.15
    assert fits["skipped"][0]["reason"] == "status 'failed'"
    for name in FIGS:
        for ext in ("png", "svg"):
            assert (out / "figures" / f"{name}.{ext}").stat().st_size > 5000
    svg = _svg_text(out / "figures" / "br_vs_l.svg")
    assert "length ratio l = h/D (-)" in svg and "relative breakage Br (-)" in svg and "Limestone" in svg
    assert "equivalent diameter d (m)" in _svg_text(out / "figures" / "size_distributions.svg")
    assert "paper: k1 = 0.32" in _svg_text(out / "figures" / "eta_collapse.svg")
    report = (out / "report.md").read_text()
    assert "figures/br_vs_l.png" in report and "0.32" in report and "k1" in report
    # the saturation constants of the synthetic law come back roughly (Br of a mixture is close to w)
    a_true = SAT["limestone"][0]
    assert abs(sat["params"]["a"]["value"] - a_true) < 0.25 * a_true


def test_small_study_does_not_crash(tmp_path):
    runs = tmp_path / "runs"
    write_run(runs / "a", "limestone", 1.0, 10.0, 1, 0.2)
    write_run(runs / "b", "hs_sandstone", 1.0, 25.0, 1, 0.0)  # unbroken block: Br = 0
    res = analyze([runs], tmp_path / "out", n_boot=10)
    assert len(res.breakage) == 2
    assert res.breakage.loc[res.breakage["lithology"] == "hs_sandstone", "Br"].iloc[0] == 0.0
    f = res.fits
    sat = f["saturation"]["limestone"]
    assert sat["ok"] is False and sat["reason"] == "too few points: 1 (need at least 3)" and "paper" in sat
    assert not f["master_curve"]["ok"] and "too few" in f["master_curve"]["reason"]
    assert not f["weibull_mle"]["hs_sandstone"]["ok"]
    assert "fit not possible: too few points" in _svg_text(tmp_path / "out" / "figures" / "br_vs_l.svg")
    assert "fit not possible" in _svg_text(tmp_path / "out" / "figures" / "eta_collapse.svg")
    assert "fit not possible" in (tmp_path / "out" / "report.md").read_text()
    assert "fit not possible" in res.headline()


def test_bad_paths(tmp_path, capsys):
    with pytest.raises(ValueError, match="does not exist"):
        analyze([tmp_path / "nope"], tmp_path / "out")
    (tmp_path / "empty").mkdir()
    assert main(["analyze", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 2
    assert "no run directory" in capsys.readouterr().err


def test_breakage_csv_does_not_depend_on_location(tmp_path):
    """Two copies of a study give the same breakage.csv (run_dir is relative to the study directory)."""
    import shutil
    a = tmp_path / "a"
    write_study(a / "runs", lithologies=("limestone",), sizes=(1.0,), heights=(2, 20, 200), replicates=1)
    shutil.copytree(a, tmp_path / "b")
    for d in (a, tmp_path / "b"):
        analyze([d / "runs"], d, n_boot=0, figures=False)
    text = (a / "breakage.csv").read_text()
    assert text == (tmp_path / "b" / "breakage.csv").read_text()
    assert ",runs/limestone_D1_h2_r0," in text


def test_ibsd_initial_distribution(tmp_path):
    """params.json initial_volumes_m3 (several blocks): F0 is their distribution; nothing broke -> Br = 0."""
    import math
    run = write_run(tmp_path / "r", "limestone", 1.0, 10.0, 1, 0.0)
    p = json.loads((run / "params.json").read_text())
    vols = [0.5, 0.2, 0.05]
    p["initial_volumes_m3"] = vols
    (run / "params.json").write_text(json.dumps(p))
    d = [(6 * v / math.pi) ** (1 / 3) for v in vols]
    pd.DataFrame(dict(id=[1, 2, 3], volume_m3=vols, mass_kg=[2710 * v for v in vols], d_eq_m=d)).to_csv(
        run / "fragments.csv", index=False)
    seal_run(run, initial_rock_mass_kg=2710 * sum(vols))
    res = analyze([run], tmp_path / "out", n_boot=0, figures=False)
    row = res.breakage.iloc[0]
    assert row["Br"] == 0.0 and row["d0_m"] == pytest.approx(max(d)) and "IBSD" in row["d0_source"]
    assert row["mass_balance_rel"] == pytest.approx(0.0, abs=1e-12)
