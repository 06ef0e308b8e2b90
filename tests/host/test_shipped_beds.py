"""The settled beds shipped in data/beds: every default and quick-study bed is there for the
current settling code and materials, and a fresh cache takes it from there without YADE."""
import json

import numpy as np
import pytest

from breakage_plugin import known_materials, load_material
from workflows.run.bedcache import SHIPPED, bed_key, ensure_bed, reference_bed, shipped_dir, shipped_spec


def _ref(lith, *ratios):
    p = shipped_spec(lith, ratios).to_params()
    return reference_bed(p["bed"]), load_material(lith).to_dict()


@pytest.mark.parametrize("lith", known_materials("rock"))
@pytest.mark.parametrize("ratios", SHIPPED)
def test_default_and_quick_beds_are_shipped_for_the_current_code(lith, ratios):
    bed, mat = _ref(lith, *ratios)
    key = bed_key(bed, mat)
    f = shipped_dir() / f"{key}.npz"
    assert f.is_file(), (f"{f.name} missing: the settling code or a material changed; re-ship the beds "
                         "(data/beds/README.md)")
    meta = json.loads(f.with_suffix(".json").read_text())
    assert meta["bed"] == bed and meta["lithology"] == lith
    if ratios[3:4] and ratios[3]:     # a base asked for: the json says which grain it resolved to (1: one layer)
        assert meta["ratios"]["bed_base_grain_factor"] == bed.get("base_d_m", bed["d_m"]) / bed["d_m"], meta["ratios"]
    with np.load(f) as z:
        xyzr = z["xyzr"]
    assert xyzr.shape == (meta["n_spheres"], 4)
    fine = xyzr[:, 3] < 0.375 * bed.get("base_d_m", 2 * bed["d_m"])   # radii: a coarser base's grains are twice the bed's
    assert np.allclose(xyzr[fine, 3].mean(), bed["d_m"] / 2, rtol=0.05)
    if "base_d_m" in bed:   # the base's grains below the bed's
        assert np.allclose(xyzr[~fine, 3].mean(), bed["base_d_m"] / 2, rtol=0.05)
        assert np.median(xyzr[~fine, 2]) < bed["base_depth_m"] < np.median(xyzr[fine, 2])
    else:
        assert fine.all()
    assert (xyzr[:, 2] + xyzr[:, 3]).max() <= (bed["depth_m"] + bed.get("base_depth_m", 0.0)) * 1.01


def test_fresh_cache_takes_the_shipped_bed_without_settling(tmp_path):
    bed, mat = _ref("limestone", *SHIPPED[0])
    msgs = []
    path = ensure_bed(bed, mat, cache_dir=tmp_path, yade_cmd="/nonexistent/yade", progress=msgs.append)
    assert path.is_file() and "shipped" in msgs[0]
    with np.load(path) as a, np.load(shipped_dir() / f"{bed_key(bed, mat)}.npz") as b:
        assert np.array_equal(a["xyzr"], b["xyzr"])
    assert json.loads((path.parent / "bed.npz.json").read_text())["source"].startswith("shipped")
