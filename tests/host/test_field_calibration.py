"""The field calibration's pieces (no YADE): piece counts, the offline criterion, likelihood, intervals, outputs."""
import math

import numpy as np
import pytest

from breakage_plugin import SizeLaw, load_material
from workflows.analysis import field_fit as fc
from workflows.analysis.field_surrogate import EventOutcomes, first_breakage, simulate_event
from workflows.analysis.piece_counts import fines_pieces_at_least, largest_piece_m3, pieces_at_least
from workflows.studies.field_calibration import write_outputs
from workflows.studies.field_records import BlockHistory


def test_fines_pieces_by_hand():
    # one class (0.05, 0.1] m holding 1e-3 m3, mass uniform in ln d:
    # pieces larger than d: V / ln 2 * (6/pi) * (d^-3 - 0.1^-3) / 3
    v = 1e-3
    all_ = v / math.log(2) * (6 / math.pi) * (0.05 ** -3 - 0.1 ** -3) / 3
    assert fines_pieces_at_least([0.1], [v], math.pi / 6 * 0.01 ** 3) == pytest.approx(all_, rel=1e-12)
    d = 0.07   # detection inside the class: only the part above it
    part = v / math.log(2) * (6 / math.pi) * (d ** -3 - 0.1 ** -3) / 3
    assert fines_pieces_at_least([0.1], [v], math.pi / 6 * d ** 3) == pytest.approx(part, rel=1e-12)
    assert fines_pieces_at_least([0.1], [v], math.pi / 6 * 0.2 ** 3) == 0.0   # all below detection
    # bodies counted one by one at or above the detection volume
    assert pieces_at_least([0.5, 0.01, 1e-4], [0.1], [v], 0.01) == 2.0
    assert largest_piece_m3([0.5, 0.01]) == 0.5
    assert largest_piece_m3([], [0.1, 0.05], [1e-3, 0.0]) == pytest.approx(math.pi / 6 * 0.001)
    with pytest.raises(ValueError, match="v_min_m3"):
        fines_pieces_at_least([0.1], [v], 0.0)


def test_first_breakage_by_hand():
    mat = load_material("limestone")
    # Vogel-Peukert, d = 0.02: Emin = 8.69, S g = 0.06. Events 15, 3, 13.5, 9.2 (cf. tests/model/test_strength.py)
    e = [15.0, 3.0, 13.5, 9.2]
    broke, pb = first_breakage(e, 0.02, mat, "vogel_peukert", [0.3, 0.5, 0.6, 0.0])
    assert list(broke) == [True, True, False, True]
    np.testing.assert_allclose(pb[[0, 1, 3]], [1 - math.exp(-0.06 * 6.31), 1 - math.exp(-0.06 * 11.63),
                                               1 - math.exp(-0.06 * 6.31)], rtol=1e-12)
    assert math.isnan(pb[2])
    # all events below Emin: nothing ever breaks, not even a strength of 0
    broke, _ = first_breakage([1.0, 8.0, 8.69], 0.02, mat, "vogel_peukert", [0.0, 0.5])
    assert not broke.any()


def _hist(event, v, energies, seed=1, i=0):
    d = (6 * v / math.pi) ** (1 / 3)
    return BlockHistory(event, seed, i, v, d, np.asarray(energies, float))


def test_simulate_event_unbroken_and_certain_breakage():
    mat = load_material("limestone")
    blocks = [_hist("vallirana", 0.2, [0.01]), _hist("vallirana", 0.1, [0.02], i=1)]
    out = simulate_event([blocks], mat, SizeLaw("tavares", d0_m=0.01, phi=1.0), 2e-5, 0.25, 20)
    assert np.all(out.pieces == 2) and np.all(out.largest_m3 == 0.2) and np.all(out.n_broken == 0)
    hot = [_hist("vallirana", 0.2, [500.0])]     # Pb = 1 under Vogel-Peukert: always breaks, t10 = A
    out = simulate_event([hot], mat, "vogel_peukert", 2e-5, 0.25, 10)
    assert np.all(out.n_broken == 1) and np.all(out.largest_m3 < 0.2) and np.all(out.pieces > 100)
    # common random numbers: the same replicates for the same inputs
    again = simulate_event([hot], mat, "vogel_peukert", 2e-5, 0.25, 10)
    np.testing.assert_array_equal(out.pieces, again.pieces)


def test_loglik_and_profile_interval():
    out = EventOutcomes(np.full(10, 63.0), np.full(10, 0.2), np.zeros(10, int), np.ones(10, int))
    ll, _ = fc.event_loglik(out, 63, 0.2, 0.1, 0.25)
    assert ll == pytest.approx(-math.log(2 * math.pi * 0.1 * 0.25))
    off = EventOutcomes(np.full(10, 63.0 * math.exp(0.2)), np.full(10, 0.2), np.zeros(10, int), np.ones(10, int))
    assert fc.event_loglik(off, 63, 0.2, 0.1, 0.25)[0] == pytest.approx(ll - 0.5 * 2.0 ** 2)
    # a quadratic log-likelihood -(x - 2)^2 / (2 * 0.5^2): 95% interval 2 -+ 1.95996 * 0.5
    x = np.linspace(0, 4, 401)
    r = fc.profile_interval(x, -(x - 2) ** 2 / (2 * 0.25), log_scale=False)
    assert r["value"] == pytest.approx(2.0)
    assert r["ci95"][0] == pytest.approx(2 - 1.959964 * 0.5, abs=2e-3)
    assert r["ci95"][1] == pytest.approx(2 + 1.959964 * 0.5, abs=2e-3)
    # reaching the grid's end: open on that side
    r = fc.profile_interval(x, -x, log_scale=False)
    assert r["value"] == 0.0 and r["ci95"][0] is None and r["ci95"][1] == pytest.approx(1.9207, abs=1e-3)


def test_fit_field_outputs_and_held_out(tmp_path):
    """Fake recorded energies for the three events: fits, held-out rows, material TOMLs that load."""
    rec = {}
    for name, v, e in (("vallirana", 0.2, 3.0), ("omells", 1.1, 4.0), ("lluca", 8.47, 1.5)):
        rec[name] = [(type("I", (), {"seed": 1, "synthetic": True, "volumes_m3": [v]})(), [_hist(name, v, [e, 0.1 * e])])]
    fit = fc.fit_field(rec, families=("tavares",), n_replicates=8)
    assert set(fit.held_out.held_out_event) == {"vallirana", "omells", "lluca"}
    for col in ("predicted_blocks", "reported_blocks", "predicted_largest_m3", "reported_largest_m3"):
        assert col in fit.held_out
    assert fit.adopted == "tavares"
    # the size laws without a parameter predict every event, nothing fitted (the held-out table's other rows)
    assert sorted(set(fit.held_out.family)) == ["paper", "tavares", "vogel_peukert"]
    fixed = fit.held_out[fit.held_out.family != "tavares"]
    assert len(fixed) == 6 and (fixed.fitted_on == "nothing").all() and fixed.fitted_value.isna().all()
    # the paper's Eq. 8 (Emin growing with d) breaks no metre block at these energies: the in-situ blocks come back
    paper = fixed[fixed.family == "paper"].set_index("held_out_event")
    assert paper.loc["lluca", "predicted_blocks"] == 1 and paper.loc["lluca", "predicted_largest_m3"] == pytest.approx(8.47)
    files = write_outputs(fit, rec, tmp_path, "rockfrag calibrate-field --out X")
    names = {f.name for f in files}
    assert {"field_fit.json", "held_out.csv", "profile.csv", "material_limestone_field.toml"} <= names
    mat = load_material("limestone", path=tmp_path / "material_limestone_field.toml")
    assert mat.size_law_d0_m == pytest.approx(fit.fits["tavares"]["shared"]["value"]) and mat.size_law_phi == 1.0
    assert mat.provenance["size_law_d0_m"]["command"] == "rockfrag calibrate-field --out X"


def test_t10_rule_beyond_strength_breaks_the_same_blocks_into_coarser_pieces():
    mat = load_material("limestone")
    law = SizeLaw("tavares", d0_m=0.03, phi=1.0)
    d = (6 * 0.2 / math.pi) ** (1 / 3)
    energies = np.geomspace(0.1, 100.0, 200)
    pbs = np.array([first_breakage([e], d, mat, law, [0.0])[1][0] for e in energies])
    e_mid = float(energies[np.nanargmin(abs(pbs - 0.6))])       # Pb about 0.6: about 60 % of the strengths break
    blocks = [_hist("vallirana", 0.2, [e_mid])]
    a = simulate_event([blocks], mat, law, 2e-5, 0.25, 200)     # the default: of a whole event, A Pb
    assert a.pieces.tolist() == simulate_event([blocks], mat, law, 2e-5, 0.25, 200, t10_rule="pb").pieces.tolist()
    b = simulate_event([blocks], mat, law, 2e-5, 0.25, 200, t10_rule="beyond_strength")
    np.testing.assert_array_equal(a.n_broken, b.n_broken)       # the criterion decides, not the t10 rule
    broke = a.n_broken == 1
    assert 0.4 < broke.mean() < 0.8
    # t10 = A (Pb - u)/(1 - u) <= A Pb: a block just at its strength keeps a large piece
    assert np.median(b.largest_m3[broke]) > 1.3 * np.median(a.largest_m3[broke])   # 1.6x with these draws
    assert np.median(b.pieces[broke]) < np.median(a.pieces[broke])
    # Pb = 1: both rules give t10 = A, the same pieces
    hot = [_hist("vallirana", 0.2, [500.0])]
    np.testing.assert_array_equal(simulate_event([hot], mat, "vogel_peukert", 2e-5, 0.25, 5, t10_rule="pb").pieces,
                                  simulate_event([hot], mat, "vogel_peukert", 2e-5, 0.25, 5, t10_rule="beyond_strength").pieces)
    with pytest.raises(ValueError, match="t10_rule"):
        simulate_event([hot], mat, "vogel_peukert", 2e-5, 0.25, 5, t10_rule="tavares")


def test_t10_rule_offline_refits_from_a_calibration_directory(tmp_path, capsys):
    import pandas as pd
    from workflows.studies import t10_rule_offline as tro
    pd.DataFrame([{"event": "vallirana", "ibsd_seed": 1, "block": 0, "volume_m3": 0.2, "d_m": 0.7256,
                   "status": "completed", "n_events": 2, "e_max_j_per_kg": 7.28, "energies_j_per_kg": "7.28 0.32"},
                  {"event": "vallirana", "ibsd_seed": 1, "block": 1, "volume_m3": 0.12, "d_m": 0.6188,
                   "status": "completed", "n_events": 1, "e_max_j_per_kg": 6.8, "energies_j_per_kg": "6.8"}]
                 ).to_csv(tmp_path / "histories.csv", index=False)
    rec = tro.records_from_histories(tmp_path / "histories.csv")
    assert [len(b) for _, b in rec["vallirana"]] == [2]
    np.testing.assert_allclose(rec["vallirana"][0][1][0].energies_j_per_kg, [7.28, 0.32])
    from workflows.cli import main as cli_main

    assert cli_main(["t10-rule-offline", str(tmp_path), "--replicates", "2", "--csv", str(tmp_path / "t.csv")]) == 0
    t = pd.read_csv(tmp_path / "t.csv")
    assert set(t.t10_rule) == {"pb", "beyond_strength"} and set(t.event) == {"vallirana"}
    assert "beyond_strength" in capsys.readouterr().out
    assert cli_main(["t10-rule-offline", str(tmp_path / "nowhere")]) == 2


def test_stratified_strengths_one_per_stratum_and_the_ensemble_precision_study(tmp_path, capsys):
    import json

    import pandas as pd
    from workflows.cli import main as cli_main
    from workflows.studies.validation import stratified_strengths

    u = stratified_strengths(3, 1, 20)
    assert sorted(np.floor(u * 20).astype(int).tolist()) == list(range(20))     # one in each twentieth
    assert not np.array_equal(u, stratified_strengths(3, 2, 20))                # blocks differ
    np.testing.assert_array_equal(u, stratified_strengths(3, 1, 20))            # and repeat
    assert stratified_strengths(3, 1, 1) is None
    with pytest.raises(ValueError, match="replicates"):
        stratified_strengths(3, 1, 0)
    # above 20: replicated batches of 20 strata, the first batch R = 20's (an ensemble extends, runs reused)
    u40 = stratified_strengths(3, 1, 40)
    np.testing.assert_array_equal(u40[:20], u)
    assert sorted(np.floor(u40[20:] * 20).astype(int).tolist()) == list(range(20))
    assert not np.array_equal(u40[20:], u)
    with pytest.raises(ValueError, match="multiple of 20.*30"):
        stratified_strengths(3, 1, 30)
    pd.DataFrame([{"event": "vallirana", "ibsd_seed": 1, "block": 0, "volume_m3": 0.2, "d_m": 0.7256,
                   "status": "completed", "n_events": 1, "e_max_j_per_kg": 500.0, "energies_j_per_kg": "500"}]
                 ).to_csv(tmp_path / "histories.csv", index=False)
    (tmp_path / "field_fit.json").write_text(json.dumps({"settings": {"t10_rule": "beyond_strength", "min_fragment_fraction": 0.25}, "fits": {
        "tavares": {"per_event": {"vallirana": {"value": 0.03}}}}}))
    assert cli_main(["ensemble-precision", str(tmp_path), "--replicates", "4", "--trials", "3"]) == 0
    out = capsys.readouterr().out
    assert "vallirana: d0 0.03 m, 1 IBSDs x R = 4 (stratified)" in out and "within 25 %" in out
    assert cli_main(["ensemble-precision", str(tmp_path / "nowhere")]) == 2
    assert cli_main(["ensemble-precision", str(tmp_path), "--replicates", "30"]) == 2   # not whole batches of 20
    assert "multiple of 20" in capsys.readouterr().err


def _record_run(tmp_path, name, d_m, **fields):
    """A record run directory whose run.json holds the resolved spec of a block of size ``d_m`` on a bed
    shared with a larger block (the validation's points: the bed's factors relative to this block)."""
    import dataclasses
    import json

    from workflows.scene.kinds.rockfall import RockfallSpec
    spec = RockfallSpec(lithology="limestone", block_size_m=d_m, height_m=16.5, **fields)
    run = tmp_path / name
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"spec": {"scene": "rockfall", **dataclasses.asdict(spec)}}))
    return str(run)


def test_record_fidelity_is_what_the_record_runs_were_made_at(tmp_path):
    """The provenance's fidelity is read from the record runs' specs, each bed relative to its IBSD's
    largest block: runs at the one fidelity give no departure; a run made at another time step does. A
    fidelity written from a few settings (the record's bed alone) would leave the others 'not recorded'."""
    from workflows.scene.fidelity import base_grain_factor, departures
    from workflows.studies.field_calibration import record_fidelity
    from workflows.studies.validation import VALIDATION_FIDELITY
    D, d = 0.8, 0.4          # the IBSD's largest block and a smaller one on the same bed (made for D)
    base = base_grain_factor(1.0 / VALIDATION_FIDELITY["bed_size_ratio"])   # the rule at D's ground, as event_points sets it
    bed = {"bed_size_ratio": VALIDATION_FIDELITY["bed_size_ratio"] * d / D, "bed_base_grain_factor": base,
           "bed_extent_factor": 3.0 * D / d, "bed_depth_factor": 1.0 * D / d, "bed_base_depth_factor": 2.0 * D / d}

    def records(**extra):
        blocks = [BlockHistory("vallirana", 1, 0, math.pi / 6 * D ** 3, D, run_dir=_record_run(tmp_path, f"a{len(extra)}", D, bed_base_grain_factor=base,
                                                                                         bed_size_ratio=VALIDATION_FIDELITY["bed_size_ratio"])),
                  BlockHistory("vallirana", 1, 1, math.pi / 6 * d ** 3, d,
                               run_dir=_record_run(tmp_path, f"b{len(extra)}", d, **bed, **extra))]
        return {"vallirana": [(None, blocks)]}

    f = record_fidelity(records())
    assert departures(f) == {} and f["bed_grain"] == "D_max/5"
    bad = record_fidelity(records(timestep_safety=0.6))
    assert departures(bad) == {"timestep_safety": ("0.3-0.6", 0.3)}
    assert record_fidelity({"vallirana": [(None, [BlockHistory("vallirana", 1, 0, 0.2, 0.7)])]}) == {}
