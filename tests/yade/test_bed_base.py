"""A bed on a coarser base, settled in real YADE: both layers are there, the bed's grains on top of the
base's, to the depth asked; a one-layer bed keeps its cache key (the shipped beds still match)."""
import numpy as np

from breakage_plugin import load_material
from workflows.run.bedcache import SHIPPED, bed_key, reference_bed, shipped_dir
from workflows.run.runner import run_scene
from workflows.scene.specs import RockfallSpec

# D/4 grains 0.5 D deep on a base of D/2 grains 1 D deep (two grains), 2 D wide: about 90 + 40 spheres
LAYERED = dict(bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=1.0,
               bed_base_grain_factor=2.0, max_time_s=0.002, end_criterion="max_time")


def test_one_layer_bed_keeps_its_shipped_key():
    m = load_material("limestone").to_dict()
    ratio, extent, depth, base = next(r for r in SHIPPED if r[3] == 0.0)
    spec = RockfallSpec("limestone", 0.5, 10.0, bed_size_ratio=ratio, bed_extent_factor=extent, bed_depth_factor=depth,
                        bed_base_depth_factor=base)
    assert "base_d_m" not in spec.bed_params()
    assert (shipped_dir() / f"{bed_key(reference_bed(spec.bed_params()), m)}.npz").is_file()
    based = spec.replace(bed_base_depth_factor=1.0)
    assert bed_key(reference_bed(based.bed_params()), m) != bed_key(reference_bed(spec.bed_params()), m)


def test_layered_bed_settles_both_layers(tmp_path):
    spec = RockfallSpec("limestone", 0.4, 2.0, 1, **LAYERED)
    res = run_scene(spec, tmp_path / "run", timeout_s=600, bed_cache_dir=tmp_path / "beds")
    assert res.status == "completed", (res.message, (res.run_dir / "log.txt").read_text()[-3000:])
    with np.load(res.run_dir / "bed.npz") as z:
        x, y, zc, r = np.array(z["xyzr"]).T
    D = spec.block_size_m
    fine, coarse = r < 0.75 * D / 4, r >= 0.75 * D / 4   # radii D/8 and D/4, +-10 %
    assert coarse.sum() >= 4, (fine.sum(), coarse.sum())
    # the base's grains below, the bed's on them (without the landing wait of yade_scripts/bed.py the
    # bed's cloud is trimmed away while it still falls, and only the base is left)
    base_m = spec.bed_base_depth_factor * D
    assert np.median(zc[coarse]) < base_m < np.median(zc[fine]), (np.median(zc[coarse]), np.median(zc[fine]))
    assert np.mean(zc[fine] < 0.5 * base_m) < 0.1     # few of the bed's grains fell through the base
    # the base settles and is trimmed at its depth before the bed's cloud falls on it, so the bed keeps its
    # depth: both clouds settled at once left base centres up to 1.26 D and 32 of the bed's grains here
    assert zc[coarse].max() <= base_m, zc[coarse].max()
    assert fine.sum() >= 80, fine.sum()     # 110 (a one-layer bed 0.5 D deep of this extent: about 94)
    top = (zc + r).max()
    assert 1.2 * D <= top <= 1.5 * D + 0.05 * D / 4, top   # trimmed at 1 D + 0.5 D (stiffening lifts it a little)
