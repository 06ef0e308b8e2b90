"""Seeded irregular convex polyhedra for rock bodies (pure numpy + scipy, no yade import).

The paper built its particles from spherical harmonics; here a rock is the convex
hull of ``n_vertices`` points on a randomly perturbed sphere (directions uniform on
the unit sphere, radii uniform in ``[1 - roughness, 1 + roughness]``), scaled so that
its volume equals that of a sphere of diameter ``d_eq_m``: the body "size" used
everywhere in rockfrag is the equivalent-sphere diameter d_eq = (6 V / pi)^(1/3).

Every function takes the random generator explicitly (``numpy.random.Generator``),
so the same seed gives the same shape on numpy 1.24 (inside YADE) and numpy 2.x.
All vertex arrays are (n, 3) float arrays in metres, centred on the volume centroid.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull


def hull_volume_centroid(vertices: np.ndarray) -> tuple[float, np.ndarray]:
    """Volume (m^3) and volume centroid (m) of the convex hull of ``vertices``."""
    pts = np.asarray(vertices, dtype=float)
    hull = ConvexHull(pts)
    ref = pts[hull.vertices].mean(axis=0)
    tri = pts[hull.simplices]                        # (m, 3, 3)
    a, b, c = tri[:, 0] - ref, tri[:, 1] - ref, tri[:, 2] - ref
    vol6 = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
    vol = vol6.sum() / 6.0
    cent = ref + (vol6[:, None] * (a + b + c) / 4.0).sum(axis=0) / vol6.sum()
    return float(vol), cent


def perturbed_sphere_hull(rng: np.random.Generator, d_eq_m: float, n_vertices: int = 40,
                          roughness: float = 0.3) -> np.ndarray:
    """Vertices of a seeded irregular convex polyhedron of equivalent diameter ``d_eq_m``.

    Convex hull of ``n_vertices`` points r_i * u_i, u_i uniform on the unit sphere,
    r_i uniform in [1 - roughness, 1 + roughness]; only the hull's vertices are
    returned, centred on the volume centroid and scaled to the exact volume
    pi d_eq^3 / 6.
    """
    if not (d_eq_m > 0 and math.isfinite(d_eq_m)):
        raise ValueError(f"d_eq_m must be a positive finite number, got {d_eq_m!r}")
    if int(n_vertices) < 8:
        raise ValueError(f"n_vertices must be >= 8, got {n_vertices!r}")
    if not (0.0 <= roughness < 1.0):
        raise ValueError(f"roughness must be in [0, 1), got {roughness!r}")
    u = rng.standard_normal((int(n_vertices), 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    r = 1.0 + roughness * rng.uniform(-1.0, 1.0, int(n_vertices))
    pts = u * r[:, None]
    pts = pts[ConvexHull(pts).vertices]
    return _normalise(pts, d_eq_m)


def cube_vertices(d_eq_m: float) -> np.ndarray:
    """The 8 vertices of an axis-aligned cube of equivalent diameter ``d_eq_m``."""
    side = (math.pi / 6.0) ** (1.0 / 3.0) * d_eq_m
    h = side / 2.0
    return np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], dtype=float)


def box_vertices(lx_m: float, ly_m: float, lz_m: float, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 8 vertices of an axis-aligned box of the given side lengths (m)."""
    c = np.asarray(centre, dtype=float)
    return np.array([[x, y, z] for x in (-lx_m / 2, lx_m / 2) for y in (-ly_m / 2, ly_m / 2)
                     for z in (-lz_m / 2, lz_m / 2)], dtype=float) + c


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly distributed random rotation matrix (normalised Gaussian quaternion)."""
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rest_on_stable_face(vertices: np.ndarray) -> np.ndarray:
    """Rotate ``vertices`` (centred on the centroid) so the body rests on a stable face.

    Among the hull facets whose plane the centroid projects into (a body on such a
    facet is in static equilibrium), takes the one nearest the centroid (lowest centre
    of mass: the most stable rest), and turns it to face -z. Falls back to the largest
    facet if no facet qualifies (impossible for a convex body, kept as a guard).
    """
    pts = np.asarray(vertices, dtype=float)
    hull = ConvexHull(pts)
    best, best_dist = None, np.inf
    for simplex, eq in zip(hull.simplices, hull.equations):
        n, off = eq[:3], eq[3]                     # n . x + off = 0, n outward unit
        dist = -off                                # distance of the centroid (origin) to the plane
        p = -dist * n                              # projection of the origin on the plane
        a, b, c = pts[simplex]
        if _inside_triangle(p, a, b, c) and dist < best_dist:
            best, best_dist = n, dist
    if best is None:
        areas = [0.5 * np.linalg.norm(np.cross(pts[s[1]] - pts[s[0]], pts[s[2]] - pts[s[0]])) for s in hull.simplices]
        best = hull.equations[int(np.argmax(areas))][:3]
    return pts @ _rotation_taking(best, np.array([0.0, 0.0, -1.0])).T


def _inside_triangle(p, a, b, c) -> bool:
    n = np.cross(b - a, c - a)
    return all(np.dot(np.cross(q1 - q0, p - q0), n) >= 0 for q0, q1 in ((a, b), (b, c), (c, a)))


def _rotation_taking(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotation matrix turning unit vector u onto unit vector v (Rodrigues)."""
    u = u / np.linalg.norm(u)
    v = v / np.linalg.norm(v)
    w = np.cross(u, v)
    s, c = np.linalg.norm(w), float(np.dot(u, v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(u, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = w / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def _normalise(pts: np.ndarray, d_eq_m: float) -> np.ndarray:
    vol, cent = hull_volume_centroid(pts)
    pts = pts - cent
    target = math.pi * d_eq_m ** 3 / 6.0
    return pts * (target / vol) ** (1.0 / 3.0)
