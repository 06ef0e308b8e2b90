"""Laguerre-Voronoi (power) cells clipped to a convex parent polyhedron.

Paper Eq. 11: with generators x_i and weights w_i, cell i is the set of points
x of the parent where |x - x_i|^2 - w_i <= |x - x_j|^2 - w_j for every j.
Each inequality is the halfspace 2 (x_j - x_i).x <= |x_j|^2 - |x_i|^2 - w_j + w_i,
so a cell is the parent's facet halfspaces intersected with the bisector
halfspaces of the other generators: a convex polyhedron, possibly empty.

Method (per cell, see docs/fragment-geometry.md):
 1. start from the parent's bounding box plus the 24 planes (parent facets and
    bisectors) nearest a reference point (the seed, or a caller's hint such as
    the cell's previous centroid, and its previous neighbours);
 2. find a strictly interior point: the hint points or the seed, else a few
    Motzkin relaxation steps, else the Chebyshev centre by
    ``scipy.optimize.linprog`` (radius ~ 0: the cell is empty);
 3. one Qhull call, ``scipy.spatial.ConvexHull`` of the polar dual of the
    planes about that point (what ``HalfspaceIntersection`` does), gives the
    vertices, and its triangulation the volume, centroid and face areas;
 4. if a vertex violates a plane not yet used, add those planes and repeat:
    an exact neighbour filter (the loop ends when no other generator's
    bisector and no parent facet cuts the cell).
Coordinates are shifted to the parent centroid and scaled by its diameter
internally, so tolerances are relative.

Works on numpy 1.24 / scipy 1.10 and on current releases.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError, cKDTree

from .geometry import _hull_centroid, check_convex_polyhedron, hull_halfspaces
from .validation import check_finite

__all__ = ["laguerre_cells", "EMPTY_INRADIUS_RTOL"]

#: A cell whose largest inscribed ball has a radius below this fraction of the
#: parent diameter is reported empty (None). Its volume, at most about this
#: fraction times the parent's surface times its diameter, is then not given to
#: any other cell; for a truly empty cell (the usual case) nothing is lost.
EMPTY_INRADIUS_RTOL = 1e-10

_VIOLATION_TOL = 1e-12  # normalized units: a vertex beyond a plane by more than this cuts
_N_START = 24  # planes (parent facets and bisectors nearest the reference point) in a cell's first round
_GOOD_MARGIN = 1e-6  # an interior point closer than this to a plane is replaced by the Chebyshev centre


@dataclass
class _Parent:
    """The convex parent in normalized coordinates x' = (x - center) / scale."""

    center: np.ndarray
    scale: float
    vertices: np.ndarray  # (m, 3) normalized hull vertices
    halfspaces: np.ndarray  # (p, 4) [a | b], a.x' + b <= 0, unit a
    volume: float  # normalized volume

    @classmethod
    def from_vertices(cls, parent_vertices, name="parent_vertices"):
        hull = check_convex_polyhedron(parent_vertices, name)
        pts = hull.points[hull.vertices]
        center = _hull_centroid(hull)
        scale = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        hs = hull_halfspaces(hull)
        b = (hs[:, 3] + hs[:, :3] @ center) / scale
        return cls(
            center=center,
            scale=scale,
            vertices=(pts - center) / scale,
            halfspaces=np.hstack([hs[:, :3], b[:, None]]),
            volume=float(hull.volume) / scale**3,
        )

    def to_world(self, pts):
        return pts * self.scale + self.center

    def to_local(self, pts):
        return (np.asarray(pts, dtype=float) - self.center) / self.scale


@dataclass
class _Diagram:
    """Result of ``_power_cells`` (normalized coordinates)."""

    vertices: list  # (k, 3) arrays or None
    volumes: np.ndarray  # (n,)
    centroids: np.ndarray  # (n, 3), NaN for empty cells
    neighbours: list  # per cell: int array of generators whose bisector bounds it
    areas: list  # per cell: float array, area of the face shared with each neighbour (or None)


_N_LP = 0  # Chebyshev LPs solved (a diagnostic for benchmarks)


def _margin(hs: np.ndarray, p: np.ndarray) -> float:
    return float(-(hs[:, :3] @ p + hs[:, 3]).max())


def _relax(hs: np.ndarray, p: np.ndarray, n_iter: int = 60):
    """Cheap interior point: from p, project onto the most violated plane shifted inward by delta.

    (Motzkin's relaxation method; delta starts at half the worst violation and
    shrinks when the iteration stalls.) Returns (point, margin), or (None, 0)
    if no point with margin >= _GOOD_MARGIN was found; the caller then solves
    the Chebyshev LP.
    """
    a, b = hs[:, :3], hs[:, 3]
    g = a @ p + b
    delta = max(0.5 * float(g.max()), 10.0 * _GOOD_MARGIN)
    for it in range(n_iter):
        k = int(np.argmax(g))
        if g[k] <= -_GOOD_MARGIN and (g[k] <= -delta or it > 10):
            return p, float(-g[k])
        p = p - (g[k] + delta) * a[k]
        g = a @ p + b
        if it % 10 == 9:
            delta *= 0.3
    m = float(-g.max())
    return (p, m) if m >= _GOOD_MARGIN else (None, 0.0)


def _chebyshev(hs: np.ndarray):
    """Centre and radius of the largest ball inside {a.x + b <= 0} (unit a); (None, 0) if empty."""
    global _N_LP
    _N_LP += 1
    a_ub = np.hstack([hs[:, :3], np.ones((hs.shape[0], 1))])
    res = linprog(
        c=[0.0, 0.0, 0.0, -1.0],
        A_ub=a_ub,
        b_ub=-hs[:, 3],
        bounds=[(None, None)] * 3 + [(0.0, 1.0)],
        method="highs",
    )
    if res.status != 0 or res.x is None:
        return None, 0.0
    return np.asarray(res.x[:3]), float(res.x[3])


# longer than 80 lines: one clipping pass over the generators whose steps (coincident generators,
# candidate neighbours, half-space clip, areas, early rejection) share a dozen arrays of the loop
def _power_cells(parent: _Parent, x, w, want_areas=False, hints=None, neighbour_hints=None, min_volume=None):
    """Power cells of generators ``x`` (n, 3) with weights ``w`` (n,), normalized coordinates.

    With ``min_volume``, return None as soon as one cell is empty or smaller
    (a rejected trial of the fragmentation's line search costs less).
    """
    n = x.shape[0]
    sq = (x**2).sum(axis=1)
    live = np.ones(n, dtype=bool)
    # coincident generators: the one with the larger weight (or lower index on a tie) owns the region
    if n > 1:
        pairs = cKDTree(x).query_pairs(r=1e-12, output_type="ndarray")
        for i, j in pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else ():
            if live[i] and live[j]:
                live[j if w[i] >= w[j] else i] = False

    ap, hp = parent.halfspaces[:, :3], -parent.halfspaces[:, 3]  # parent planes as a.x <= h
    n_p = ap.shape[0]
    lo, hi = parent.vertices.min(axis=0), parent.vertices.max(axis=0)
    eye = np.eye(3)
    # the parent's bounding box: supporting planes, always used so every trial cell is bounded
    box = np.hstack([np.vstack([eye, -eye]), np.concatenate([-hi, lo])[:, None]])
    verts, vols = [None] * n, np.zeros(n)
    cents = np.full((n, 3), np.nan)
    neigh = [np.zeros(0, dtype=int)] * n
    areas = [None] * n
    for i in range(n):
        if not live[i]:
            continue
        # candidate planes of cell i: the parent's facets, then the bisector with every generator j,
        # unit normal a = (x_j - x_i) / |x_j - x_i|, a.x <= h (O(n) memory per cell, none for pairs)
        d_i = x - x[i]
        dist_i = np.sqrt((d_i**2).sum(axis=1))
        with np.errstate(divide="ignore", invalid="ignore"):
            a_b = d_i / dist_i[:, None]
            h_b = (sq - sq[i] - w + w[i]) / (2.0 * dist_i)
        h_b[i] = np.inf
        h_b[~live] = np.inf
        a_b[i] = 0.0
        a_i = np.vstack([ap, a_b])
        h_i = np.concatenate([hp, h_b])
        valid = np.isfinite(h_i)
        # interior-point candidates: the caller's hint points for this cell (first = reference), then the seed
        hint = None if hints is None else hints[i]
        if hint is not None:
            hint = np.asarray(hint, dtype=float).reshape(-1, 3)
            hint = hint[np.all(np.isfinite(hint), axis=1)]
        cands_pts = x[i : i + 1] if hint is None or not len(hint) else np.vstack([hint, x[i : i + 1]])
        ref = cands_pts[0]
        cand = np.flatnonzero(valid)
        s_ref = h_i[cand] - a_i[cand] @ ref
        k0 = min(_N_START, cand.size)
        use = np.zeros(valid.size, dtype=bool)
        use[cand[np.argpartition(s_ref, k0 - 1)[:k0]]] = True
        if neighbour_hints is not None and neighbour_hints[i] is not None:
            nh = n_p + np.asarray(neighbour_hints[i], dtype=int)
            use[nh[valid[nh]]] = True
        point = None
        empty = False
        while True:
            rows = np.flatnonzero(use)
            hs = np.vstack([box, np.hstack([a_i[rows], -h_i[rows, None]])])
            if point is None or _margin(hs, point) <= 0.0:
                point = None
                best, best_m = None, 0.0
                m = -(cands_pts @ hs[:, :3].T + hs[:, 3]).max(axis=1)
                k = int(np.argmax(m))
                if m[k] > 0.0:
                    best, best_m = cands_pts[k], float(m[k])
                if best is None:
                    best, best_m = _relax(hs, cands_pts[k])
                if best is None or best_m < _GOOD_MARGIN:
                    c, r = _chebyshev(hs)
                    if c is not None and r > best_m:
                        best, best_m = c, r
                if best is None or best_m < EMPTY_INRADIUS_RTOL:
                    empty = True
                    break
                point = best
            try:
                inter, simp, nbr = _dual_vertices(hs, point)
            except QhullError:
                c, r = _chebyshev(hs)
                if c is None or r < EMPTY_INRADIUS_RTOL:
                    empty = True
                    break
                point = c
                try:
                    inter, simp, nbr = _dual_vertices(hs, point)
                except QhullError as exc:
                    raise RuntimeError(
                        f"Qhull failed on Laguerre cell {i} of {n} (inscribed radius {r:.3g} of the parent "
                        f"diameter) even from its Chebyshev centre: {str(exc).splitlines()[0]}"
                    ) from exc
            rest = np.flatnonzero(valid & ~use)
            if rest.size == 0:
                break
            viol = (inter @ a_i[rest].T - h_i[rest]).max(axis=0)
            cut = rest[viol > _VIOLATION_TOL]
            if cut.size == 0:
                break
            use[cut] = True
        if empty:
            if min_volume is not None:
                return None
            continue
        vol, cen, face_area = _measures(inter, simp, nbr, point, hs.shape[0])
        if min_volume is not None and vol < min_volume:
            return None
        verts[i] = inter
        vols[i] = vol
        cents[i] = cen
        js = rows[rows >= n_p] - n_p
        acc = face_area[hs.shape[0] - js.size :]
        keep = acc > 0.0
        neigh[i] = js[keep]
        areas[i] = acc[keep]
    return _Diagram(vertices=verts, volumes=vols, centroids=cents, neighbours=neigh, areas=areas)


def _dual_vertices(hs: np.ndarray, p: np.ndarray):
    """Vertices of {a.x + b <= 0} around the interior point p, by the convex hull of the polar dual.

    Halfspace k becomes the dual point a_k / c_k (c_k = -(a_k.p + b_k) > 0); each
    (triangulated) facet n.z + e = 0 of the dual hull is a vertex p - n / e of the
    cell, lying on the planes of the facet's three dual points (what
    ``scipy.spatial.HalfspaceIntersection`` does, keeping the facet structure).
    Returns (vertices (T, 3) with repeats at degenerate vertices, planes (T, 3), neighbour triangles (T, 3)).
    """
    c = -(hs[:, :3] @ p + hs[:, 3])
    hull = ConvexHull(hs[:, :3] / c[:, None])
    eq = hull.equations
    verts = p - eq[:, :3] / eq[:, 3:4]
    if not np.isfinite(verts).all():
        raise QhullError("non-finite cell vertices")
    return verts, hull.simplices, hull.neighbors


def _measures(verts, simp, nbr, p, n_planes):
    """Volume, centroid and per-plane face area of the cell from its dual triangulation.

    The dual triangles t, u adjacent across the dual edge (planes k1, k2) give the
    cell edge (v_t, v_u), shared by faces k1 and k2. With m_k the mean of face k's
    vertices (inside the face), the tetrahedra (p, m_k, v_t, v_u) tile the cell.
    """
    t_n = simp.shape[0]
    tt = np.arange(t_n)
    t_all = np.concatenate([tt, tt, tt])
    u_all = nbr.T.ravel()  # neighbour across the edge opposite slot j, slot-major
    k1_all = simp[:, [1, 2, 0]].T.ravel()
    k2_all = simp[:, [2, 0, 1]].T.ravel()
    once = t_all < u_all
    t_e, u_e = t_all[once], u_all[once]
    v1, v2 = verts[t_e], verts[u_e]
    inc = np.zeros((n_planes, t_n))
    inc[simp.ravel(), np.repeat(tt, 3)] = 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        mk = (inc @ verts) / inc.sum(axis=1)[:, None]
    face = np.concatenate([k1_all[once], k2_all[once]])
    m = mk[face]
    a = np.concatenate([v1, v1]) - m
    b = np.concatenate([v2, v2]) - m
    cr = np.empty_like(a)
    cr[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    cr[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    cr[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    tet = np.abs(((m - p) * cr).sum(axis=1)) / 6.0
    vol = float(tet.sum())
    cen = (tet @ (p + a + b + 3.0 * m)) / (4.0 * vol)
    face_area = np.bincount(face, weights=0.5 * np.sqrt((cr**2).sum(axis=1)), minlength=n_planes)
    return vol, cen, face_area


def _check_generators(seeds, weights, n_name="seeds", w_name="weights"):
    x = np.asarray(check_finite(n_name, seeds), dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
        raise ValueError(f"{n_name} must be an array of shape (n, 3) with n >= 1, got shape {x.shape}")
    w = np.asarray(check_finite(w_name, weights), dtype=float)
    if w.shape != (x.shape[0],):
        raise ValueError(
            f"{w_name} must have shape ({x.shape[0]},) to match {n_name} of shape {x.shape}, got shape {w.shape}"
        )
    return x, w


def laguerre_cells(parent_vertices, seeds, weights):
    """Power (Laguerre-Voronoi) cells of ``seeds`` with ``weights``, clipped to the convex parent (paper Eq. 11).

    Parameters
    ----------
    parent_vertices : (m, 3) array, m
        Vertices of a convex polyhedron (see ``geometry.check_convex_polyhedron``).
    seeds : (n, 3) array, m
        Generator points x_i (they need not lie inside the parent).
    weights : (n,) array, m^2
        Weights w_i; cell i holds the points where |x - x_i|^2 - w_i is smallest.

    Returns
    -------
    list of length n: for each generator a (k, 3) float array of the cell's
    vertices (the convex hull of which is the cell), or None if the cell is
    empty. The non-empty cells tile the parent: their volumes add up to the
    parent volume (relative error ~1e-14 in practice, well within 1e-9).
    Coincident seeds: the one with the larger weight (lower index on a tie)
    gets the cell, the other is empty.
    """
    parent = _Parent.from_vertices(parent_vertices)
    x, w = _check_generators(seeds, weights)
    diagram = _power_cells(parent, parent.to_local(x), w / parent.scale**2)
    return [None if v is None else parent.to_world(_unique_rows(v)) for v in diagram.vertices]


def _unique_rows(v, rtol=1e-12):
    """Drop repeated vertices (a degenerate vertex appears once per dual triangle), normalized units."""
    _, first = np.unique(np.round(v / rtol).astype(np.int64), axis=0, return_index=True)
    return v[np.sort(first)]
