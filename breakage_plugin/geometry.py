"""Convex polyhedron helpers (pure numpy + scipy's Qhull).

A polyhedron is given by its vertices, a ``(k, 3)`` float array; it is
always the convex hull of those points (``scipy.spatial.ConvexHull``).

Convexity rule (``check_convex_polyhedron``): a vertex set describes a convex
polyhedron when it has at least 4 finite points, is not degenerate (Qhull
builds a 3-D hull of volume > ``VOLUME_RTOL * diameter**3``) and every input
point lies on the boundary of that hull within ``CONVEX_RTOL * diameter``
(so points on a face or an edge, or duplicated vertices, are accepted; a
point strictly inside the hull of the others means the caller thought of a
non-convex shape, and is rejected).

Works on numpy 1.24 / scipy 1.10 and on current releases.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .validation import check_finite

__all__ = [
    "CONVEX_RTOL",
    "VOLUME_RTOL",
    "as_vertex_array",
    "check_convex_polyhedron",
    "polyhedron_volume",
    "polyhedron_centroid",
    "polyhedron_halfspaces",
    "hull_halfspaces",
    "shrink_about_centroid",
]

#: A point counts as on the hull boundary when within this fraction of the diameter.
CONVEX_RTOL = 1e-8
#: A hull with volume below this fraction of diameter**3 is degenerate (flat).
VOLUME_RTOL = 1e-12


def as_vertex_array(vertices, name: str = "vertices") -> np.ndarray:
    """``vertices`` as a finite ``(k, 3)`` float array; ValueError naming ``name`` otherwise."""
    arr = check_finite(name, vertices)
    arr = np.asarray(arr, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must be an array of shape (k, 3), got shape {arr.shape}: {_short(vertices)}")
    if arr.shape[0] < 4:
        raise ValueError(
            f"{name} must hold at least 4 points to span a polyhedron, got {arr.shape[0]}: {_short(vertices)}"
        )
    return arr


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


def _diameter(points: np.ndarray) -> float:
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))


def _hull(arr: np.ndarray, name: str) -> ConvexHull:
    diam = _diameter(arr)
    if not diam > 0.0:
        raise ValueError(f"{name} is degenerate: all {arr.shape[0]} points coincide, got {_short(arr.tolist())}")
    try:
        hull = ConvexHull(arr)
    except QhullError as exc:
        raise ValueError(
            f"{name} is degenerate (coplanar or collinear points, Qhull: {str(exc).splitlines()[0]}), "
            f"got {_short(arr.tolist())}"
        ) from None
    if not hull.volume > VOLUME_RTOL * diam**3:
        raise ValueError(f"{name} is degenerate (volume {hull.volume:g} ~ 0), got {_short(arr.tolist())}")
    return hull


def check_convex_polyhedron(vertices, name: str = "parent_vertices") -> ConvexHull:
    """Check that ``vertices`` span a convex, non-degenerate polyhedron; return its ConvexHull.

    Raises ValueError naming ``name`` and the value for non-finite entries, a
    wrong shape, fewer than 4 points, a flat/degenerate set, or a point lying
    strictly inside the hull (farther than ``CONVEX_RTOL * diameter`` from
    its boundary), which means the intended shape was not convex.
    """
    arr = as_vertex_array(vertices, name)
    hull = _hull(arr, name)
    inner = np.setdiff1d(np.arange(arr.shape[0]), hull.vertices)
    if inner.size:
        # equations: n.x + d <= 0 inside, unit normals; depth below the boundary = -max(n.x + d)
        depth = -(arr[inner] @ hull.equations[:, :3].T + hull.equations[:, 3]).max(axis=1)
        tol = CONVEX_RTOL * _diameter(arr)
        bad = depth > tol
        if bad.any():
            k = int(inner[np.argmax(depth)])
            raise ValueError(
                f"{name} is not convex: point {k} {arr[k].tolist()} lies {depth.max():.3g} inside the convex hull "
                f"of the others (tolerance {tol:.3g}); every vertex must be on the hull boundary"
            )
    return hull


def polyhedron_volume(vertices) -> float:
    """Volume (m^3 for vertices in m) of the convex hull of ``vertices``."""
    arr = as_vertex_array(vertices, "vertices")
    return float(_hull(arr, "vertices").volume)


def _hull_centroid(hull: ConvexHull) -> np.ndarray:
    pts = hull.points
    ref = pts[hull.vertices].mean(axis=0)
    tri = pts[hull.simplices]  # (f, 3, 3)
    a, b, c = tri[:, 0] - ref, tri[:, 1] - ref, tri[:, 2] - ref
    vol = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0
    cen = (tri.sum(axis=1) + ref) / 4.0
    return (vol[:, None] * cen).sum(axis=0) / vol.sum()


def polyhedron_centroid(vertices) -> np.ndarray:
    """Centroid (centre of volume) of the convex hull of ``vertices``, a (3,) array."""
    arr = as_vertex_array(vertices, "vertices")
    return _hull_centroid(_hull(arr, "vertices"))


def hull_halfspaces(hull: ConvexHull, rtol: float = 1e-10) -> np.ndarray:
    """Distinct facet planes of a ConvexHull as an ``(m, 4)`` array ``[a | b]``, ``a.x + b <= 0`` inside.

    Qhull triangulates facets, so coplanar triangles repeat a plane; those are
    merged (normals and offsets equal within ``rtol``, offsets relative to the
    diameter). Normals have unit length.
    """
    eq = np.asarray(hull.equations, dtype=float)
    scale = max(_diameter(hull.points), 1e-300)
    key = np.round(np.hstack([eq[:, :3], eq[:, 3:] / scale]) / rtol).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return eq[np.sort(first)]


def polyhedron_halfspaces(vertices, name: str = "vertices") -> np.ndarray:
    """Halfspace representation ``[a | b]`` (``a.x + b <= 0``, unit ``a``) of a convex polyhedron."""
    return hull_halfspaces(check_convex_polyhedron(vertices, name))


def shrink_about_centroid(vertices, factor: float) -> np.ndarray:
    """Vertices scaled by ``factor`` (0 < factor <= 1 shrinks) about the polyhedron's centroid.

    Volume scales by ``factor**3``; useful to leave a gap between fragments.
    """
    arr = as_vertex_array(vertices, "vertices")
    f = float(check_finite("factor", factor))
    if not f > 0.0:
        raise ValueError(f"factor must be finite and > 0, got {factor!r}")
    c = _hull_centroid(_hull(arr, "vertices"))
    return c + f * (arr - c)


def tipping_resistance(verts, hull=None) -> float:
    """The rolling-resistance coefficient mu_r that makes a round-membered clump resist rolling as
    its convex cell does (dimensionless; the torque is mu_r |F_n| h, h the contact's lever).

    A convex polyhedron resting on face k starts to roll only when the torque about the face's
    nearest edge exceeds m g a_k, a_k the distance from the centroid's projection on the face to
    the face's boundary; its centroid is h_k above the face. A clump's contact spheres roll
    freely, so the clump gets mu_r = median over its stable faces (those the projection falls
    in) of a_k / h_k. Faces are Qhull's facets merged by plane; a sphere-like cell of many
    faces tends to 0.

    >>> cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    >>> round(tipping_resistance(cube), 9)     # a = h = L / 2 on every face
    1.0
    """
    v = np.asarray(verts, dtype=float)
    hull = hull if hull is not None else ConvexHull(v)
    c = _hull_centroid(hull)
    eq = np.round(hull.equations, 9)
    ratios = []
    for plane in np.unique(eq, axis=0):
        n, off = plane[:3], plane[3]
        n = n / np.linalg.norm(n)
        h = -(float(n @ c) + off)                      # centroid's height above the face (> 0 inside)
        if not h > 0:
            continue
        on = np.abs(v @ n + off) <= 1e-7 * max(float(np.ptp(v, axis=0).max()), 1e-300)
        face = v[on]
        if len(face) < 3:
            continue
        p = c + h * n                                  # the centroid's projection on the face
        u = face[1] - face[0]
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        pts2 = np.stack([(face - p) @ u, (face - p) @ w], axis=1)
        ring = pts2[ConvexHull(pts2).vertices]         # the face's polygon, counter-clockwise
        edges = np.roll(ring, -1, axis=0) - ring
        cross = edges[:, 0] * (-ring[:, 1]) - edges[:, 1] * (-ring[:, 0])
        if np.any(cross < 0):                          # the projection falls outside: not a stable face
            continue
        a = float(np.min(np.abs(cross) / np.linalg.norm(edges, axis=1)))
        ratios.append(a / h)
    return float(np.median(ratios)) if ratios else 0.0
