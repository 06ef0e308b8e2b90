"""All power (Laguerre) cells of a convex parent from one 4-D convex hull (numpy + scipy).

The same cells as :mod:`breakage_plugin.laguerre` (paper Eq. 11: cell i holds the points
x of the parent where |x - x_i|^2 - w_i is smallest), computed for all generators at
once instead of one Qhull call per cell:

1. **Lifting.** The power diagram of (x_i, w_i) is the projection of the lower convex
   hull of the lifted points (x_i, |x_i|^2 - w_i) in 4-D (the regular triangulation):
   each lower facet (a tetrahedron of four generators) is a power vertex
   v = -n_xyz / (2 n_4) of its plane n . (x, z) + e = 0, and the cell of x_i is the
   convex hull of the power vertices of the facets that contain x_i.
2. **Clipping by mirrors.** For a parent facet F, the mirror image of x_i across F
   with the same weight is never nearer (in power) than x_i to a point inside the
   parent (the point and x_i lie on the same side), and always nearer to a point
   beyond F. So with the mirrors of x_i across every facet its cell reaches, the
   power cell of x_i in the augmented diagram is exactly its cell clipped to the parent.
   Mirrors are added where a cell's vertex lies beyond a facet and the hull is built
   again (:func:`power_cells` iterates until no vertex is outside the parent). Eight
   distant corner points keep every cell bounded meanwhile.
3. **Measures.** Each face of cell i (shared with generator j, or with a mirror: the
   parent's boundary) is the polygon of the power vertices of the tetrahedra around the
   edge (i, j), ordered by angle in the bisector plane; fans from the face centre and
   the cell's vertex mean give the volume, the centroid and each face's area.

The caller (:func:`breakage_plugin.fragmentation.fragment_polyhedron`) keeps the mirror
set from one Newton iteration to the next, so a diagram usually costs one 4-D hull.
Coordinates are the parent's normalized ones (:class:`breakage_plugin.laguerre._Parent`).
Works on numpy 1.24 / scipy 1.10 and on current releases.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .laguerre import _Diagram

_VIOLATION_TOL = 1e-9       # normalized units: a cell vertex beyond a parent facet by more asks for a mirror
_FAR = 20.0                 # corner points at this many parent diameters keep every cell bounded
_MAX_ROUNDS = 8
_NEAR = 0.0                 # a cell vertex this close to a facet (parent diameters) keeps its mirror for the next call
#                             (measured: 0.02 and 0.005 made the next hulls larger and a fragmentation 1.3-1.5 x slower)
_PAIRS = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])


class PowerDiagramError(RuntimeError):
    """The lifted hull could not give the diagram (degenerate input): use the per-cell method."""


def initial_mirrors(parent, x) -> set:
    """(generator, facet) pairs to mirror at first: each generator across the facets nearer to it
    than twice the distance to its nearest other generator (the rest is found by iteration)."""
    a, b = parent.halfspaces[:, :3], parent.halfspaces[:, 3]
    dist = -(x @ a.T + b)                                  # (n, F), >= 0 inside
    if x.shape[0] > 1:
        d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=2)
        np.fill_diagonal(d2, np.inf)
        near = np.sqrt(d2.min(axis=1))
    else:
        near = np.full(1, np.inf)
    i, f = np.nonzero(dist <= 2.0 * near[:, None])
    return set(zip(i.tolist(), f.tolist()))


def _lifted_hull(parent, x, w, mirrors):
    a, b = parent.halfspaces[:, :3], parent.halfspaces[:, 3]
    n = x.shape[0]
    pairs = np.array(sorted(mirrors), dtype=int).reshape(-1, 2)
    gi, fi = pairs[:, 0], pairs[:, 1]
    xm = x[gi] - 2.0 * (((x[gi] * a[fi]).sum(axis=1) + b[fi]))[:, None] * a[fi]
    corners = _FAR * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    pts = np.vstack([x, xm, corners])
    wts = np.concatenate([w, w[gi], np.zeros(8)])
    lifted = np.hstack([pts, ((pts ** 2).sum(axis=1) - wts)[:, None]])
    try:
        hull = ConvexHull(lifted)
    except QhullError as exc:
        raise PowerDiagramError(f"Qhull failed on the lifted points: {str(exc).splitlines()[0]}") from exc
    eq = hull.equations
    lower = eq[:, 3] < -1e-12
    tets = hull.simplices[lower]
    verts = -eq[lower, :3] / (2.0 * eq[lower, 3:4])
    return pts, tets, verts, pairs


def _edges(tets, n):
    """(a, b, t) for every tetrahedron t and every ordered edge a -> b of it with a a real
    generator: the power vertex of t lies on the face of cell a towards point b."""
    T = tets.shape[0]
    ea = np.concatenate([tets[:, _PAIRS[:, 0]].ravel(), tets[:, _PAIRS[:, 1]].ravel()])
    eb = np.concatenate([tets[:, _PAIRS[:, 1]].ravel(), tets[:, _PAIRS[:, 0]].ravel()])
    et = np.tile(np.repeat(np.arange(T), 6), 2)
    real = ea < n
    return ea[real], eb[real], et[real]


def _cross(a, b):
    """Row-wise cross product of (k, 3) arrays (np.cross is several times slower on these sizes)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _group_sum(groups, values, size):
    """Row sums of ``values`` (k, 3) per group label (np.add.at, but by bincount: faster)."""
    return np.stack([np.bincount(groups, weights=values[:, j], minlength=size) for j in range(3)], axis=1)


def _diagram(pts, verts, ea, eb, et, n, pairs):
    """(diagram of the n real cells, the mirror pairs whose face has an area: the facets each cell touches)."""
    vols = np.zeros(n)
    cents = np.full((n, 3), np.nan)
    if ea.size == 0:
        return _Diagram(vertices=[None] * n, volumes=vols, centroids=cents,
                        neighbours=[np.zeros(0, dtype=int)] * n, areas=[None] * n), set()
    # faces: the groups of equal (a, b); a face's vertices ordered by angle about its mean, in its plane
    key = ea.astype(np.int64) * pts.shape[0] + eb
    order = np.argsort(key, kind="stable")
    key, ea, eb, et = key[order], ea[order], eb[order], et[order]
    first = np.r_[True, key[1:] != key[:-1]]
    start = np.flatnonzero(first)
    gid = np.cumsum(first) - 1
    G = start.size
    V = verts[et]
    fmean = _group_sum(gid, V, G) / np.bincount(gid, minlength=G)[:, None]
    u = pts[eb[start]] - pts[ea[start]]
    u /= np.linalg.norm(u, axis=1)[:, None]
    helper = np.where(np.abs(u[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = _cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = _cross(u, e1)
    rel = V - fmean[gid]
    ang = np.arctan2((rel * e2[gid]).sum(axis=1), (rel * e1[gid]).sum(axis=1))
    o2 = np.lexsort((ang, gid))
    gid, ea, V = gid[o2], ea[o2], V[o2]
    nxt = np.arange(gid.size) + 1
    last = np.r_[gid[1:] != gid[:-1], True]
    nxt[last] = start[gid[last]]                           # close the polygon
    # the apex of the face pyramids of a cell: its vertex mean (inside the convex cell)
    cmean = _group_sum(ea, V, n) / np.maximum(np.bincount(ea, minlength=n), 1)[:, None]
    m = fmean[gid]
    va, vb = V, V[nxt]
    cr = _cross(va - m, vb - m)
    tet = np.abs(((m - cmean[ea]) * cr).sum(axis=1)) / 6.0
    vols = np.bincount(ea, weights=tet, minlength=n)
    csum = _group_sum(ea, tet[:, None] * (cmean[ea] + m + va + vb) / 4.0, n)
    ok = vols > 0
    cents[ok] = csum[ok] / vols[ok, None]
    face_area = np.bincount(gid, weights=0.5 * np.sqrt((cr ** 2).sum(axis=1)), minlength=G)
    fa, fb = ea[np.searchsorted(gid, np.arange(G))], eb[start]
    vertices, neighbours, areas = [None] * n, [np.zeros(0, dtype=int)] * n, [None] * n
    bounds = np.searchsorted(ea, np.arange(n + 1))          # ea is sorted by cell (the key's major part)
    fbounds = np.searchsorted(fa, np.arange(n + 1))
    for i in range(n):
        if bounds[i + 1] > bounds[i] and ok[i]:
            vertices[i] = V[bounds[i]:bounds[i + 1]]
            sel = slice(fbounds[i], fbounds[i + 1])
            keep = (fb[sel] < n) & (face_area[sel] > 0.0)
            neighbours[i] = fb[sel][keep]
            areas[i] = face_area[sel][keep]
    # the mirror k (point n + k) of generator i across facet F bounds cell i on F when their face has an area
    own = (fb >= n) & (fb < n + len(pairs)) & (face_area > 0.0)
    k = fb[own] - n
    touching = {(int(i), int(pairs[j][1])) for i, j in zip(fa[own], k) if pairs[j][0] == i}
    return _Diagram(vertices=vertices, volumes=vols, centroids=cents, neighbours=neighbours, areas=areas), touching


def power_cells(parent, x, w, mirrors=None, min_volume=None):
    """(diagram, mirror set) of generators ``x`` (n, 3) with weights ``w`` in the normalized parent.

    The diagram is a :class:`breakage_plugin.laguerre._Diagram` (cell vertices, possibly
    repeated; volumes; centroids; neighbour generators and shared face areas), None for the
    cells of hidden generators. ``mirrors``: the (generator, facet) pairs to start from, e.g.
    those a previous call returned (default :func:`initial_mirrors`); the set returned holds
    the pairs whose facet the cell touches (the next call's start).
    With ``min_volume``, returns (None, mirrors) if a cell is empty or smaller. Raises
    :class:`PowerDiagramError` when the lifted hull fails or does not settle.
    """
    x = np.asarray(x, dtype=float)
    w = np.asarray(w, dtype=float)
    n = x.shape[0]
    mirrors = set(initial_mirrors(parent, x) if mirrors is None else mirrors)
    a, b = parent.halfspaces[:, :3], parent.halfspaces[:, 3]
    for _ in range(_MAX_ROUNDS):
        pts, tets, verts, pairs = _lifted_hull(parent, x, w, mirrors)
        beyond = verts @ a.T + b                               # (tetrahedra, facets), > 0 outside the parent
        # a power vertex beyond a parent facet: its real generators need their mirror across it
        need = _pairs_where(beyond > _VIOLATION_TOL, tets, n) - mirrors
        if not need:
            break
        mirrors |= need
    else:
        raise PowerDiagramError(f"cells still leave the parent after {_MAX_ROUNDS} rounds of mirrors")
    ea, eb, et = _edges(tets, n)
    diagram, touching = _diagram(pts, verts, ea, eb, et, n, pairs)
    # start of the next call (weights change a little): the facets touched, and those nearly reached
    keep = touching | _pairs_where(beyond > -_NEAR, tets, n)
    if min_volume is not None and not diagram.volumes.min() >= min_volume:
        return None, keep
    return diagram, keep


def _pairs_where(mask, tets, n) -> set:
    """(real generator, facet) pairs of the tetrahedra and facets where ``mask`` (T, F) holds."""
    t_sel, facets = np.nonzero(mask)
    gens = tets[t_sel]
    sel = gens < n
    return set(zip(gens[sel].tolist(), np.repeat(facets, 4)[sel.ravel()].tolist()))
