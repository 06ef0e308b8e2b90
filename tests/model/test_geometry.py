"""breakage_plugin.geometry: volumes, centroids, halfspaces and the convexity check, against hand values."""
import numpy as np
import pytest

from breakage_plugin.geometry import (
    check_convex_polyhedron,
    polyhedron_centroid,
    polyhedron_halfspaces,
    polyhedron_volume,
    shrink_about_centroid,
)

CUBE = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
TETRA = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)


def test_cube_and_tetrahedron_by_hand():
    # unit cube: volume 1, centre (1/2, 1/2, 1/2); corner tetrahedron: volume 1/3 * base 1/2 * height 1 = 1/6,
    # centroid = mean of its 4 vertices = (1/4, 1/4, 1/4)
    assert polyhedron_volume(CUBE) == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(polyhedron_centroid(CUBE), [0.5, 0.5, 0.5], atol=1e-14)
    assert polyhedron_volume(TETRA) == pytest.approx(1.0 / 6.0, rel=1e-14)
    np.testing.assert_allclose(polyhedron_centroid(TETRA), [0.25, 0.25, 0.25], atol=1e-14)


def test_box_scaled_and_moved():
    # a 2 x 3 x 0.5 box at offset (10, -4, 7): volume 3, centroid offset + half the sides
    box = CUBE * [2.0, 3.0, 0.5] + [10.0, -4.0, 7.0]
    assert polyhedron_volume(box) == pytest.approx(3.0, rel=1e-13)
    np.testing.assert_allclose(polyhedron_centroid(box), [11.0, -2.5, 7.25], atol=1e-12)


def test_halfspaces_of_cube():
    hs = polyhedron_halfspaces(CUBE)
    assert hs.shape == (6, 4)  # 12 Qhull triangles merged into 6 face planes
    np.testing.assert_allclose(np.linalg.norm(hs[:, :3], axis=1), 1.0)
    assert np.all(CUBE @ hs[:, :3].T + hs[:, 3] <= 1e-12)
    assert np.all(np.array([0.5, 0.5, 0.5]) @ hs[:, :3].T + hs[:, 3] == pytest.approx(-0.5))


def test_shrink_scales_volume_by_cube_of_factor():
    v = shrink_about_centroid(TETRA, 0.5)
    assert polyhedron_volume(v) == pytest.approx(1.0 / 48.0, rel=1e-12)
    np.testing.assert_allclose(polyhedron_centroid(v), [0.25, 0.25, 0.25], atol=1e-14)


def test_points_on_the_boundary_are_convex():
    # a face centre and a repeated vertex lie on the hull boundary: still a convex vertex set
    pts = np.vstack([CUBE, [[0.5, 0.5, 1.0]], CUBE[:1]])
    hull = check_convex_polyhedron(pts)
    assert hull.volume == pytest.approx(1.0)


def test_interior_point_is_not_convex():
    pts = np.vstack([CUBE, [[0.5, 0.5, 0.4]]])
    with pytest.raises(ValueError, match=r"parent_vertices is not convex: point 8 \[0.5, 0.5, 0.4\]"):
        check_convex_polyhedron(pts)
    with pytest.raises(ValueError, match="rock is not convex"):
        check_convex_polyhedron(pts, name="rock")


@pytest.mark.parametrize(
    "pts, match",
    [
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float), "degenerate"),  # coplanar
        (np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]], float), "degenerate"),  # collinear
        (np.zeros((5, 3)), "coincide"),
        (TETRA[:3], "at least 4 points"),
        (np.ones((4, 2)), r"shape \(k, 3\)"),
        (np.vstack([TETRA, [[np.nan, 0, 0]]]), "finite"),
        (np.vstack([TETRA, [[np.inf, 0, 0]]]), "finite"),
    ],
)
def test_bad_vertex_sets(pts, match):
    with pytest.raises(ValueError, match="parent_vertices") as err:
        check_convex_polyhedron(pts)
    assert err.match(match)


def test_volume_names_its_argument():
    with pytest.raises(ValueError, match="vertices is degenerate"):
        polyhedron_volume(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float))
    with pytest.raises(ValueError, match="factor must be finite and > 0, got -1"):
        shrink_about_centroid(TETRA, -1)


def test_tipping_resistance_is_the_nearest_edge_over_the_height_on_the_stable_faces():
    """A box L x L x 2L: on its square faces a / h = (L/2) / L, on its long faces (L/2) / (L/2);
    the median over its six faces is 1. A regular tetrahedron: the centroid projects on each face's
    incentre, a = r_in = s / (2 sqrt 3) for edge s, the centroid at h = H / 4 = s sqrt(2/3) / 4:
    a / h = sqrt 2 (by hand). Many-faced,
    nearly round cells roll: the coefficient falls towards 0."""
    from breakage_plugin.geometry import tipping_resistance
    box = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 2)], dtype=float)
    assert tipping_resistance(box) == pytest.approx(1.0)
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    assert tipping_resistance(tet) == pytest.approx(2 ** 0.5, rel=1e-9)
    rng = np.random.default_rng(3)
    p = rng.standard_normal((400, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    assert tipping_resistance(p) < 0.05
