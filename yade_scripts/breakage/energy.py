"""Kinetic and stored elastic energy of a YADE scene, computed from bodies and interactions.

Runs inside YADE (imports yade lazily inside the functions that need it).

Elastic energy of one interaction (docs/breakage-callback.md):

* normal part ``|F_n| * lever``:
  - polyhedron-polyhedron, volumetric law F = kn V: retreating one body by t
    along the normal leaves the overlap I cut at t from its flat side, so
    U = kn int_0^delta V(t) dt = kn int_I (distance to the flat side) dx
    = F * (distance from the centroid of I to its flat side). The flat side is
    not known, so lever = min(top - n.c, n.c - bottom) over the intersection
    polytope I (vertices from scipy HalfspaceIntersection; c = YADE's contact
    point, the centroid of I). Exact for a flat face on either side (prism:
    delta/2; a vertex pushed into a face: delta/4); a vertex against a vertex
    is overestimated (delta/2 instead of delta/4).
  - ScGeom (sphere contacts, linear springs): 0.5 * penetrationDepth.
  - wall-polyhedron: 0.5 * the deepest vertex beyond the wall plane.
  YADE's own ``Law2_PolyhedraGeom_PolyhedraPhys_Volumetric.elasticEnergy()``
  returns 0.5 F^2 / kn, which has no energy units for the volumetric law (kn
  in N/m^3), and ``PolyhedraGeom.equivalentPenetrationDepth`` is V^(1/3) (or
  1e-8 for walls), not a depth.
* shear part ``0.5 * |F_s|^2 / ks`` (linear tangential spring), when ks > 0.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection


def vec(v) -> np.ndarray:
    return np.array([v[0], v[1], v[2]], dtype=float)


def world_vertices(body) -> np.ndarray:
    """(k, 3) world coordinates of a Polyhedra body's vertices, sorted by x, then y, then z.

    YADE lists them in the order of CGAL's hull, which can differ from one process to the
    next (docs/scenes.md, "Repeatability"); Qhull's results (fragments, contact levers)
    depend on the order of its input, so it gets them in this canonical order.
    """
    st = body.state
    pts = np.array([vec(st.pos + st.ori * v) for v in body.shape.v], dtype=float)
    return pts[np.lexsort(pts.T[::-1])]


def body_kinetic_energy_j(body) -> float:
    """0.5 m v^2 + 0.5 sum_k I_k w_k^2 (w in the body's principal frame)."""
    st = body.state
    if st.mass <= 0:
        return 0.0
    ke = 0.5 * st.mass * st.vel.squaredNorm()
    wl = st.ori.conjugate() * st.angVel
    ine = st.inertia
    ke += 0.5 * (ine[0] * wl[0] ** 2 + ine[1] * wl[1] ** 2 + ine[2] * wl[2] ** 2)
    return float(ke)


def kinetic_energy_j(O, ids=None) -> float:
    """Kinetic energy (J) of the given body ids (default: every body that is not fixed; a clump
    counts as one body, its members not)."""
    total = []
    bodies = (O.bodies[i] for i in ids) if ids is not None else O.bodies
    for b in bodies:
        if b is None:
            continue
        if ids is None and (not b.dynamic or b.isClumpMember):
            continue
        total.append(body_kinetic_energy_j(b))
    return math.fsum(total)


def scene_kinetic_energy_j() -> float:
    """Kinetic energy (J) of every moving body of the scene, YADE's own C++ sum
    (``utils.kineticEnergy``: translation and rotation; a clump through its members, which
    carry its exact mass and inertia), instead of a Python loop over thousands of bed spheres."""
    from yade import utils
    return float(utils.kineticEnergy())


def _halfspaces(points: np.ndarray) -> np.ndarray:
    return ConvexHull(points).equations   # rows (a, b): a.x + b <= 0 inside


def _intersection_widths(verts_a: np.ndarray, verts_b: np.ndarray, interior_point):
    """(facet normals of the intersection I of two convex polytopes, the projections of I's vertices
    on them, the interior point) or None if I cannot be built (the point is not strictly inside
    both, or Qhull fails on a degenerate sliver: no measurable overlap)."""
    try:
        hs = np.vstack([_halfspaces(verts_a), _halfspaces(verts_b)])
        p = np.asarray(interior_point, dtype=float)
        if not np.all(hs[:, :3] @ p + hs[:, 3] < 0):
            return None
        pts = HalfspaceIntersection(hs, p).intersections
        normals = ConvexHull(pts).equations[:, :3]
    except Exception:
        return None
    return normals, pts @ normals.T, p


def intersection_lever_m(verts_a: np.ndarray, verts_b: np.ndarray, normal, interior_point) -> float:
    """min(top - n.c, n.c - bottom) (m) of the intersection I of two convex polytopes.

    The direction n is the facet normal of I across which I is thinnest (for a
    thin overlap that is the contact plane's normal; YADE's ``normal`` is only
    used as a fallback, since a tilt of a fraction of a degree inflates the
    extent of a wide, thin overlap). ``interior_point`` c: the centroid of I
    (YADE's contact point). Returns 0 if I cannot be built (no overlap, degenerate).
    """
    got = _intersection_widths(verts_a, verts_b, interior_point)
    if got is None:
        return 0.0
    normals, proj, p = got
    k = int(np.argmin(proj.max(axis=0) - proj.min(axis=0)))
    pr = proj[:, k]
    pc = float(p @ normals[k])
    return float(max(min(pr.max() - pc, pc - pr.min()), 0.0))


def intersection_depth_m(verts_a: np.ndarray, verts_b: np.ndarray, interior_point) -> float:
    """Penetration depth (m) of two overlapping convex polytopes: the width of their intersection I
    across the facet normal of I along which I is thinnest.

    For a flat overlap this is the normal approach delta; for a vertex pushed into a face it is the
    vertex's depth below the face (the cap's height). YADE's ``equivalentPenetrationDepth`` is
    V^(1/3) instead, which for a wide flat overlap of area A is (A delta)^(1/3), far above delta.
    ``interior_point``: a point inside I (YADE's contact point, the centroid of I). 0 if I cannot
    be built (no overlap, degenerate sliver).
    """
    got = _intersection_widths(verts_a, verts_b, interior_point)
    if got is None:
        return 0.0
    proj = got[1]
    return float(max((proj.max(axis=0) - proj.min(axis=0)).min(), 0.0))


def contact_lever_m(O, inter) -> float:
    """Elastic energy / normal force (m) of a real interaction (see the module docstring)."""
    import yade

    g = inter.geom
    if isinstance(g, yade.ScGeom):
        return 0.5 * max(float(g.penetrationDepth), 0.0)
    if isinstance(g, yade.PolyhedraGeom):
        if not g.penetrationVolume > 0 or not g.equivalentPenetrationDepth > 0:
            return 0.0
        b1, b2 = O.bodies[inter.id1], O.bodies[inter.id2]
        s1, s2 = b1.shape, b2.shape
        if isinstance(s1, yade.Polyhedra) and isinstance(s2, yade.Polyhedra):
            return intersection_lever_m(world_vertices(b1), world_vertices(b2), vec(g.normal), vec(g.contactPoint))
        if isinstance(s1, yade.Wall) and isinstance(s2, yade.Polyhedra):
            n = np.zeros(3)
            n[s1.axis] = 1.0
            plane = float(vec(b1.state.pos)[s1.axis])
            verts = world_vertices(b2)
            side = 1.0 if vec(b2.state.pos)[s1.axis] >= plane else -1.0
            pen = side * (plane - verts[:, s1.axis])
            return 0.5 * max(float(pen.max()), 0.0)
        return 0.5 * float(g.penetrationVolume) ** (1.0 / 3.0)   # other shapes: V^(1/3) upper estimate
    return 0.0


def contact_elastic_energy_j(O, inter) -> float:
    """Stored elastic energy (J) of one real interaction: |Fn| lever + 0.5 |Fs|^2 / ks."""
    if not inter.isReal:
        return 0.0
    ph = inter.phys
    fn = getattr(ph, "normalForce", None)
    if fn is None:
        return 0.0
    fn_norm = float(fn.norm())
    e = 0.0
    if fn_norm > 0:
        e += fn_norm * contact_lever_m(O, inter)
    fs = getattr(ph, "shearForce", None)
    ks = float(getattr(ph, "ks", 0.0) or 0.0)
    if fs is not None and ks > 0:
        e += 0.5 * float(fs.squaredNorm()) / ks
    return e


def elastic_energy_j(O, interactions=None) -> float:
    """Stored elastic energy (J) of the given interactions (default: every real interaction)."""
    inters = O.interactions if interactions is None else interactions
    return math.fsum(contact_elastic_energy_j(O, i) for i in inters if i.isReal)


def interactions_of(O, ids) -> list:
    """Real interactions touching any of the body ids (each once)."""
    seen = set()
    out = []
    for bid in sorted(set(ids)):
        b = O.bodies[bid]
        if b is None:
            continue
        for i in b.intrs():
            key = (i.id1, i.id2)
            if key in seen or not i.isReal:
                continue
            seen.add(key)
            out.append(i)
    return out
