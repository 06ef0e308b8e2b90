"""The rockfall's defaults in real YADE: break when the strength is reached, follow the pieces to rest,
account for every joule (issue 24).

A tiny rockfall that breaks (limestone D = 0.3 m, h = 20 m, seed 1, pieces down to 0.1 m, a bed of
D/4 spheres 2 D wide and 0.5 D deep) at the defaults: the block breaks during its loading and
every breakage is checked one step later (none is made by the run's end); the run ends by physics
(every piece at rest, in the bed or having run out beyond it); the pieces come to rest away from
where the block first touched; every replacement passes the energy check, potential energy
included; the run's energy budget closes. The same scene with the time guard doubled writes the
same tables byte for byte; with a guard shorter than the run it is recorded "cut".

The checks are shown to fail on the model they replace: under the old defaults (one event per
impact, evaluated when it ends, and the run ended once nothing could break any more) the same
block breaks at the run's last step, its pieces never move, and it is what these checks flag.
"""
import json
import shutil

import pandas as pd
import pytest

from workflows.analysis.fate import fate_row
from workflows.run.rundir import read_run_json
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

pytestmark = pytest.mark.yade
if shutil.which("yade") is None:  # pragma: no cover
    pytest.fail("yade is not installed: run bash .ci/setup", pytrace=False)

SCENE = dict(breakage_enabled=True, min_fragment_size_m=0.1, bed_size_ratio=4.0, bed_extent_factor=2.0,
             bed_depth_factor=0.5, bed_base_depth_factor=0.0, vtk_frames=4)
#: the defaults before: the whole impact one event, its t10 beyond the strength, the run ended once nothing can break
OLD = dict(event_rule="impact", t10_rule="beyond_strength", end_criterion="impact_over")


def _run(tmp, name, **kw):
    spec = RockfallSpec("limestone", 0.3, 20.0, 1, **{**SCENE, **kw})
    res = run_scene(spec, tmp / name, timeout_s=900)
    assert res.status in ("completed", "cut"), (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return res


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("strength")
    base = _run(tmp, "default")
    guard = float(json.loads((base.run_dir / "params.json").read_text())["max_time_s"])
    return {"default": base, "guard_x2": _run(tmp, "guard_x2", max_time_s=2 * guard),
            "old": _run(tmp, "old", **OLD), "short_guard": _run(tmp, "short", max_time_s=0.05)}


def test_the_block_breaks_during_the_run_and_the_run_ends_by_physics(runs):
    d = runs["default"].run_dir
    info = read_run_json(d)
    assert runs["default"].status == "completed" and info["summary"]["end_reason"] == "rest", info["summary"]
    led = pd.read_csv(d / "ledger.csv")
    assert len(led) >= 1 and led["generation"].iloc[0] == 0
    assert (led["checked_after_step"] == 1).all()                  # no breakage made by the run's end
    assert (info["steps"] - led["step"]).min() > 100              # the pieces are simulated after it
    row = fate_row(d, 0.3, "completed")
    assert row["breakages_at_run_end"] == 0 and row["n_moving_at_end"] == 0
    frag = pd.read_csv(d / "fragments.csv")
    assert set(frag["state"]) <= {"rest", "run_out"}
    assert row["median_travel_D"] >= 1.0, row                      # the pieces went somewhere


def test_the_old_defaults_fail_these_checks(runs):
    """The same block under the defaults this replaces: it breaks when its impact ends, into a piece of a
    coarse t10, and the run ends a few hundred steps later (nothing can break any more): the piece is
    still moving, where its cell was. The checks above refuse that run."""
    d = runs["old"].run_dir
    led = pd.read_csv(d / "ledger.csv")
    row = fate_row(d, 0.3, "completed")
    assert len(led) >= 1 and read_run_json(d)["summary"]["end_reason"] == "impact_over"
    assert read_run_json(d)["steps"] - led["step"].max() < 500
    assert row["n_moving_at_end"] >= 1 and row["median_travel_D"] < 1.0


def test_every_replacement_passes_the_energy_check_and_the_budget_closes(runs):
    d = runs["default"].run_dir
    led = pd.read_csv(d / "ledger.csv")
    assert (led["energy_ok"] == 1).all()
    scale = led["parent_kinetic_j"] + led["parent_elastic_j"]
    assert (led["energy_change_j"] <= 0.01 * scale).all()
    # the potential energy of parent and pieces is in every row
    assert (led["parent_potential_j"] > 0).all() and (led["fragments_potential_j"] >= 0).all()
    b = read_run_json(d)["summary"]["energy_budget"]
    parts = ("kinetic_j", "elastic_j", "left_bed_j", "contact_losses_j", "work_on_ground_j", "fracture_work_j",
             "fines_kinetic_j", "sleep_losses_j", "potential_change_j")
    assert abs(b["residual_j"]) <= 0.03 * b["initial_kinetic_j"], b
    # each part measured on its own: leaving out the largest (what the bed took) breaks the balance
    assert abs(b["residual_j"] + b["work_on_ground_j"]) > 0.1 * b["initial_kinetic_j"]
    assert sum(b[k] for k in parts) + b["residual_j"] == pytest.approx(b["initial_kinetic_j"], rel=1e-9)


def test_doubling_the_time_guard_changes_no_table(runs):
    a, b = runs["default"].run_dir, runs["guard_x2"].run_dir
    assert read_run_json(b)["summary"]["end_reason"] == "rest"
    for name in ("fragments.csv", "ledger.csv", "events.csv", "fines.csv", "families.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_a_run_the_guard_stops_is_cut_and_no_fit_uses_it(runs, tmp_path):
    res = runs["short_guard"]
    assert res.status == "cut" and read_run_json(res.run_dir)["status"] == "cut"
    assert json.loads((res.run_dir / "completed.json").read_text())["cut"] is True
    from workflows.analysis.analyze import tabulate
    out = tabulate([runs["default"].run_dir, res.run_dir], tmp_path / "an", figures=False)
    assert sorted(out.breakage["status"]) == ["completed", "cut"]
    assert out.fits["n_cut"] == 1 and out.fits["n_runs"] == 1


def test_the_budget_through_the_run_ends_at_the_run_s_budget(runs, tmp_path):
    """workflows/analysis/budget_series.py sums the same parts record by record: it starts at a zero
    residual and its last record's residual is the end-of-run budget's (the spin of pieces that left
    the bed, which the series leaves out, aside); the figure of it is drawn."""
    from workflows.present.budget_series_figure import draw_budget_series, read_series

    d = runs["default"].run_dir
    s = read_series(d)
    b = read_run_json(d)["summary"]["energy_budget"]
    frag = pd.read_csv(d / "fragments.csv")
    gone = frag["exit_time_s"].notna().sum() if "exit_time_s" in frag else 0
    assert s["residual_j"].iloc[0] == 0.0 and len(s) == len(pd.read_csv(d / "energy.csv"))
    tol = 1e-9 if not gone else 0.01     # a piece that left took its spin too
    assert s["residual_j"].iloc[-1] == pytest.approx(b["residual_j"], abs=tol * b["initial_kinetic_j"]), (gone, b)
    assert s["fracture_work_j"].iloc[-1] == pytest.approx(b["fracture_work_j"], rel=1e-9)
    png, svg = draw_budget_series(s, tmp_path / "energy_over_time")
    assert png.stat().st_size > 10_000 and svg.is_file()
