"""sample_fragment_volumes: exact closure, sizes, the progeny curve in the mean, special cases."""
import dataclasses
import math

import numpy as np
import pytest

from breakage_plugin.materials import load_material
from breakage_plugin.progeny import progeny_passing
from breakage_plugin.sampling import FragmentSample, equivalent_diameter, sample_fragment_volumes, sphere_volume

LITHOLOGIES = ("hs_sandstone", "limestone", "ls_sandstone")
V1 = math.pi / 6.0  # volume of a 1 m sphere: d_parent = 1 m, so sizes read as d / d_parent


def _check_sample(s, v, min_size):
    assert isinstance(s, FragmentSample)
    assert abs(s.total_volume_m3 - v) / v < 1e-12
    assert abs(math.fsum(s.volumes_m3.tolist()) + s.fines_volume_m3 - v) / v < 1e-12
    assert s.fines_volume_m3 >= 0.0
    assert s.volumes_m3.ndim == 1 and s.n_fragments == s.volumes_m3.size
    assert np.all(s.volumes_m3 > 0)
    assert np.all(np.diff(s.volumes_m3) <= 0)  # sorted descending
    assert np.all(equivalent_diameter(s.volumes_m3) >= min_size)
    assert np.all(s.fines_class_volume_m3 >= 0)
    assert math.fsum(s.fines_class_volume_m3.tolist()) == pytest.approx(s.fines_volume_m3, rel=1e-12, abs=1e-300)
    assert s.fines_class_upper_m[0] == min_size
    assert np.all(np.diff(s.fines_class_upper_m) < 0)


def test_helpers_by_hand():
    # sphere of d = 2 m: V = pi * 8 / 6 = 4.18879 m^3, and back
    assert sphere_volume(2.0) == pytest.approx(4.1887902, rel=1e-7)
    assert equivalent_diameter(4.1887902047863905) == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("name", LITHOLOGIES)
def test_closure_many_cases(name):
    a = load_material(name).t10_max
    rng = np.random.default_rng(12345)
    for v in (1e-6, V1, 30.0):
        d = float(equivalent_diameter(v))
        for t in (0.0, 1e-3, 0.05, 0.2, a, 1.0):
            for rel_min in (2.0, 1.0, 0.9, 0.3, 0.1, 0.03):
                for _ in range(3):
                    s = sample_fragment_volumes(v, t, name, rel_min * d, rng)
                    _check_sample(s, v, rel_min * d)


def test_closure_random_cases():
    # 150 random (volume, t10, min size) cases over wide ranges, one lithology each
    rng = np.random.default_rng(2024)
    for k in range(150):
        name = LITHOLOGIES[k % 3]
        v = 10.0 ** rng.uniform(-9, 3)
        t = 0.0 if k % 25 == 0 else rng.uniform(0.0, 1.0)
        min_size = float(equivalent_diameter(v)) * 10.0 ** rng.uniform(-1.3, 0.3)
        try:
            s = sample_fragment_volumes(v, t, name, min_size, rng)
        except ValueError as exc:  # only the documented refusal of too many fragments
            assert "max_fragments" in str(exc)
            continue
        _check_sample(s, v, min_size)


def test_no_breakage_gives_the_parent():
    s = sample_fragment_volumes(0.7, 0.0, "limestone", 0.01, np.random.default_rng(0))
    assert s.n_fragments == 1 and s.volumes_m3[0] == 0.7 and s.fines_volume_m3 == 0.0
    assert np.all(s.fines_class_volume_m3 == 0.0)


def test_parent_below_min_size_is_all_fines():
    # d_parent = 1 m < min size 1.5 m
    s = sample_fragment_volumes(V1, 0.3, "limestone", 1.5, np.random.default_rng(0))
    assert s.n_fragments == 0 and s.fines_volume_m3 == V1
    _check_sample(s, V1, 1.5)
    # unbroken but smaller than min size: all fines, in the class holding d = 1 m, (0.75, 1.5]
    s = sample_fragment_volumes(V1, 0.0, "limestone", 1.5, np.random.default_rng(0))
    assert s.n_fragments == 0 and s.fines_class_volume_m3[0] == V1


def test_fines_classes_follow_the_curve():
    # with fines classes of ratio 2 below min = 0.05 m: class j holds (0.05/2^(j+1), 0.05/2^j];
    # its share of the fines is [F(0.05/2^j) - F(0.05/2^(j+1))] / F(0.05) (d_parent = 1 m)
    s = sample_fragment_volumes(V1, 0.4, "limestone", 0.05, np.random.default_rng(3))
    upper = 0.05 / 2.0 ** np.arange(12)
    np.testing.assert_allclose(s.fines_class_upper_m, upper, rtol=1e-15)
    f = progeny_passing(np.append(upper, 0.0), 0.4, "limestone")
    share = (f[:-1] - f[1:]) / f[0]
    np.testing.assert_allclose(s.fines_class_volume_m3 / s.fines_volume_m3, share, rtol=1e-9, atol=1e-15)


def test_reproducible_with_a_generator():
    a = sample_fragment_volumes(V1, 0.3, "hs_sandstone", 0.02, np.random.default_rng(7))
    b = sample_fragment_volumes(V1, 0.3, "hs_sandstone", 0.02, np.random.default_rng(7))
    c = sample_fragment_volumes(V1, 0.3, "hs_sandstone", 0.02, np.random.default_rng(8))
    np.testing.assert_array_equal(a.volumes_m3, b.volumes_m3)
    assert a.fines_volume_m3 == b.fines_volume_m3
    assert a.volumes_m3.shape != c.volumes_m3.shape or np.any(a.volumes_m3 != c.volumes_m3)


def _mean_passing(name, t, min_size, n_seeds):
    """Mean over seeds of the sampled cumulative volume fraction passing the bin edges, and the curve."""
    edges = np.unique(np.clip([min_size, 1 / 75, 1 / 50, 1 / 25, 0.1, 0.25, 0.5, 1 / 1.5, 1 / 1.2, 1.0],
                              min_size, 1.0))
    sampled = []
    for seed in range(n_seeds):
        s = sample_fragment_volumes(V1, t, name, min_size, np.random.default_rng(seed))
        h, _ = np.histogram(s.sizes_m, bins=edges, weights=s.volumes_m3 / V1)
        sampled.append(np.concatenate(([s.fines_volume_m3 / V1], s.fines_volume_m3 / V1 + np.cumsum(h))))
    sampled = np.array(sampled)
    se = sampled.std(axis=0) / math.sqrt(n_seeds)
    return sampled.mean(axis=0), se, progeny_passing(edges, t, name)


@pytest.mark.parametrize("name", LITHOLOGIES)
def test_mass_follows_the_curve(name):
    # class masses of the sampled fragments (mean of 150 draws) against F at d/75 ... d/1.2, d
    # and the fines (F at the min size d/20). With 4000 draws the deviation is within noise
    # (<= 0.007) for t10 = 0.05 .. A (docs/breakage-model.md); allow 0.007 plus 4 standard errors.
    for t in (0.2, load_material(name).t10_max):
        mean, se, curve = _mean_passing(name, t, 0.05, 150)
        assert np.all(np.abs(mean - curve) < 0.007 + 4 * se), (t, mean - curve, se)
        assert abs(mean[0] - curve[0]) < 0.03 * curve[0] + 4 * se[0]  # fines, relative


def test_known_deviation_at_low_t10():
    # ls_sandstone at t10 = 0.01: F(d/1.2) = 0.37, F(d/1.5) = 0.11, i.e. about 0.6 of the parent in
    # fragments of 0.58 to 1 parent volume: at most one fits, and the sampled mean passing d/1.5
    # exceeds the curve by 0.03 (measured with 4000 draws, docs). Pin it so a change is noticed.
    mean, se, curve = _mean_passing("ls_sandstone", 0.01, 0.05, 300)
    dev = np.max(np.abs(mean - curve))
    assert 0.01 < dev < 0.05, (mean - curve, se)


def test_single_fragment_regime():
    # min size 0.9 d_parent: at most one fragment fits (two would exceed the parent);
    # on average the fragment volume follows the curve: V * (1 - F(0.9))
    t = 0.2
    target = V1 * (1.0 - progeny_passing(0.9, t, "limestone"))
    vols = []
    for seed in range(300):
        s = sample_fragment_volumes(V1, t, "limestone", 0.9, np.random.default_rng(seed))
        assert s.n_fragments <= 1
        _check_sample(s, V1, 0.9)
        vols.append(s.volumes_m3.sum())
    vols = np.array(vols)
    assert 0 < np.count_nonzero(vols) < vols.size  # both outcomes occur
    assert vols.mean() == pytest.approx(target, abs=4 * vols.std() / math.sqrt(vols.size))


def test_immutable():
    s = sample_fragment_volumes(V1, 0.3, "limestone", 0.1, np.random.default_rng(0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.fines_volume_m3 = 0.0
    with pytest.raises(ValueError):
        s.volumes_m3[0] = 1.0
    d = s.to_dict()
    assert d["volumes_m3"] == s.volumes_m3.tolist() and d["t10"] == 0.3


def test_too_many_fragments_is_refused():
    with pytest.raises(ValueError, match=r"min_size_m = 0\.0001"):
        sample_fragment_volumes(V1, 0.5, "limestone", 1e-4, np.random.default_rng(0))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(parent_volume_m3=0.0), r"parent_volume_m3 must be finite and > 0, got 0\.0"),
        (dict(parent_volume_m3=-1.0), "parent_volume_m3"),
        (dict(parent_volume_m3=float("nan")), "parent_volume_m3"),
        (dict(t10=1.5), r"t10 .*1\.5"),
        (dict(t10=-0.1), "t10"),
        (dict(t10=float("nan")), "t10"),
        (dict(min_size_m=0.0), "min_size_m"),
        (dict(min_size_m=float("inf")), "min_size_m"),
        (dict(rng=42), "rng"),
        (dict(rng=np.random.RandomState(0)), "rng"),
        (dict(material="steel"), "steel"),
        (dict(class_ratio=1.0), "class_ratio"),
    ],
)
def test_bad_input(kwargs, match):
    args = dict(parent_volume_m3=1.0, t10=0.2, material="limestone", min_size_m=0.1,
                rng=np.random.default_rng(0))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        sample_fragment_volumes(**args)
