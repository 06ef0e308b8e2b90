"""The paired check of the calibration's offline criterion against full runs (workflows/studies/surrogate_check.py)."""
import numpy as np
import pandas as pd
import pytest

from workflows.studies import surrogate_check as sc


def _run(tmp_path, fragments, ledger, fines):
    d = tmp_path / "run"
    d.mkdir()
    pd.DataFrame(fragments, columns=["id", "generation", "volume_m3"]).to_csv(d / "fragments.csv", index=False)
    pd.DataFrame(ledger, columns=["generation", "parent_id", "parent_mass_kg"]).to_csv(d / "ledger.csv", index=False)
    pd.DataFrame(fines, columns=["parent_id", "class_upper_m", "mass_kg"]).to_csv(d / "fines.csv", index=False)
    return d


def test_first_generation_puts_back_the_fragments_that_broke_again(tmp_path):
    # block 1 (gen 0) broke into 2, 3, 4 (gen 1) and fines; fragment 4 broke again into 5, 6 (gen 2) and fines
    d = _run(tmp_path, [(2, 1, 0.2), (3, 1, 0.1), (5, 2, 0.03), (6, 2, 0.02)],
             [(0, 1, 1000.0), (1, 4, 100.0)],
             [(1, 0.1, 500.0), (1, 0.05, 300.0), (4, 0.05, 50.0)])
    bodies, upper, volume = sc.first_generation(d, 1000.0)
    np.testing.assert_allclose(np.sort(bodies), [0.1, 0.1, 0.2])            # 4 back at its 100 kg / 1000 kg m-3
    np.testing.assert_allclose(upper, [0.1, 0.05])                           # the block's own fines only
    np.testing.assert_allclose(volume, [0.5, 0.3])
    final = sc._final(d, 1000.0)
    np.testing.assert_allclose(np.sort(final[0]), [0.02, 0.03, 0.1, 0.2])
    assert final[2].sum() == pytest.approx(0.85)


def test_first_generation_of_an_unbroken_block_is_the_block(tmp_path):
    d = _run(tmp_path, [(1, 0, 0.5)], [], [])
    bodies, upper, volume = sc.first_generation(d, 2650.0)
    np.testing.assert_allclose(bodies, [0.5])
    assert upper.size == 0 and volume.size == 0


def test_summary_lines_report_the_decisions_that_differ_and_the_redrawn_median():
    df = pd.DataFrame({
        "event": "omells", "run": ["a", "b", "c", "d"], "ibsd_seed": 1, "replicate": [0, 0, 1, 1],
        "strength": [0.1, 0.2, 0.3, 0.4], "full_broke": [True, False, False, True],
        "offline_broke": [True, False, True, True], "full_t10": [0.1, np.nan, np.nan, 0.2],
        "offline_t10": [0.1, np.nan, 0.05, 0.2], "rebroken_fragments": [0, 0, 0, 1],
        "end_reason": ["impact_over", "max_time", "impact_over", "max_time"],
        "pieces_final": [30.0, 1.0, 1.0, 50.0], "pieces_first_generation": [30.0, 1.0, 1.0, 40.0],
        "pieces_offline_mean": [28.0, 1.0, 20.0, 41.0]})
    draws = np.array([[28.0, 28.0], [1.0, 1.0], [20.0, 20.0], [41.0, 41.0]])
    lines = sc.summary_lines(df, draws)
    assert "broke in full runs 2, offline 3, both 2" in lines[0]
    assert "decisions that differ: 1; c (strength 0.300, broke offline only, full run ended by impact_over)" in lines[1]
    assert "first generation 70 against offline mean 69; final 80 (1 runs with a fragment broken again)" in lines[2]
    # members (1, 0): 31 pieces, (1, 1): 51 -> median 41; redrawn: 29 and 61 -> 45
    assert "full 41.0, first generation 36.0" in lines[3] and "45.0 / 45.0 / 45.0" in lines[3]
    # run c ended by impact_over before the breakage offline: at its offline mean 20, members 50 and 51
    assert "with the 1 runs the run end stopped before their breakage at their offline mean: median 50.5" in lines[4]


def test_the_command_names_a_missing_input_or_a_bad_count(tmp_path, capsys):
    from workflows.cli import main as cli_main

    assert cli_main(["surrogate-check", str(tmp_path / "nowhere"), str(tmp_path)]) == 2
    assert "nowhere/validation.json" in capsys.readouterr().err
    assert cli_main(["surrogate-check", str(tmp_path), str(tmp_path), "--draws", "0"]) == 2
    assert "--draws must be >= 1, got 0" in capsys.readouterr().err
    (tmp_path / "validation.json").write_text('{"events": ["omells"], "replicates": 1}')
    (tmp_path / "histories.csv").write_text("event\n")
    assert cli_main(["surrogate-check", str(tmp_path), str(tmp_path)]) == 2
    assert "not a stratified ensemble (replicates 1)" in capsys.readouterr().err
