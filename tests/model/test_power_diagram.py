"""All power cells from one lifted 4-D hull equal the per-cell construction, and tile the parent."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from breakage_plugin.fragmentation import _sample_local
from breakage_plugin.laguerre import _Parent, _power_cells
from breakage_plugin.power_diagram import initial_mirrors, power_cells


def _parent(seed):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(40, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    p *= rng.uniform(0.7, 1.3, (40, 1))
    return _Parent.from_vertices(p[ConvexHull(p).vertices]), rng


def _areas(d, i):
    return dict(zip(d.neighbours[i].tolist(), d.areas[i])) if d.areas[i] is not None else {}


@pytest.mark.parametrize("seed, n, wscale", [(0, 10, 0.0), (1, 60, 0.002), (2, 121, 0.0), (3, 30, 0.004)])
def test_lifted_cells_equal_the_per_cell_cells(seed, n, wscale):
    parent, rng = _parent(seed)
    x = _sample_local(parent, n, rng)
    w = rng.normal(size=n) * wscale
    ref = _power_cells(parent, x, w, want_areas=True)
    got, mirrors = power_cells(parent, x, w)
    assert got.volumes.sum() == pytest.approx(parent.volume, rel=1e-12)       # the cells tile the parent
    assert np.allclose(got.volumes, ref.volumes, rtol=0, atol=1e-13 * parent.volume)
    ok = ref.volumes > 0
    assert np.allclose(got.centroids[ok], ref.centroids[ok], atol=1e-12)
    for i in range(n):
        a, b = _areas(got, i), _areas(ref, i)
        for j in set(a) | set(b):
            assert a.get(j, 0.0) == pytest.approx(b.get(j, 0.0), abs=1e-12)
        if got.vertices[i] is not None:      # every vertex of a cell lies in the parent
            v = got.vertices[i]
            assert (v @ parent.halfspaces[:, :3].T + parent.halfspaces[:, 3]).max() < 1e-9
    again, _ = power_cells(parent, x, w, mirrors=mirrors)     # the returned mirrors start the next call
    assert np.allclose(again.volumes, got.volumes, rtol=0, atol=1e-14)


def test_hidden_generator_has_no_cell_and_loses_no_volume():
    parent, rng = _parent(5)
    x = _sample_local(parent, 12, rng)
    w = np.zeros(12)
    w[3] = -10.0          # far below its neighbours in power: owns nothing
    got, _ = power_cells(parent, x, w)
    assert got.vertices[3] is None and got.volumes[3] == 0.0
    assert got.volumes.sum() == pytest.approx(parent.volume, rel=1e-12)


def test_min_volume_rejects_a_too_small_cell():
    parent, rng = _parent(6)
    x = _sample_local(parent, 20, rng)
    d, mirrors = power_cells(parent, x, np.zeros(20), min_volume=parent.volume)   # no cell holds all of it
    assert d is None and mirrors


def test_initial_mirrors_are_pairs_of_a_generator_and_a_facet():
    parent, rng = _parent(7)
    x = _sample_local(parent, 15, rng)
    m = initial_mirrors(parent, x)
    assert m and all(0 <= i < 15 and 0 <= f < parent.halfspaces.shape[0] for i, f in m)
