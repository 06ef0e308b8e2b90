"""A fragment cell as a clump of spheres with the cell's exact mass and inertia (numpy + scipy, no yade).

A clump fragment has two kinds of members (docs/breakage-callback.md, "Fragment representations"):

* **contact spheres** inside the (clipped) cell: the largest ball centred on one of its
  principal axes and, along each axis that is long enough, the ball that reaches farthest
  at either end (:func:`contact_spheres`). They lie inside the cell,
  so they touch neither a neighbouring fragment nor a body the parent touched, and give
  the clump the cell's extent. They carry a negligible share of the mass
  (:data:`CONTACT_MASS_SHARE`).
* **six mass points** that take no part in contacts (YADE ``bounded=False``): tiny
  spheres at c_g +- s_j e_j (:func:`mass_points`), placed so that the clump's total mass,
  centroid and inertia tensor equal those of the cell exactly (the cell's mass M, its
  volume centroid c, and its inertia tensor scaled to M).

Why mass points: YADE computes a clump's mass, centroid, principal frame and inertia
from its members' volumes and densities (``Clump::updateProperties``) and keeps the
members' offsets in that frame, so a clump cannot be given another inertia afterwards.
With second moments G = int (x - c)(x - c)^T dm, the members give G_mem and the points
must give G_pts = G_cell - G_mem - (own inertia of the points); six points of mass
m_g = (M - M_mem) / 6 at c_g +- s_j e_j give 6 m_g d d^T + 2 m_g sum_j s_j^2 e_j e_j^T
(d = c_g - c), so e_j, s_j follow from the eigen-decomposition of
G_pts / m_g - 6 d d^T, positive definite whenever the contact spheres are light.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull

#: share of the fragment's mass given to its contact spheres (the rest is in the six mass points)
CONTACT_MASS_SHARE = 1e-3
#: radius of a mass point, as a fraction of the cell's largest inscribed radius (its own inertia is included exactly)
MASS_POINT_RADIUS_FRACTION = 1e-3


def _cross(a, b):
    """Row-wise cross product of (k, 3) arrays (np.cross is several times slower on small arrays)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def mass_properties(verts, hull=None) -> tuple[float, np.ndarray, np.ndarray]:
    """(volume V (m^3), centroid c (m), second moment G = int (x - c)(x - c)^T dV (m^5)) of a convex polytope.

    Tetrahedra fan from an interior point: for a tetrahedron of vertices v_0..v_3 (about any
    origin) and volume V_t, int x x^T dV = V_t / 20 (sum_i v_i v_i^T + s s^T), s = sum_i v_i.
    The inertia tensor per unit density is tr(G) E - G. ``hull``: its ConvexHull, if at hand.
    """
    v = np.asarray(verts, dtype=float)
    hull = hull if hull is not None else ConvexHull(v)
    o = v[hull.vertices].mean(axis=0)
    tri = v[hull.simplices] - o                      # (T, 3, 3), the fourth vertex is the origin o
    vol = np.abs(np.einsum("ij,ij->i", tri[:, 0], _cross(tri[:, 1], tri[:, 2]))) / 6.0
    V = float(vol.sum())
    s = tri.sum(axis=1)                              # the origin vertex adds nothing
    c_rel = (vol[:, None] * s / 4.0).sum(axis=0) / V
    outer = np.einsum("tki,tkj->tij", tri, tri) + np.einsum("ti,tj->tij", s, s)
    g_origin = np.einsum("t,tij->ij", vol / 20.0, outer)
    G = g_origin - V * np.outer(c_rel, c_rel)
    return V, o + c_rel, 0.5 * (G + G.T)


_SCAN = {}


def _scan_fractions(n: int) -> np.ndarray:
    """Positions -0.95 ... 0.95 of the candidate centres along an axis (cached: linspace is slow to call)."""
    f = _SCAN.get(n)
    if f is None:
        f = _SCAN[n] = np.linspace(-0.95, 0.95, n)
    return f


def contact_spheres(verts, centroid, g_unit, hull, max_spheres: int = 7, min_radius_fraction: float = 0.3,
                    n_scan: int = 21):
    """(centres (k, 3), radii (k,)) of the contact spheres of a convex cell, k <= ``max_spheres``.

    Candidate centres lie on the cell's three principal axes through its centroid (``n_scan``
    points per axis across its extent); a candidate's radius is its distance to the nearest
    facet plane, so every sphere lies inside the cell. The largest candidate ball comes first
    (near the Chebyshev ball for compact cells); then, longest axis first and at either end,
    the candidate that reaches farthest along the axis (t + r) among those of radius at least
    ``min_radius_fraction`` of the first, if it sticks out of the first ball.
    """
    v = np.asarray(verts, dtype=float)
    hs = hull.equations
    lam, vec = np.linalg.eigh(g_unit)
    axes = vec[:, np.argsort(lam)[::-1]].T                       # longest first
    rel = v - centroid
    reach_pos, reach_neg = (rel @ axes.T).max(axis=0), -(rel @ axes.T).min(axis=0)
    frac = _scan_fractions(n_scan)
    t = np.where(frac[None, :] >= 0, frac[None, :] * reach_pos[:, None], frac[None, :] * reach_neg[:, None])
    pts = centroid + t[:, :, None] * axes[:, None, :]            # (3, n_scan, 3)
    r = -(pts.reshape(-1, 3) @ hs[:, :3].T + hs[:, 3]).max(axis=1).reshape(3, n_scan)
    k0 = np.unravel_index(int(np.argmax(r)), r.shape)
    c0, r0 = pts[k0], float(r[k0])
    if not r0 > 0:
        raise ValueError("no interior point: the cell is empty or flat")
    centres, radii = [c0], [r0]
    for j in range(3):
        for side in (frac > 0, frac < 0):
            if len(centres) >= max_spheres:
                break
            ok = side & (r[j] >= min_radius_fraction * r0)
            if not ok.any():
                continue
            score = np.where(ok, np.abs(t[j]) + r[j], -np.inf)
            k = int(np.argmax(score))
            if np.linalg.norm(pts[j, k] - c0) + r[j, k] > 1.05 * r0:   # sticks out of the first ball
                centres.append(pts[j, k])
                radii.append(float(r[j, k]))
    return np.array(centres), np.array(radii)


def sphere_second_moment(centres, masses, radii, about) -> np.ndarray:
    """G (kg m^2) of solid spheres about the point ``about``: sum m (p - a)(p - a)^T + (m r^2 / 5) E."""
    d = np.asarray(centres, dtype=float) - np.asarray(about, dtype=float)
    m = np.asarray(masses, dtype=float)
    r = np.asarray(radii, dtype=float)
    return (d * m[:, None]).T @ d + np.eye(3) * float((0.2 * m * r * r).sum())


def mass_points(mass_kg: float, centroid, g_cell_kg_m2, member_centres, member_masses, member_radii,
                point_radius_m: float):
    """(positions (6, 3), mass of each point) so that members + points have the cell's mass, centroid and G.

    ``g_cell_kg_m2``: the cell's second moment about its centroid, for its mass (kg m^2).
    Raises ValueError if the members are too heavy for a positive solution (see the module doc).
    """
    c = np.asarray(centroid, dtype=float)
    mm = np.asarray(member_masses, dtype=float)
    m_mem = float(mm.sum())
    m_g = (mass_kg - m_mem) / 6.0
    if not m_g > 0:
        raise ValueError(f"contact spheres ({m_mem} kg) are not lighter than the fragment ({mass_kg} kg)")
    s_mem = (mm[:, None] * np.asarray(member_centres, dtype=float)).sum(axis=0)
    c_g = (mass_kg * c - s_mem) / (6.0 * m_g)
    d = c_g - c
    g_pts = (np.asarray(g_cell_kg_m2, dtype=float) - sphere_second_moment(member_centres, mm, member_radii, c)
             - np.eye(3) * 6.0 * 0.2 * m_g * point_radius_m ** 2)
    q = g_pts / m_g - 6.0 * np.outer(d, d)
    lam, vec = np.linalg.eigh(0.5 * (q + q.T))
    if lam.min() < 0.0:
        raise ValueError(f"no positive mass-point solution (eigenvalues {lam})")
    s = np.sqrt(lam / 2.0)
    pts = [c_g + sign * s[j] * vec[:, j] for j in range(3) for sign in (1.0, -1.0)]
    return np.array(pts), m_g


def clump_layout(verts, mass_kg: float, max_spheres: int = 5, member_density_kg_per_m3: float | None = None,
                 hull=None, mass_verts=None):
    """Everything needed to build a clump fragment of the convex cell ``verts`` with mass ``mass_kg``.

    Returns a dict: ``centres``/``radii`` of the contact spheres, ``member_density_kg_per_m3``
    (their common density), ``points`` (6, 3) and ``point_radius_m``/``point_density_kg_per_m3``
    of the mass points, and the targets ``centroid``, ``inertia_tensor_kg_m2`` (about the
    centroid, world axes), ``volume_m3`` of the cell. Members and points together have
    exactly the cell's mass, centroid and inertia tensor (to rounding).
    ``member_density_kg_per_m3``: the contact spheres' density (default: they carry
    :data:`CONTACT_MASS_SHARE` of the mass); ``hull``: the cell's ConvexHull, if at hand.
    ``mass_verts``: another convex cell whose centroid and inertia the clump takes (its contact
    spheres still inside ``verts``): a clipped cell that keeps its whole cell's mass where it was
    (replace.py, item 7). Raises ValueError where the mass points cannot reach them.
    """
    v = np.asarray(verts, dtype=float)
    hull = hull if hull is not None else ConvexHull(v)
    V, c, G_unit = mass_properties(v, hull)
    centres, radii = contact_spheres(v, c, G_unit, hull, max_spheres)
    if mass_verts is not None:
        V, c, G_unit = mass_properties(np.asarray(mass_verts, dtype=float))
    g_cell = G_unit * (mass_kg / V)
    vol_m = 4.0 / 3.0 * math.pi * radii ** 3
    rho_m = (CONTACT_MASS_SHARE * mass_kg / float(vol_m.sum()) if member_density_kg_per_m3 is None
             else float(member_density_kg_per_m3))
    r_pt = MASS_POINT_RADIUS_FRACTION * float(radii[0])
    pts, m_g = mass_points(mass_kg, c, g_cell, centres, rho_m * vol_m, radii, r_pt)
    return {"centres": centres, "radii": radii, "member_density_kg_per_m3": rho_m, "points": pts,
            "point_radius_m": r_pt, "point_density_kg_per_m3": m_g / (4.0 / 3.0 * math.pi * r_pt ** 3),
            "centroid": c, "inertia_tensor_kg_m2": np.trace(g_cell) * np.eye(3) - g_cell, "volume_m3": V}

