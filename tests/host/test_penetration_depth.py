"""yade_scripts.breakage.energy.intersection_depth_m: the overlap depth the stability monitor bounds.

YADE's PolyhedraGeom.equivalentPenetrationDepth is V^(1/3): for a flat overlap of a 1 m face
by 1 mm it reads 0.1 m. The monitor uses the thinnest width of the overlap polytope instead.
"""
import numpy as np
import pytest

from yade_scripts.breakage.energy import intersection_depth_m

CUBE = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)


def test_flat_overlap_depth_is_the_approach():
    delta = 1e-3
    other = CUBE + np.array([0.2, -0.1, 1.0 - delta])      # stacked on top, sunk by delta, shifted sideways
    d = intersection_depth_m(CUBE, other, np.array([0.6, 0.45, 1.0 - delta / 2]))
    assert d == pytest.approx(delta, rel=1e-9)
    assert (0.8 * 0.9 * delta) ** (1 / 3) > 40 * d    # what V^(1/3) would have said (0.09 m)


def test_vertex_into_face_depth_is_the_cap_height():
    # a cube standing on a vertex (body diagonal vertical), its lowest vertex h below the top face of CUBE
    h = 0.05
    axis = np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)
    # rotation taking the body diagonal to +z
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(axis, z)
    s, c = np.linalg.norm(v), axis @ z
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + vx + vx @ vx * ((1 - c) / s ** 2)
    rot = (CUBE @ R.T) * 0.5
    rot += np.array([0.5, 0.5, 1.0 - h]) - rot[np.argmin(rot[:, 2])]
    d = intersection_depth_m(CUBE, rot, np.array([0.5, 0.5, 1.0 - h / 4]))
    assert d == pytest.approx(h, rel=1e-6)


def test_no_overlap_is_zero():
    assert intersection_depth_m(CUBE, CUBE + np.array([0.0, 0.0, 1.5]), np.array([0.5, 0.5, 1.25])) == 0.0
