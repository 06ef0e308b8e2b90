"""The breakage callback inside real YADE, on tiny scenes.

Scenes: tests/yade/fixtures/breakage_testscene.py (a cube on a fixed steel slab, hit by a
steel polyhedral ball or dropped itself; a block falling onto a layer of spheres
on a slab), several trials per YADE process (tests/yade/fixtures/breakage_trials.py).
Limestone cube of side 1 cm: d_eq = 0.012407 m, Emin = 15.8 * 0.011 / d = 14.008 J/kg
(Vogel-Peukert), S d/dref = 0.033 * d / 0.011 = 0.037221 kg/J.
"""
import json
import math
from pathlib import Path

import pytest

from workflows.run.launcher import launch, log_tail, yade_command, yade_env

TRIALS = Path(__file__).resolve().parent / "fixtures" / "breakage_trials.py"

D_CUBE = (6 / math.pi) ** (1 / 3) * 0.01
EMIN = 15.8 * 0.011 / D_CUBE
SD = 0.033 * D_CUBE / 0.011


def run_trials(tmp_path, spec, timeout=600):
    spec = dict(spec)
    spec.setdefault("out", str(tmp_path / "result.json"))
    spec.setdefault("out_dir", str(tmp_path / "runs"))
    spec_file = tmp_path / "spec.json"
    spec_file.write_text(json.dumps(spec))
    log = tmp_path / "trials_log.txt"
    res = launch(yade_command(TRIALS) + [str(spec_file)], tmp_path, log, env=yade_env(1), timeout_s=timeout)
    out = Path(spec["out"])
    assert res.exit_code == 0 and out.is_file(), log_tail(log, 6000)
    return json.loads(out.read_text())


def check_ledger(trial, rel_mass=1e-9, energy_slack=0.01):
    """Per-row mass closure and energy non-growth; whole-run mass closure from the final bodies."""
    for row in trial["ledger"]:
        m = row["parent_mass_kg"]
        assert abs(row["fragments_mass_kg"] + row["fines_mass_kg"] - m) <= rel_mass * m, row
        # kinetic + potential + elastic energy one step after the replacement (fines included) against
        # the parent's before it, relative to the parent's kinetic + elastic energy (callback.energy_check)
        assert row["energy_change_j"] <= energy_slack * (row["parent_kinetic_j"] + row["parent_elastic_j"]), row
        assert row["energy_ok"] == 1, row
        # every replacement is checked one step later, but those made when the trial stopped (families
        # still open, refined then: refining.py)
        assert row["checked_after_step"] == 1 or row["step"] == trial["summary"]["steps"], row
        assert all(math.isfinite(row[k]) for k in ("energy_after_j", "fragments_elastic_after_j", "t10", "pb"))
    s = trial["summary"]
    bodies = math.fsum(r["mass_kg"] for r in trial["registry"])
    fines = math.fsum(row["fines_mass_kg"] for row in trial["ledger"])
    assert abs(bodies + fines - s["initial_rock_mass_kg"]) <= rel_mass * s["initial_rock_mass_kg"]
    assert abs(s["mass_rel_error"]) <= rel_mass


def test_particle_drop_energy_by_hand_and_no_breakage_below_emin(tmp_path):
    """A rock dropped at v on a fixed slab stores m v^2/2: E = v^2/2 (hand value); far below Emin it never breaks."""
    res = run_trials(tmp_path, {
        "scene": "drop_weight", "trials": 1, "seed": 5, "lithology": "limestone", "max_steps": 400, "chunk": 5,
        "breakage": {"period_steps": 1, "min_fragment_size_m": 0.006, "event_rule": "impact"},
        "cases": [
            {"scene_kwargs": {"cube_size_m": 0.01, "ball_diameter_m": 0, "particle_speed_m_per_s": 6.0}},
            {"scene_kwargs": {"cube_size_m": 0.01, "ball_diameter_m": 0, "particle_speed_m_per_s": 2.0}, "trials": 3},
        ]})
    hand = res["cases"][0]["trials"][0]
    ev = hand["events"][0]
    assert ev["d_m"] == pytest.approx(D_CUBE, rel=1e-12)
    assert ev["e_min_j_per_kg"] == pytest.approx(EMIN, rel=1e-12)
    assert ev["specific_energy_j_per_kg"] == pytest.approx(0.5 * 6.0**2, rel=0.03)
    assert ev["pb"] == pytest.approx(1 - math.exp(-SD * (ev["specific_energy_j_per_kg"] - EMIN)), rel=1e-9)
    for t in res["cases"][1]["trials"]:
        assert t["events"], "the impact was not detected"
        for e in t["events"]:
            assert e["specific_energy_j_per_kg"] == pytest.approx(2.0, rel=0.03)
            assert e["pb"] == 0.0 and e["broke"] == 0
        assert t["ledger"] == [] and t["summary"]["n_rock_bodies"] == 1


def test_drop_weight_ball_never_breaks_well_below_emin_always_far_above(tmp_path):
    """Steel ball (30 mm, 24 vertices) onto the cube on the anvil: E ~ 0.2 Emin never breaks, E > 10 Emin always does."""
    base = {"scene": "drop_weight", "seed": 11, "lithology": "limestone", "max_steps": 6000, "chunk": 20,
            "breakage": {"period_steps": 1, "min_fragment_size_m": 0.006, "event_rule": "impact"}, "after_break_steps": 2}
    kw = {"cube_size_m": 0.01, "ball_diameter_m": 0.03, "ball_vertices": 24}
    res = run_trials(tmp_path, dict(base, cases=[
        {"trials": 2, "scene_kwargs": dict(kw, ball_speed_m_per_s=0.35)},
        {"trials": 3, "scene_kwargs": dict(kw, ball_speed_m_per_s=5.0)},
    ]))
    low, high = res["cases"]
    for t in low["trials"]:
        main = max(t["events"], key=lambda e: e["specific_energy_j_per_kg"])
        assert main["specific_energy_j_per_kg"] < 0.5 * EMIN
        assert all(e["broke"] == 0 and e["pb"] == 0.0 for e in t["events"])
        assert t["ledger"] == []
    for t in high["trials"]:
        assert len(t["ledger"]) >= 1, t["events"]
        row = t["ledger"][0]
        assert row["specific_energy_j_per_kg"] > 10 * EMIN
        assert row["generation"] == 0 and row["pb"] > 0.999
        check_ledger(t)
        gens = {r["generation"] for r in t["registry"]}
        assert gens == {1} or not t["registry"]
        assert all(r["parent_id"] == row["parent_id"] for r in t["registry"])


def test_breakage_frequency_follows_pb(tmp_path):
    """Cube dropped at 8.08 m/s: E ~ 32.6 J/kg, Pb ~ 0.5; 40 seeded trials break at a binomial frequency."""
    n = 40
    res = run_trials(tmp_path, {
        "scene": "drop_weight", "trials": n, "seed": 2026, "lithology": "limestone", "max_steps": 400, "chunk": 5,
        "breakage": {"period_steps": 1, "min_fragment_size_m": 0.006, "event_rule": "impact"}, "after_break_steps": 2,
        "scene_kwargs": {"cube_size_m": 0.01, "ball_diameter_m": 0, "particle_speed_m_per_s": 8.078}})
    pbs, broke = [], 0
    for t in res["trials"]:
        first = t["events"][0]
        pbs.append(first["pb"])
        broke += first["broke"]
        assert (len(t["ledger"]) > 0) == bool(first["broke"])
        check_ledger(t)
    p = sum(pbs) / n
    assert 0.35 < p < 0.65, p                       # the energy lands where Pb ~ 0.5
    assert max(pbs) - min(pbs) < 0.01               # deterministic scene: one Pb for every trial
    sd = math.sqrt(n * p * (1 - p))
    assert abs(broke - n * p) <= 3.3 * sd, (broke, n * p, sd)
    try:
        from scipy.stats import binomtest
        assert binomtest(broke, n, p).pvalue > 1e-3
    except ImportError:   # scipy < 1.7 has no binomtest: the 3.3-sigma bound above is the test
        pass


@pytest.mark.slow
def test_block_on_sphere_layer_fragments_break_again(tmp_path):
    """A 0.5 m limestone block at 50 m/s onto 3 layers of spheres: it breaks while fast, and fragments break again.

    The "first_drop" event rule ends an event at the first release of stored work, so the
    block breaks early in its impact, still fast (with the default "impact" rule it breaks
    only once its impact is over, see the next test). Re-breaking needs a fragment above the
    minimum size to meet a second energetic contact, which is a matter of trajectory: two
    seeded trials, at least one reaches generation 2.
    """
    res = run_trials(tmp_path, {
        "scene": "block_drop", "trials": 2, "seed": 1, "shape_seed": 2, "lithology": "limestone",
        "max_steps": 1500, "chunk": 50, "after_break_steps": 10**6, "stop_on_first_event": False,
        "breakage": {"period_steps": 1, "min_fragment_size_m": 0.03, "representation": "polyhedron_above",
                     "sphere_below_m": 0.15, "event_rule": "first_drop"},
        "scene_kwargs": {"block_size_m": 0.5, "speed_m_per_s": 50.0, "bed_sphere_ratio": 0.2, "bed_layers": 3}})
    best = 0
    for t in res["trials"]:
        assert t["finite"]
        check_ledger(t)
        gens = [row["generation"] for row in t["ledger"]]
        assert 0 in gens, gens
        parents = {row["parent_id"] for row in t["ledger"]}
        for r in t["registry"]:
            assert r["generation"] >= 1 and (r["parent_id"] in parents)
        best = max(best, t["summary"]["max_generation"])
        if t["summary"]["max_generation"] >= 2:
            assert max(gens) >= 1                      # a generation-1 fragment broke into generation-2 bodies
    assert best >= 2


def test_one_impact_one_event_and_strength_kept(tmp_path):
    """A 0.5 m block at 20 m/s into 3 layers of spheres, events recorded, never broken (record_only).

    The "impact" rule gives the intact block one event for its whole impact into the layer;
    "first_drop" (tracked beside it, event_rules.csv) cuts the same loading into pieces, each
    at most the whole impact's loading work. The block keeps one strength over all its events.
    """
    res = run_trials(tmp_path, {
        "scene": "block_drop", "trials": 1, "seed": 1, "shape_seed": 2, "lithology": "limestone",
        "max_steps": 2500, "chunk": 50, "stop_on_first_event": False,
        "breakage": {"period_steps": 1, "min_fragment_size_m": 0.1, "record_only": True, "event_rule": "impact"},
        "scene_kwargs": {"block_size_m": 0.5, "speed_m_per_s": 20.0, "bed_sphere_ratio": 0.2, "bed_layers": 3}})
    t = res["trials"][0]
    assert t["finite"] and t["ledger"] == [] and len(t["registry"]) == 1
    impact = [r for r in t["rules"] if r["rule"] == "impact"]
    first = [r for r in t["rules"] if r["rule"] == "first_drop"]
    assert impact and first and all(r["primary"] == 1 for r in impact)
    big = max(impact, key=lambda r: r["specific_energy_j_per_kg"])
    assert big["specific_energy_j_per_kg"] == pytest.approx(big["loading_work_j"] / big["mass_kg"], rel=1e-12)
    assert big["n_contacts_max"] > 1
    # the impact rule's main event holds at least as much as any first_drop piece inside it
    inside = [r for r in first if big["t_start_s"] - 1e-12 <= r["t_start_s"] <= big["t_end_s"] + 1e-12]
    assert len(inside) >= 1
    assert big["specific_energy_j_per_kg"] >= max(r["specific_energy_j_per_kg"] for r in inside) * (1 - 1e-9)
    # one strength for every event of the body, and it is the one the registry holds
    u = {e["strength"] for e in t["events"]}
    assert len(u) == 1 and u == {t["registry"][0]["strength"]} and 0.0 <= u.pop() < 1.0
    # record_only: the Pb reached is recorded, nothing broke
    assert all(e["broke"] == 0 for e in t["events"])


@pytest.mark.slow
@pytest.mark.parametrize("representation", ["polyhedron_above"])
def test_rockfall_200m_4m_hs_sandstone_fast_variant(tmp_path, representation):
    """h = 200 m (v = sqrt(2 g h) = 62.6 m/s), D = 4 m, hs_sandstone (52 GPa), onto spheres of D/5 on a slab."""
    v = math.sqrt(2 * 9.81 * 200.0)
    res = run_trials(tmp_path, {
        "scene": "block_drop", "trials": 1, "seed": 3, "shape_seed": 4, "lithology": "hs_sandstone",
        "max_steps": 1200, "chunk": 50, "after_break_steps": 10**6, "stop_on_first_event": False,
        "breakage": {"period_steps": 1, "min_fragment_size_m": 0.4, "representation": representation,
                     "sphere_below_m": 1.2},
        "scene_kwargs": {"block_size_m": 4.0, "speed_m_per_s": v, "bed_sphere_ratio": 0.2}})
    t = res["trials"][0]
    assert t["finite"]
    assert t["ledger"], "the block did not break"
    check_ledger(t)
    # impact speed: the block's speed at first touch (v plus the short free fall over the initial gap)
    v_impact = t["v_first_touch_m_per_s"]
    assert v <= v_impact < v * 1.001
    # no piece faster than the block at impact, but for what gravity adds while pieces fall on (and the
    # rim of a block that broke while spinning): the block now breaks during its loading, still fast
    bound = v_impact + 9.81 * 1200 * t.get("dt_s", 1e-5) + 0.01 * v_impact
    assert t["max_rock_speed_m_per_s"] <= bound
    for row in t["ledger"]:
        assert row["max_fragment_speed_m_per_s"] <= bound
    # the callback's files are in the run directory and agree with the ledger
    rd = Path(res["spec"]["out_dir"]) / "trial_0"
    for name in ("ledger.csv", "events.csv", "fines.csv", "breakage.json"):
        assert (rd / name).is_file()
    import csv
    fines = list(csv.DictReader(open(rd / "fines.csv")))
    ledger = list(csv.DictReader(open(rd / "ledger.csv")))
    assert len(ledger) == len(t["ledger"])
    for row in ledger:
        fm = math.fsum(float(f["mass_kg"]) for f in fines if f["event"] == row["event"])
        assert fm == pytest.approx(float(row["fines_mass_kg"]), rel=1e-9, abs=1e-12)
