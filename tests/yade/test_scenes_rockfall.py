"""A tiny rockfall in real YADE: it completes, the block loses its energy into the bed,
and the settled bed is cached and reused."""
import json
import math

import numpy as np
import pandas as pd
import pytest

from workflows.run.rundir import read_run_json
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec


# the energy the block loses over a fixed 20 ms (the "max_time" end: with "impact_over" an elastic
# run ends once the block has left the bed, yade_scripts/run_end.py)
TINY = dict(bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0, max_time_s=0.02, end_criterion="max_time")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("beds")


@pytest.fixture(scope="module")
def run(tmp_path_factory, cache):
    spec = RockfallSpec("limestone", 0.2, 2.0, 1, **TINY)
    res = run_scene(spec, tmp_path_factory.mktemp("rf") / "run", timeout_s=300, bed_cache_dir=cache)
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    return spec, res


def test_rockfall_completes_with_outputs(run):
    spec, res = run
    d = res.run_dir
    for name in ("params.json", "scene.py", "log.txt", "run.json", "fragments.csv", "energy.csv", "completed.json",
                 "bed.npz", "vtk/rocks.pvd", "vtk/spheres.pvd"):
        assert (d / name).exists(), name
    params = json.loads((d / "params.json").read_text())
    assert params["impact_velocity_m_per_s"] == pytest.approx(math.sqrt(2 * 9.81 * 2.0))
    frag = pd.read_csv(d / "fragments.csv")
    assert len(frag) == 1 and frag.d_eq_m[0] == pytest.approx(0.2, rel=1e-9)
    assert read_run_json(d)["bed"]["n_spheres"] > 50


def test_block_loses_its_energy_into_the_bed(run):
    spec, res = run
    e = pd.read_csv(res.run_dir / "energy.csv")
    ke0 = e.ke_rock_j.iloc[0]
    assert ke0 == pytest.approx(0.5 * 2710 * math.pi / 6 * 0.2 ** 3 * 2 * 9.81 * 2.0, rel=1e-3)
    assert e.ke_rock_j.iloc[-1] < 0.3 * ke0                 # most of it is gone ...
    assert e.ke_bed_j.max() > 0.01 * ke0                     # ... through the bed, which moved
    assert e.dashpot_dissipated_j.iloc[-1] + e.get("yade_plastDissip", 0).iloc[-1] > 0.0
    assert res.info["summary"]["block_descent_m"] > 0.0


def test_bed_is_settled_once_and_reused(run, cache, tmp_path):
    spec, res = run
    entries = [p for p in cache.iterdir() if p.is_dir()]
    assert len(entries) == 1 and (entries[0] / "bed.npz").is_file()
    mtime = (entries[0] / "bed.npz").stat().st_mtime_ns
    other = run_scene(spec.replace(seed=2, max_time_s=0.002), tmp_path / "r2", timeout_s=300, bed_cache_dir=cache)
    assert other.status == "completed", other.message
    assert (entries[0] / "bed.npz").stat().st_mtime_ns == mtime
    assert (tmp_path / "r2" / "bed.npz").read_bytes() == (res.run_dir / "bed.npz").read_bytes()
    # a bigger block with the same ratios reuses the same (reference) bed, scaled
    big = run_scene(spec.replace(block_size_m=0.3, max_time_s=0.002), tmp_path / "r3", timeout_s=300,
                    bed_cache_dir=cache)
    assert big.status == "completed", big.message
    assert [p for p in cache.iterdir() if p.is_dir()] == entries
    with np.load(res.run_dir / "bed.npz") as a, np.load(tmp_path / "r3" / "bed.npz") as b:
        np.testing.assert_allclose(b["xyzr"], 1.5 * a["xyzr"], rtol=1e-12)


@pytest.mark.parametrize("field, value", [("block_size_m", 0.0), ("block_size_m", -1.0), ("height_m", -1.0),
                                          ("height_m", float("nan")), ("lithology", "basalt")])
def test_bad_rockfall_input_refused_before_yade(field, value, tmp_path):
    spec = RockfallSpec(**{**dict(lithology="limestone", block_size_m=0.2, height_m=2.0, seed=1), field: value})
    with pytest.raises(ValueError, match=field):
        run_scene(spec, tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_far_field_fixed_variant_runs_on_the_same_bed(run, cache, tmp_path):
    spec, res = run
    fixed = spec.replace(bed_far_field="fixed", bed_free_zone_factor=1.0, max_time_s=0.004)
    out = run_scene(fixed, tmp_path / "f", timeout_s=300, bed_cache_dir=cache)
    assert out.status == "completed", out.message
    assert len([p for p in cache.iterdir() if p.is_dir()]) == 1      # the far field is a scene choice, not a new bed
    e = pd.read_csv(tmp_path / "f" / "energy.csv")
    assert e.ke_rock_j.iloc[-1] < e.ke_rock_j.iloc[0]
