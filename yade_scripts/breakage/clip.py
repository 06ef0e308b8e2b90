"""Convex-polytope helpers for placing fragments without overlaps (numpy + scipy only, no yade).

A polytope is the convex hull of a (k, 3) vertex array. Used by
``replace`` to remove the overlap of a fragment with the bodies the
parent was touching (see docs/breakage-callback.md, "Placement").
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull


def halfspaces(verts: np.ndarray) -> np.ndarray:
    """Rows (a, b) with a.x + b <= 0 inside, |a| = 1 (Qhull's equations)."""
    return ConvexHull(np.asarray(verts, dtype=float)).equations


def volume_m3(verts) -> float:
    return float(ConvexHull(np.asarray(verts, dtype=float)).volume)


def centroid(verts) -> np.ndarray:
    """Volume centroid of a convex polytope (tetrahedra fan from an interior point)."""
    v = np.asarray(verts, dtype=float)
    hull = ConvexHull(v)
    c0 = v[hull.vertices].mean(axis=0)
    tri = v[hull.simplices]
    a, b, c = tri[:, 0] - c0, tri[:, 1] - c0, tri[:, 2] - c0
    vol = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0
    cent = c0 + (a + b + c) / 4.0
    return (vol[:, None] * cent).sum(axis=0) / vol.sum()


def scale_about(verts, point, factor: float) -> np.ndarray:
    """Vertices scaled by ``factor`` about ``point`` (factor < 1 keeps the result inside a convex polytope)."""
    v = np.asarray(verts, dtype=float)
    p = np.asarray(point, dtype=float)
    return p + factor * (v - p)


def clip_keep_above(verts, normal, h: float):
    """The part {x : normal.x >= h} of a convex polytope, as vertices (None if empty or flat).

    Vertices: the kept vertices plus the crossing points of every hull edge
    (triangle edges of Qhull's facets; a crossing on a facet diagonal lies on
    the facet, so the hull of all points is the clipped polytope).
    """
    v = np.asarray(verts, dtype=float)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    s = v @ n - h
    if np.all(s >= 0):
        return v.copy()
    if np.all(s <= 0):
        return None
    hull = ConvexHull(v)
    edges = set()
    for tri in hull.simplices:
        for i in range(3):
            a, b = int(tri[i]), int(tri[(i + 1) % 3])
            edges.add((min(a, b), max(a, b)))
    pts = [v[s >= 0]]
    cross = []
    for a, b in sorted(edges):   # canonical order of the crossing points (Qhull's result depends on it)
        if (s[a] > 0 and s[b] < 0) or (s[a] < 0 and s[b] > 0):
            t = s[a] / (s[a] - s[b])
            cross.append(v[a] + t * (v[b] - v[a]))
    if cross:
        pts.append(np.array(cross))
    out = np.vstack(pts)
    if out.shape[0] < 4:
        return None
    try:
        hull2 = ConvexHull(out)
    except Exception:
        return None
    if not hull2.volume > 0:
        return None
    return out[hull2.vertices]


def max_projection_in_intersection(verts_a, verts_b, normal):
    """max normal.x over the intersection of two convex polytopes, or None if they do not overlap.

    Linear programme (scipy HiGHS). "Overlap" means a common interior point with
    slack > ``1e-12 * size``; touching faces do not count.
    """
    ha, hb = halfspaces(verts_a), halfspaces(verts_b)
    hs = np.vstack([ha, hb])
    A, b = hs[:, :3], -hs[:, 3]
    size = float(np.ptp(np.vstack([verts_a, verts_b]), axis=0).max())
    # 1) is there an interior point? maximise the slack t: A x + t <= b
    A1 = np.hstack([A, np.ones((A.shape[0], 1))])
    r = linprog(c=[0, 0, 0, -1.0], A_ub=A1, b_ub=b, bounds=[(None, None)] * 3 + [(None, size)], method="highs")
    if r.status != 0 or -r.fun <= 1e-12 * size:
        return None
    n = np.asarray(normal, dtype=float)
    r2 = linprog(c=-n, A_ub=A, b_ub=b, bounds=[(None, None)] * 3, method="highs")
    if r2.status != 0:
        return None
    return float(-r2.fun)


def _point_triangle_distances(p, tri) -> np.ndarray:
    """Distances (m) from point p to each triangle of ``tri`` (T, 3, 3): the foot in the
    triangle's plane if it falls inside the triangle, else the nearest point of its edges."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.sqrt((n * n).sum(axis=1))
    n = n / np.where(nn > 0, nn, 1.0)[:, None]
    h = ((p - a) * n).sum(axis=1)
    q = p - h[:, None] * n
    inside = np.ones(len(tri), dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(v - u, q - u) * n).sum(axis=1) >= 0.0
    best = np.where(inside & (nn > 0), np.abs(h), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        e = v - u
        t = np.clip(((p - u) * e).sum(axis=1) / np.maximum((e * e).sum(axis=1), 1e-300), 0.0, 1.0)
        d = p - (u + t[:, None] * e)
        best = np.minimum(best, np.sqrt((d * d).sum(axis=1)))
    return best


def distance_point_polytope(point, verts, hull=None) -> float:
    """Euclidean distance (m) from a point to a convex polytope (0 inside).

    Outside, the distance is that to the nearest boundary triangle of the hull (exact);
    the largest facet-plane distance is a lower bound that settles most cases at once.
    ``hull``: the polytope's ConvexHull, if at hand.
    """
    v = np.asarray(verts, dtype=float)
    hull = hull if hull is not None else ConvexHull(v)
    p = np.asarray(point, dtype=float)
    g = hull.equations[:, :3] @ p + hull.equations[:, 3]
    if np.all(g <= 0):
        return 0.0
    return float(_point_triangle_distances(p, v[hull.simplices]).min())


def separated_by_a_facet(verts_a, hs_b, tol: float = 0.0) -> bool:
    """True if some facet plane of polytope b (halfspaces ``hs_b``) has every vertex of a beyond it
    (a quick, exact proof that a and b do not overlap; False proves nothing)."""
    g = np.asarray(verts_a, dtype=float) @ hs_b[:, :3].T + hs_b[:, 3]
    return bool((g.min(axis=0) >= -tol).any())


def inscribed_radius_at(point, verts) -> float:
    """Radius (m) of the largest sphere centred at ``point`` inside the polytope (0 if outside)."""
    hs = halfspaces(verts)
    d = -(hs[:, :3] @ np.asarray(point, dtype=float) + hs[:, 3])
    return max(float(d.min()), 0.0)


def chebyshev_ball(verts):
    """(centre, radius) of the largest ball inside a convex polytope (linear programme, HiGHS)."""
    hs = halfspaces(verts)
    A, b = hs[:, :3], -hs[:, 3]
    A1 = np.hstack([A, np.linalg.norm(A, axis=1)[:, None]])
    r = linprog(c=[0, 0, 0, -1.0], A_ub=A1, b_ub=b, bounds=[(None, None)] * 3 + [(0, None)], method="highs")
    if r.status != 0:
        c = centroid(verts)
        return c, inscribed_radius_at(c, verts)
    return np.asarray(r.x[:3], dtype=float), float(r.x[3])
