"""breakage_plugin.fragmentation: power-cell fragments following target volumes, small ones near the contact."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.stats import spearmanr

from breakage_plugin.fragmentation import _merge_empty, fragment_polyhedron, sample_points_in_parent
from breakage_plugin.laguerre import laguerre_cells

CUBE = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)


def random_parent(rng, n_points=50, scale=1.0):
    """Convex hull of a randomly perturbed sphere of radius ~scale (m)."""
    p = rng.normal(size=(n_points, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    p *= scale * (1.0 + 0.25 * rng.random((n_points, 1)))
    return p[ConvexHull(p).vertices]


def heavy_tailed(rng, n, kind):
    if kind == "pareto":  # classical Pareto, x_min = 1, tail index 1.5: ratios max/min of a few hundred
        return 1.0 + rng.pareto(1.5, n)
    return rng.lognormal(0.0, 1.5, n)  # lognormal, sigma 1.5


def check_tiling(frag, v_parent):
    vols = np.array([ConvexHull(c).volume for c in frag.cells])  # recomputed independently of the routine
    np.testing.assert_allclose(vols, frag.volumes_m3, rtol=1e-9)
    assert abs(vols.sum() / v_parent - 1.0) < 1e-9
    assert abs(frag.target_volumes_m3.sum() / v_parent - 1.0) < 1e-12
    assert len(frag.cells) == len(frag.volumes_m3) == len(frag.seeds) == len(frag.weights)


CASES = [(0, 30, "pareto"), (1, 60, "lognormal"), (2, 40, "pareto"), (3, 25, "lognormal")]


@pytest.mark.parametrize("seed, n, kind", CASES)
def test_volumes_follow_targets_and_contact_bias(seed, n, kind):
    rng = np.random.default_rng(seed)
    parent = random_parent(rng, scale=0.8)
    v_parent = ConvexHull(parent).volume
    contact = parent[np.argmin(parent[:, 2])]  # the lowest vertex, where the block hits the ground
    targets = heavy_tailed(rng, n, kind)
    frag = fragment_polyhedron(parent, targets, contact, rng)
    check_tiling(frag, v_parent)
    assert frag.merged == []
    # the reported seeds and weights (m, m^2) reproduce the cells through the public laguerre_cells
    again = laguerre_cells(parent, frag.seeds, frag.weights)
    np.testing.assert_allclose([ConvexHull(c).volume for c in again], frag.volumes_m3, rtol=1e-9)
    rel = np.abs(frag.volumes_m3 - frag.target_volumes_m3) / frag.target_volumes_m3
    print(f"\nseed {seed} n {n} {kind}: median rel error {np.median(rel):.2e}, max {rel.max():.2e}, "
          f"{frag.iterations} Newton iterations")
    assert frag.median_rel_error == pytest.approx(np.median(rel)) and frag.max_rel_error == pytest.approx(rel.max())
    assert frag.median_rel_error < 0.05
    assert frag.converged and frag.max_rel_error <= 1e-2
    # the targets are the input volumes, rescaled to the parent, in the order of target_index
    np.testing.assert_allclose(frag.target_volumes_m3, targets[frag.target_index] * frag.target_scale, rtol=1e-12)
    assert sorted(frag.target_index) == list(range(n))
    # contact-point bias: cell volume grows with the distance of its centroid from the contact point
    cen = np.array([c.mean(axis=0) for c in frag.cells])
    rho = spearmanr(frag.volumes_m3, np.linalg.norm(cen - contact, axis=1))[0]
    print(f"  Spearman rho(volume, distance to contact) = {rho:.2f}")
    assert rho > 0.5


def test_reproducible_with_the_same_generator_seed():
    parent = random_parent(np.random.default_rng(7))
    targets = heavy_tailed(np.random.default_rng(8), 20, "pareto")
    a = fragment_polyhedron(parent, targets, parent[0], np.random.default_rng(42))
    b = fragment_polyhedron(parent, targets, parent[0], np.random.default_rng(42))
    c = fragment_polyhedron(parent, targets, parent[0], np.random.default_rng(43))
    np.testing.assert_array_equal(a.seeds, b.seeds)
    np.testing.assert_array_equal(a.volumes_m3, b.volumes_m3)
    assert not np.array_equal(a.seeds, c.seeds)


def test_to_dict_is_json_ready():
    import json

    frag = fragment_polyhedron(CUBE, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0], np.random.default_rng(0))
    d = json.loads(json.dumps(frag.to_dict()))
    assert len(d["cells"]) == 3 and d["target_index"] == [0, 1, 2]
    np.testing.assert_allclose(d["volumes_m3"], frag.volumes_m3)
    assert d["converged"] is True and d["merged"] == []


def test_targets_are_rescaled_to_the_parent_volume():
    # unit cube, targets summing to 2: every target is halved (target_scale = 1/2)
    frag = fragment_polyhedron(CUBE, [0.5, 1.5], [0.0, 0.0, 0.0], np.random.default_rng(0))
    assert frag.target_scale == pytest.approx(0.5)
    np.testing.assert_allclose(frag.target_volumes_m3, [0.25, 0.75])  # ascending, small one nearest the contact
    np.testing.assert_allclose(frag.volumes_m3, [0.25, 0.75], rtol=1e-3)
    assert list(frag.target_index) == [0, 1]
    check_tiling(frag, 1.0)


def test_single_fragment_is_the_parent():
    frag = fragment_polyhedron(CUBE * 2.0, [3.0], [0.0, 0.0, 0.0], np.random.default_rng(0))
    assert len(frag.cells) == 1 and frag.iterations == 0
    assert ConvexHull(frag.cells[0]).volume == pytest.approx(8.0)
    assert frag.volumes_m3[0] == pytest.approx(8.0) and frag.target_scale == pytest.approx(8.0 / 3.0)


def test_merge_of_an_empty_cell_keeps_the_target_volume():
    # the empty-cell policy: its target joins the nearest seed's cell; nothing is lost
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.1, 0, 0], [3.0, 0, 0]])
    targ = np.array([1.0, 2.0, 3.0, 4.0])
    tidx = np.array([10, 11, 12, 13])
    empty = np.array([False, False, True, False])
    x2, w2, t2, i2, merged = _merge_empty(x, np.zeros(4), targ, tidx, empty)
    assert merged == [(12, 10)]
    np.testing.assert_allclose(t2, [4.0, 2.0, 4.0])
    assert t2.sum() == targ.sum() and list(i2) == [10, 11, 13] and len(x2) == len(w2) == 3


def test_sample_points_inside_parent():
    parent = random_parent(np.random.default_rng(3))
    pts = sample_points_in_parent(parent, 500, np.random.default_rng(4))
    eq = ConvexHull(parent).equations
    assert pts.shape == (500, 3) and np.all(pts @ eq[:, :3].T + eq[:, 3] < 0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(target_volumes_m3=[]), "target_volumes_m3 must hold at least one fragment volume"),
        (dict(target_volumes_m3=[1.0, 0.0]), r"target_volumes_m3 must be finite and > 0, got 0.0 \(at index 1\)"),
        (dict(target_volumes_m3=[1.0, -2.0]), "target_volumes_m3 must be finite and > 0, got -2.0"),
        (dict(target_volumes_m3=[1.0, np.nan]), "target_volumes_m3 must be finite, got nan"),
        (dict(target_volumes_m3=[[1.0, 2.0]]), "target_volumes_m3 must hold"),
        (dict(contact_point=[0.0, 0.0]), r"contact_point must be a point of shape \(3,\)"),
        (dict(contact_point=[0.0, np.nan, 0.0]), "contact_point must be finite"),
        (dict(rng=42), "rng must be a numpy.random.Generator"),
        (dict(parent_vertices=np.vstack([CUBE, [[0.5, 0.5, 0.5]]])), "parent_vertices is not convex"),
        (dict(parent_vertices=CUBE[:4]), "parent_vertices is degenerate"),
        (dict(parent_vertices=np.full((8, 3), np.nan)), "parent_vertices must be finite"),
        (dict(tol=0.0), "tol must be finite and > 0"),
        (dict(max_iter=-1), "max_iter must be an integer >= 0"),
    ],
)
def test_bad_input(kwargs, match):
    args = dict(parent_vertices=CUBE, target_volumes_m3=[0.5, 0.5], contact_point=[0, 0, 0],
                rng=np.random.default_rng(0))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fragment_polyhedron(**args)


def test_newton_jacobian_matches_finite_differences():
    # dV_i/dw_j = -A_ij / (2 |x_i - x_j|) (j != i), dV_i/dw_i = -sum_j dV_i/dw_j, against central differences
    from breakage_plugin.fragmentation import _jacobian
    from breakage_plugin.laguerre import _Parent, _power_cells

    rng = np.random.default_rng(11)
    parent = _Parent.from_vertices(random_parent(rng))
    x = parent.to_local(sample_points_in_parent(parent.to_world(parent.vertices), 12, rng))
    w = rng.normal(0.0, 0.002, 12)
    jac = _jacobian(_power_cells(parent, x, w, want_areas=True), x, 12).toarray()
    h = 1e-6
    for j in (0, 5, 11):
        e = np.zeros(12)
        e[j] = h
        fd = (_power_cells(parent, x, w + e).volumes - _power_cells(parent, x, w - e).volumes) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max())


def test_fragments_are_valid_parents_for_rebreakage():
    # a fragment's vertex array passes the convexity check and can itself be fragmented (cascading breakage)
    rng = np.random.default_rng(21)
    parent = random_parent(rng)
    frag = fragment_polyhedron(parent, heavy_tailed(rng, 12, "pareto"), parent[0], rng)
    for cell in frag.cells[:4]:
        sub = fragment_polyhedron(cell, heavy_tailed(rng, 5, "pareto"), cell[0], rng)
        assert sub.converged and not sub.merged
        check_tiling(sub, ConvexHull(cell).volume)
