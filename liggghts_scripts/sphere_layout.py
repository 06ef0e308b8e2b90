"""The spheres of a LIGGGHTS multisphere rock body: balls inside its convex cell, tangent to its faces.

A LIGGGHTS multisphere body touches others through its member spheres only; its mass, centroid
and inertia tensor are given separately (``fix particletemplate/multisphere ... mass ...
inertia_tensor ... use_density``) and are the cell's exactly (:func:`body_template`). The spheres
only carry the shape, so they are laid out on its surface (:func:`surface_spheres`): on a
triangular grid over every face, the largest ball of radius at most ``r_cap_m`` that touches the
face at the grid point from inside and stays inside the cell (closed form for a convex polytope,
below); balls are then picked greedily, the one that brings most grid points within ``tol`` of
its surface first, until 95 % of the points any ball can reach are so covered (set cover). The surface of the union lies inside the cell and within
about spacing^2 / (8 r) of the faces away from edges; edges and corners are rounded by the balls.

Why capped radii: LIGGGHTS bins its neighbour lists by the largest interaction distance, so one
ball of the size of the block (YADE's clump fragments use the cell's largest inscribed ball)
makes every neighbour build scan hundreds of bed spheres per atom: with a 0.2 m ball on a bed of
0.025 m spheres, a build took 0.2 s against a step of 2.7 ms (measured, docs/engines.md).
Balls no larger than the bed's keep the builds at the bed's own cost.

Ball tangent at p on the face n.x + b = 0 (outward unit n): centre c = p - r n; it stays inside
facet j (n_j.x + b_j <= 0) iff g_j(p) >= r (1 - n_j . n) with g_j(p) = -(n_j.p + b_j) >= 0, so
r = min(r_cap, min_j g_j(p) / (1 - n_j . n)) over the facets with n_j . n < 1.
"""
from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from yade_scripts.breakage.clump_geometry import mass_properties

#: grid spacing on the faces, as a fraction of the capped radius
SPACING_FRACTION = 1.0
#: smallest ball kept, as a fraction of the capped radius
MIN_RADIUS_FRACTION = 0.3
#: a grid point is covered when it lies within this fraction of the capped radius of a kept ball
COVER_TOL_FRACTION = 0.25
#: balls are added until this share of the grid points they can cover is covered
COVERAGE = 0.95


def _face_points(tri: np.ndarray, spacing: float) -> np.ndarray:
    """Points of a triangular grid of about ``spacing`` on the triangle ``tri`` (3, 3), corners excluded."""
    a, b, c = tri
    n = max(1, int(math.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b)) / spacing)))
    pts = []
    for i in range(n + 1):
        for j in range(n + 1 - i):
            k = n - i - j
            if max(i, j, k) == n:     # a corner: shared by several faces, no ball fits there
                continue
            pts.append((i * a + j * b + k * c) / n)
    if not pts:
        pts.append((a + b + c) / 3.0)
    return np.array(pts)


def tangent_radii(points: np.ndarray, normal: np.ndarray, equations: np.ndarray, r_cap_m: float) -> np.ndarray:
    """Radius of the largest ball (at most ``r_cap_m``) inside the polytope ``equations`` that touches the
    face of outward unit ``normal`` at each of ``points`` (module doc)."""
    g = -(points @ equations[:, :3].T + equations[:, 3])          # (k, m) >= 0 inside
    den = 1.0 - equations[:, :3] @ normal                          # (m,)
    use = den > 1e-9
    with np.errstate(divide="ignore"):
        r = np.where(use[None, :], np.maximum(g, 0.0) / np.where(use, den, 1.0)[None, :], np.inf).min(axis=1)
    return np.minimum(r, r_cap_m)


def _greedy_cover(c, r, p, tol, coverage, max_balls) -> list:
    """Indices of the balls picked greedily (the one covering most uncovered grid points first; lazy
    evaluation: a ball's gain only falls) until ``coverage`` of the coverable points is covered or
    ``max_balls`` are picked. A grid point is covered by a ball within ``tol`` of its surface."""
    tree = cKDTree(p)
    covers = [np.asarray(ix, dtype=np.int64) for ix in tree.query_ball_point(c, r + tol)]
    coverable = np.zeros(len(p), dtype=bool)
    for ix in covers:
        coverable[ix] = True
    target = coverage * int(coverable.sum())
    covered = np.zeros(len(p), dtype=bool)
    # ties broken by radius, then by index (a fixed order: the same cell gives the same balls)
    heap = [(-len(ix), -float(r[k]), k) for k, ix in enumerate(covers)]
    heapq.heapify(heap)
    kept, n_cov = [], 0
    while heap and n_cov < target and (max_balls is None or len(kept) < max_balls):
        neg, neg_r, k = heapq.heappop(heap)
        gain = int((~covered[covers[k]]).sum())
        if gain == 0:
            continue
        if heap and gain < -heap[0][0]:
            heapq.heappush(heap, (-gain, neg_r, k))
            continue
        kept.append(k)
        covered[covers[k]] = True
        n_cov += gain
    return kept


def surface_spheres(verts, r_cap_m: float, spacing_fraction: float = SPACING_FRACTION,
                    min_radius_fraction: float = MIN_RADIUS_FRACTION,
                    tol_fraction: float = COVER_TOL_FRACTION, coverage: float = COVERAGE,
                    max_balls: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(centres (k, 3), radii (k,)) of the balls of a convex cell (module doc), k >= 2.

    A cell smaller than the cap gets a cap of its own size (half its smallest width), so small
    fragments have a few balls too.
    """
    v = np.asarray(verts, dtype=float)
    hull = ConvexHull(v)
    eq = hull.equations
    centre = v[hull.vertices].mean(axis=0)
    depth = float((-(eq[:, :3] @ centre + eq[:, 3])).min())        # radius of the largest ball at the vertex mean
    r_cap = min(float(r_cap_m), max(depth, 1e-12))
    spacing = spacing_fraction * r_cap
    cand_c, cand_r, cand_p = [], [], []
    for simplex, e in zip(hull.simplices, eq):
        pts = _face_points(v[simplex], spacing)
        r = tangent_radii(pts, e[:3], eq, r_cap)
        keep = r >= min_radius_fraction * r_cap
        cand_c.append(pts[keep] - r[keep, None] * e[:3])
        cand_r.append(r[keep])
        cand_p.append(pts[keep])
    c = np.vstack(cand_c)
    r = np.concatenate(cand_r)
    p = np.vstack(cand_p)
    kept = _greedy_cover(c, r, p, tol_fraction * r_cap, coverage, max_balls)
    kept_c, kept_r = c[kept], r[kept]
    n = len(kept)
    if n == 0:     # no face point takes a ball of the smallest radius: the ball at the vertex mean
        kept_c, kept_r = centre[None, :], np.array([0.5 * depth])
    return with_markers(kept_c, kept_r)


def with_markers(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The balls and two marker balls inside the largest one (half its radius from its centre, along
    two directions at right angles, radius a hundredth of it): every body then has at least three
    ball centres off one line, so its rotation can be read from its balls (``bodies``), and at
    least two balls (LIGGGHTS' minimum). A marker touches only what has reached half-way into the
    largest ball."""
    k = int(np.argmax(radii))
    c, r = centres[k], float(radii[k])
    marks = np.array([c + [0.5 * r, 0.0, 0.0], c + [0.0, 0.5 * r, 0.0]])
    return np.vstack([centres, marks]), np.concatenate([radii, [0.01 * r, 0.01 * r]])


def body_template(verts, mass_kg: float, r_cap_m: float, max_balls: int | None = None) -> dict:
    """Everything a multisphere template of the cell ``verts`` needs: its volume centroid (m), its
    inertia tensor about it for mass ``mass_kg`` (kg m^2, world axes), the balls' centres relative
    to the centroid and their radii (:func:`surface_spheres`)."""
    v = np.asarray(verts, dtype=float)
    vol, centroid, g_unit = mass_properties(v)
    g = g_unit * (mass_kg / vol)
    inertia = np.trace(g) * np.eye(3) - g
    centres, radii = surface_spheres(v, r_cap_m, max_balls=max_balls)
    return {"volume_m3": vol, "centroid": centroid, "inertia_tensor_kg_m2": inertia,
            "rel_centres": centres - centroid, "radii": radii, "mass_kg": float(mass_kg)}
