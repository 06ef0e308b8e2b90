"""Drop-weight scene in real YADE: run directory, ball rebound, energy balance,
restitution per lithology, determinism, re-run skipping, bad input."""
import json

import pandas as pd
import pytest

from breakage_plugin import load_material
from workflows.run.rundir import is_completed, read_run_json
from workflows.run.runner import run_scene
from workflows.scene.specs import DropWeightSpec


def _energy_total(e: pd.DataFrame) -> pd.Series:
    """Kinetic + potential + stored elastic + dissipated (dashpot, friction) energy (J)."""
    return (e.ke_rock_j + e.ke_impactor_j + e.pe_rock_j + e.pe_impactor_j + e.elastic_rock_contacts_j
            + e.dashpot_dissipated_j + e.get("yade_plastDissip", 0.0) + e.poly_friction_dissipated_j)


@pytest.fixture(scope="module")
def ball_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dw") / "run"
    spec = DropWeightSpec("limestone", 0.02, 2.5, 1, particle_shape="cube")
    res = run_scene(spec, out, timeout_s=300)
    assert res.status == "completed", (res.message, (out / "log.txt").read_text()[-3000:])
    return spec, res


def test_run_directory_is_complete(ball_run):
    spec, res = ball_run
    d = res.run_dir
    for name in ("params.json", "scene.py", "log.txt", "run.json", "fragments.csv", "energy.csv", "completed.json",
                 "vtk/rocks.pvd", "vtk/spheres.pvd"):
        assert (d / name).exists(), name
    info = read_run_json(d)
    assert info["status"] == "completed" and info["exit_code"] == 0 and info["seed"] == 1
    assert info["steps"] > 0 and info["sim_time_s"] > 0 and info["wall_s"] > 0
    assert info["yade_version"] == "2023.02a" and info["numpy_version_in_yade"].startswith("1.")
    assert info["threads"] == 1 and info["threads_in_yade"] == 1 and info["git_commit"]
    params = json.loads((d / "params.json").read_text())
    assert params["material"] == load_material("limestone").to_dict() and params["breakage"]["enabled"] is False
    frag = pd.read_csv(d / "fragments.csv")
    assert list(frag.columns) == ["id", "parent_id", "generation", "volume_m3", "mass_kg", "d_eq_m", "x_m", "y_m",
                                  "z_m", "vx_m_per_s", "vy_m_per_s", "vz_m_per_s", "speed_m_per_s", "state",
                                  "travel_m", "exit_time_s", "exit_x_m", "exit_y_m", "exit_z_m", "exit_speed_m_per_s"]
    assert len(frag) == 1 and frag.parent_id[0] == -1 and frag.generation[0] == 0
    assert frag.d_eq_m[0] == pytest.approx(0.02, rel=1e-9)
    assert frag.mass_kg[0] == pytest.approx(2710.0 * frag.volume_m3[0], rel=1e-12)
    pvd = (d / "vtk" / "rocks.pvd").read_text()
    assert pvd.count("<DataSet") >= 2 and 'timestep="0.0"' in pvd


def test_ball_rebounds_and_energy_balances(ball_run):
    spec, res = ball_run
    s = res.info["summary"]
    assert s["end_reason"] == "separated"
    assert 0.0 < s["rebound_ratio"] < 1.0                  # up again, slower than it came
    e = pd.read_csv(res.run_dir / "energy.csv")
    tot = _energy_total(e)
    ke0 = e.ke_impactor_j.iloc[0]
    assert ke0 == pytest.approx(0.5 * 7850 * 3.14159265 / 6 * 0.088 ** 3 * 2.5 ** 2, rel=1e-4)
    assert e.dashpot_dissipated_j.iloc[-1] > 0.0
    assert abs(tot.iloc[-1] - tot.iloc[0]) < 0.03 * ke0    # closure at the end within 3% of the impact energy


@pytest.mark.parametrize("lithology", ["hs_sandstone", "limestone", "ls_sandstone"])
def test_restitution_of_a_cube_dropped_flat_matches_table_2(lithology, tmp_path):
    spec = DropWeightSpec(lithology, 0.02, 2.0, 1, impactor="none", particle_shape="cube")
    res = run_scene(spec, tmp_path / "r", timeout_s=300)
    assert res.status == "completed", res.message
    e_table = load_material(lithology).restitution
    e_measured = res.info["summary"]["rebound_ratio"]
    assert e_measured == pytest.approx(e_table, rel=0.15), (lithology, e_measured, e_table)


def test_same_seed_same_fragments_and_rerun_skips(tmp_path):
    spec = DropWeightSpec("ls_sandstone", 0.015, 1.5, 7, impactor="none")
    a = run_scene(spec, tmp_path / "a", timeout_s=300)
    b = run_scene(spec, tmp_path / "b", timeout_s=300)
    assert a.status == b.status == "completed"
    # same seed -> the same bytes (docs/scenes.md, "Repeatability")
    for name in ("fragments.csv", "energy.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    fa = pd.read_csv(tmp_path / "a" / "fragments.csv")
    c = run_scene(spec.replace(seed=8), tmp_path / "c", timeout_s=300)
    fc = pd.read_csv(tmp_path / "c" / "fragments.csv")
    assert abs(fc.vx_m_per_s[0] - fa.vx_m_per_s[0]) > 1e-3 or abs(fc.z_m[0] - fa.z_m[0]) > 1e-6
    mtime = (tmp_path / "a" / "run.json").stat().st_mtime_ns
    again = run_scene(spec, tmp_path / "a")
    assert again.status == "skipped" and (tmp_path / "a" / "run.json").stat().st_mtime_ns == mtime
    with pytest.raises(ValueError, match="different inputs"):
        run_scene(spec.replace(seed=9), tmp_path / "a")
    forced = run_scene(spec, tmp_path / "a", force=True, timeout_s=300)
    assert forced.status == "completed"


def test_bad_input_is_refused_before_yade_starts(tmp_path):
    for spec, name in ((DropWeightSpec("granite", 0.02, 2.5, 1), "lithology"),
                       (DropWeightSpec("limestone", 0.02, 30.0, 1), "velocity_m_per_s"),
                       (DropWeightSpec("limestone", float("nan"), 2.0, 1), "particle_size_m")):
        with pytest.raises(ValueError, match=name):
            run_scene(spec, tmp_path / name)
        assert not (tmp_path / name).exists()


def test_killed_run_is_recorded_as_failed(tmp_path):
    spec = DropWeightSpec("limestone", 0.02, 1.0, 1, impactor="none", particle_shape="cube", max_time_s=10.0,
                          post_separation_steps=10 ** 9)
    res = run_scene(spec, tmp_path / "k", timeout_s=8)
    assert res.status == "failed" and "timed out" in res.message, res.message
    info = read_run_json(tmp_path / "k")
    assert info["status"] == "failed" and not is_completed(tmp_path / "k")
    assert (tmp_path / "k" / "log.txt").stat().st_size > 0


def test_guard_stops_the_run_as_failed_naming_the_check(tmp_path):
    spec = DropWeightSpec("limestone", 0.02, 2.5, 2, guard_speed_factor=1.01)
    res = run_scene(spec, tmp_path / "g", timeout_s=300)
    assert res.status == "failed" and "guard max_speed" in res.message, res.message
    assert (tmp_path / "g" / "failed.json").is_file() and not (tmp_path / "g" / "completed.json").exists()
    assert read_run_json(tmp_path / "g")["exit_code"] == 1
