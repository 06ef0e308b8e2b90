"""breakage_plugin.laguerre: power cells clipped to a convex parent (paper Eq. 11)."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from breakage_plugin.laguerre import laguerre_cells

CUBE = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)


def random_parent(rng, n_points=40, scale=1.0, offset=(0.0, 0.0, 0.0)):
    """Vertices of the convex hull of a randomly perturbed sphere."""
    p = rng.normal(size=(n_points, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    p *= 1.0 + 0.3 * rng.random((n_points, 1))
    p = p * scale + np.asarray(offset)
    return p[ConvexHull(p).vertices]


def power(points, seeds, weights):
    """|x - x_i|^2 - w_i for every point (rows) and generator (columns)."""
    return ((points[:, None, :] - seeds[None, :, :]) ** 2).sum(axis=2) - weights[None, :]


@pytest.mark.parametrize("c", [0.3, 0.5, 0.8])
def test_cube_split_by_one_bisector(c):
    # Seeds x1 = (1/4, 1/2, 1/2), x2 = (3/4, 1/2, 1/2). Cell 1 is where |x-x1|^2 - w1 <= |x-x2|^2 - w2, i.e.
    # 2 (x2 - x1).x <= |x2|^2 - |x1|^2 - w2 + w1. Here 2 (x2 - x1) = (1, 0, 0), |x2|^2 = 9/16 + 1/2,
    # |x1|^2 = 1/16 + 1/2, so the cell is x <= 1/2 + w1 - w2: with w2 = 0, w1 = c - 1/2 the plane is x = c and
    # the volumes are c (cell 1) and 1 - c (cell 2).
    cells = laguerre_cells(CUBE, [[0.25, 0.5, 0.5], [0.75, 0.5, 0.5]], [c - 0.5, 0.0])
    assert ConvexHull(cells[0]).volume == pytest.approx(c, rel=1e-12)
    assert ConvexHull(cells[1]).volume == pytest.approx(1.0 - c, rel=1e-12)
    assert cells[0][:, 0].max() == pytest.approx(c, abs=1e-12)
    assert cells[1][:, 0].min() == pytest.approx(c, abs=1e-12)
    assert len(cells[0]) == len(cells[1]) == 8  # both halves are boxes


def test_voronoi_of_a_grid_in_a_cube_is_the_grid():
    # 2 x 2 x 2 seeds at the centres of the octants, zero weights: eight cubes of side 1/2 (volume 1/8).
    # Degenerate on purpose: 12 bisector planes meet at the cube centre.
    seeds = np.array([[i, j, k] for i in (0.25, 0.75) for j in (0.25, 0.75) for k in (0.25, 0.75)])
    cells = laguerre_cells(CUBE, seeds, np.zeros(8))
    for s, cell in zip(seeds, cells):
        assert ConvexHull(cell).volume == pytest.approx(0.125, rel=1e-12)
        np.testing.assert_allclose(cell.mean(axis=0), s, atol=1e-12)
        assert len(cell) == 8


@pytest.mark.parametrize("seed, n", [(0, 5), (1, 30), (2, 80)])
def test_volume_closure_and_partition_on_random_parents(seed, n):
    rng = np.random.default_rng(seed)
    # an arbitrary scale and position in metres, to exercise the internal normalisation
    parent = random_parent(rng, scale=2.5, offset=(100.0, -40.0, 7.0))
    v_parent = ConvexHull(parent).volume
    lo, hi = parent.min(axis=0), parent.max(axis=0)
    seeds = lo + (hi - lo) * rng.random((n, 3))  # some seeds lie outside the parent: allowed
    weights = rng.normal(0.0, 0.05, n)  # m^2
    cells = laguerre_cells(parent, seeds, weights)
    assert len(cells) == n
    vols = np.array([0.0 if c is None else ConvexHull(c).volume for c in cells])
    assert abs(vols.sum() / v_parent - 1.0) < 1e-9
    # partition: points of the parent belong to the cell of their least-power generator
    pts = lo + (hi - lo) * rng.random((3000, 3))
    ph = ConvexHull(parent)
    pts = pts[(pts @ ph.equations[:, :3].T + ph.equations[:, 3]).max(axis=1) < -1e-9]
    owner = np.argmin(power(pts, seeds, weights), axis=1)
    for i, cell in enumerate(cells):
        mine = pts[owner == i]
        if cell is None:
            assert len(mine) == 0
            continue
        eq = ConvexHull(cell).equations
        depth = (mine @ eq[:, :3].T + eq[:, 3]).max(axis=1) if len(mine) else np.zeros(0)
        assert np.all(depth <= 1e-9), f"cell {i}: a point of its power region lies outside it"
        # and the cell lies inside the parent
        assert (cell @ ph.equations[:, :3].T + ph.equations[:, 3]).max() <= 1e-9 * 2.5


def test_very_negative_weight_gives_empty_cell_without_volume_loss():
    rng = np.random.default_rng(5)
    parent = random_parent(rng)
    v_parent = ConvexHull(parent).volume
    seeds = rng.uniform(-0.5, 0.5, size=(10, 3))
    weights = np.zeros(10)
    weights[3] = -100.0  # |x - x_3|^2 + 100 is never the smallest power inside a parent of diameter ~2.6
    cells = laguerre_cells(parent, seeds, weights)
    assert cells[3] is None
    assert sum(c is None for c in cells) == 1
    total = sum(ConvexHull(c).volume for c in cells if c is not None)
    assert abs(total / v_parent - 1.0) < 1e-9


def test_coincident_seeds_one_cell_each_region():
    # two generators at the same point: the larger weight owns the region (lower index on a tie)
    seeds = [[0.25, 0.5, 0.5], [0.75, 0.5, 0.5], [0.75, 0.5, 0.5]]
    cells = laguerre_cells(CUBE, seeds, [0.0, 0.0, 0.0])
    assert cells[2] is None and ConvexHull(cells[1]).volume == pytest.approx(0.5)
    cells = laguerre_cells(CUBE, seeds, [0.1, -0.1, 0.0])
    assert cells[1] is None
    # cell 0 vs cell 2 (see the cube test): plane x = 1/2 + w0 - w2 = 1/2 + 0.1
    assert ConvexHull(cells[0]).volume == pytest.approx(0.6, rel=1e-12)


def test_single_generator_is_the_parent():
    cells = laguerre_cells(CUBE, [[5.0, 5.0, 5.0]], [0.0])
    assert ConvexHull(cells[0]).volume == pytest.approx(1.0)


@pytest.mark.parametrize(
    "parent, seeds, weights, match",
    [
        (CUBE, [[0.5, 0.5, 0.5]], [0.0, 1.0], r"weights must have shape \(1,\)"),
        (CUBE, [[0.5, 0.5]], [0.0], r"seeds must be an array of shape \(n, 3\)"),
        (CUBE, np.zeros((0, 3)), np.zeros(0), r"seeds must be an array of shape \(n, 3\) with n >= 1"),
        (CUBE, [[0.5, np.nan, 0.5]], [0.0], "seeds must be finite, got nan"),
        (CUBE, [[0.5, 0.5, 0.5]], [np.inf], "weights must be finite, got inf"),
        (np.vstack([CUBE, [[0.5, 0.5, 0.5]]]), [[0.5, 0.5, 0.5]], [0.0], "parent_vertices is not convex"),
        (CUBE[:4], [[0.5, 0.5, 0.5]], [0.0], "parent_vertices is degenerate"),
        (CUBE[:3], [[0.5, 0.5, 0.5]], [0.0], "parent_vertices must hold at least 4 points"),
    ],
)
def test_bad_input(parent, seeds, weights, match):
    with pytest.raises(ValueError, match=match):
        laguerre_cells(parent, seeds, weights)


def test_internal_measures_face_areas_and_centroids():
    # the cube split at x = c: the shared face is the unit square (area 1); centroids (c/2, 1/2, 1/2) and
    # ((1 + c)/2, 1/2, 1/2). Volumes, centroids and areas come from the dual triangulation, not from a hull.
    from breakage_plugin.laguerre import _Parent, _power_cells

    c = 0.3
    parent = _Parent.from_vertices(CUBE)
    x = parent.to_local([[0.25, 0.5, 0.5], [0.75, 0.5, 0.5]])
    d = _power_cells(parent, x, np.array([c - 0.5, 0.0]) / parent.scale**2, want_areas=True)
    s = parent.scale
    np.testing.assert_allclose(d.volumes * s**3, [c, 1 - c], rtol=1e-12)
    np.testing.assert_allclose(parent.to_world(d.centroids), [[c / 2, 0.5, 0.5], [(1 + c) / 2, 0.5, 0.5]], atol=1e-12)
    assert list(d.neighbours[0]) == [1] and list(d.neighbours[1]) == [0]
    np.testing.assert_allclose([d.areas[0][0] * s**2, d.areas[1][0] * s**2], [1.0, 1.0], rtol=1e-12)
