"""A one-event field validation on a tiny IBSD, in real YADE, through the sweep driver."""
import json

import numpy as np
import pandas as pd
import pytest

from workflows.cli import main as cli_main


def test_tiny_validation_completes_and_resumes(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ROCKFRAG_BED_CACHE", str(tmp_path / "beds"))   # hermetic: settle the tiny bed here
    ibsd = tmp_path / "ibsd.csv"
    ibsd.write_text("volume_m3\n0.001\n0.0006\n")  # two blocks of d_eq 0.124 and 0.105 m
    out = tmp_path / "val"
    args = ["validate", "--event", "vallirana", "--ibsd", str(ibsd), "--bed-size-ratio", "3",
            "--bed-extent-factor", "2", "--bed-depth-factor", "0.5", "--bed-base-depth-factor", "0",
            "--min-fragment-fraction", "0.3",
            "--seed", "1", "--replicates", "2", "--workers", "2", "--timeout", "600", "--no-progress", "--out", str(out)]
    assert cli_main(args) == 0
    said = capsys.readouterr().out
    text = (out / "validation.csv").read_text()
    assert text.startswith("# IBSD from user files")
    df = pd.read_csv(out / "validation.csv", comment="#")
    assert len(df) == 1
    row = df.iloc[0]
    assert row["event"] == "vallirana" and not row["ibsd_synthetic"]
    assert row["runs"] == 4 and row["runs_failed"] == 0      # 2 blocks x 2 strength replicates
    assert row["members"] == 2 and row["replicates"] == 2 and str(row["ibsd_seeds"]) == "1"
    members = pd.read_csv(out / "validation_members.csv")
    assert members.replicate.tolist() == [1, 2] and (members.ibsd_seed == 1).all()
    # the event's count is the members' median (of two: their mean), its range theirs
    assert row["simulated_blocks"] == pytest.approx(np.median(members.simulated_blocks), rel=1e-5)
    assert row["simulated_blocks_p05"] <= row["simulated_blocks"] <= row["simulated_blocks_p95"]
    assert row["within_25pct_blocks"] == (abs(row["simulated_blocks"] / 63 - 1) <= 0.25)
    assert row["reported_measured_blocks"] == 63 and row["reported_max_volume_m3"] == 0.2
    # mass closure across breakage: bodies + fines = the IBSD (volumes, one density)
    assert row["simulated_total_volume_m3"] == pytest.approx(0.0016, rel=1e-6)
    assert row["simulated_max_volume_m3"] <= 0.001 * (1 + 1e-9)
    # a block may be ground entirely into fines (below 0.3 D): then it has no body but its fines
    assert row["simulated_bodies_all"] >= 1 or row["simulated_fines_volume_m3"] > 0
    assert (out / "validation.png").stat().st_size > 5000
    points = pd.read_csv(out / "vallirana" / "sweep" / "points.csv")
    assert len(points) == 4   # every run ran (runs_failed == 0 above: completed, or ground to fines)
    # the replicates of a block are the same run (seed, size) but for its strength: one in each half of [0, 1)
    runs = [json.loads(p.read_text()) for p in (out / "vallirana" / "sweep" / "runs").glob("*/params.json")]
    by_block = {}
    for r in runs:
        by_block.setdefault((r["seed"], r["spec"]["block_size_m"]), []).append(r["breakage"]["initial_strength"])
    assert len(by_block) == 2
    for u in by_block.values():
        assert sorted(int(x * 2) for x in u) == [0, 1]
    mtimes = [p.stat().st_mtime for p in (out / "vallirana" / "sweep" / "runs").glob("*/run.json")]
    # running again resumes: both runs are complete, nothing is re-run
    capsys.readouterr()
    assert cli_main(args) == 0
    assert "0 to run" in capsys.readouterr().err
    assert [p.stat().st_mtime for p in (out / "vallirana" / "sweep" / "runs").glob("*/run.json")] == mtimes

    # the comparison that can fail, from the same runs: four rows, each member's quantities in validation_members.csv
    comp = pd.read_csv(out / "validation_comparison.csv", comment="#")
    assert comp.quantity.tolist() == ["large_pieces", "rbsd_exponent", "fines_share", "largest_ratio"]
    assert (comp.event == "vallirana").all() and (comp.members == 2).all()
    for q in comp.itertuples():
        assert q.simulated_median == pytest.approx(np.median(members[q.quantity]), rel=1e-5, nan_ok=True)
        assert q.passes == bool(q.band_lo <= q.simulated_median <= q.band_hi)
    # pieces above 5 % of their block: the same count as the validation's own (bodies only; fines at 0.3 D
    # are below 0.027 of a block's volume), by another code path
    assert (members.large_pieces == members.simulated_large_fragments).all()
    assert ((members.largest_ratio > 0) & (members.largest_ratio <= 1)).all()
    assert ((members.fines_share >= 0) & (members.fines_share < 1)).all()
    verdict = [line for line in said.splitlines() if "comparison that can fail" in line]
    assert len(verdict) == 1 and verdict[0].strip().startswith("vallirana: comparison that can fail ")
    assert ("PASS" in verdict[0]) == all(comp.passes) == (df.iloc[0]["comparison"] == "pass")
    # --no-run reads the same runs again: the same tables, nothing run
    table = (out / "validation_comparison.csv").read_bytes()
    (out / "validation_comparison.csv").unlink()
    assert cli_main(args + ["--no-run"]) == 0
    assert "to run" not in capsys.readouterr().err
    assert (out / "validation_comparison.csv").read_bytes() == table
    assert [p.stat().st_mtime for p in (out / "vallirana" / "sweep" / "runs").glob("*/run.json")] == mtimes


    # a run the time guard stopped is counted apart and not used (issue 24): mark one run as the runner
    # marks a cut one (run.json status "cut", the completion marker's "cut"), read again without running
    cut_dir = sorted((out / "vallirana" / "sweep" / "runs").glob("*/run.json"))[0].parent
    for name, status in (("run.json", "cut"), ("completed.json", None)):
        rec = json.loads((cut_dir / name).read_text())
        rec.update({"status": status} if status else {"cut": True})
        (cut_dir / name).write_text(json.dumps(rec))
    assert cli_main(args + ["--no-run"]) == 1       # a run left out: the validation says so and exits 1
    assert f"FAILED vallirana/{cut_dir.name}: cut by the time guard, not used" in capsys.readouterr().out
    cut_row = pd.read_csv(out / "validation.csv", comment="#").iloc[0]
    assert cut_row["runs"] == 4 and cut_row["runs_cut"] == 1 and cut_row["runs_failed"] == 0
    used = pd.read_csv(out / "validation_members.csv")
    assert used["runs_cut"].sum() == 1 and (used["runs"] - used["runs_failed"] - used["runs_cut"]).sum() == 3
