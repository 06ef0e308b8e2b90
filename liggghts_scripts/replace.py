"""A broken rock body's fragments, ready for LIGGGHTS (numpy + scipy; docs/engines.md).

The same placement rules as the YADE scenes (yade_scripts/breakage/replace.py, there for YADE's
bodies): the cells of ``breakage_plugin.fragment_polyhedron`` tile the parent; one of them may be
the fines lump (not simulated); a cell smaller than the minimum fragment size goes to the fines;
every cell is scaled by 1 - ``gap_rel`` about its vertex mean (neighbours do not touch), then
clipped against whatever lies inside the parent's cell but is not the parent: a sphere (bed
sphere, drop-weight ball, a ball of another rock body) by the plane tangent to it on the side of
the parent (normal from the sphere's centre towards the parent's centroid), a wall by its
plane, a fragment made earlier in the same batch (:func:`batch_obstacles`) by the plane normal
to the line of centroids at its deepest reach into the cell. A cell clipped below ``crush_fraction`` of its volume is crushed: its mass goes to the
fines. Mass is exact: fragment k has m_k = M V_cell,k / V_parent, the mass of its whole cell,
at the clipped cell's centroid and with its inertia scaled to m_k (the density factor is
recorded); the fines get M - fsum(m_k). Motion: the parent's rigid-body field, v_k = v + w x
(c_k - c), w_k = w. The fragment's balls lie inside its clipped cell, so they overlap nothing.
Clipping moves a centroid away from the obstacle and keeps the whole cell's mass there, so the
fragments and the fines can hold more kinetic + potential energy than the parent did: the excess
is taken from the fragments' kinetic energy, their velocities and spins scaled by one factor
(:func:`never_add_energy`, item 6 of yade_scripts/breakage/replace.py), so a replacement never adds
mechanical energy. Where that kinetic energy cannot pay (a parent at rest), the cells are placed again
keeping their potential energy (item 7 there): ``fragments_of(..., potential_kept=True)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

from yade_scripts.breakage import clip
from yade_scripts.breakage.clump_geometry import mass_properties

from .bodies import NewBody


@dataclass
class Obstacle:
    """A sphere (centre, radius), a plane (normal inward, offset) or a convex polytope (vertices: a
    fragment made earlier in the same batch, not in LIGGGHTS yet) near the parent."""

    kind: str
    centre: np.ndarray = None
    radius: float = 0.0
    normal: np.ndarray = None
    offset: float = 0.0
    vertices: np.ndarray = None

    def clip(self, verts, parent_centroid):
        """(vertices or None, clipped?) of a convex cell against this obstacle (module doc)."""
        if self.kind == "polytope":   # by the plane normal to the line of centroids, at its deepest reach
            n = np.asarray(parent_centroid, dtype=float) - self.vertices.mean(axis=0)
            norm = float(np.linalg.norm(n))
            n = n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
            h = clip.max_projection_in_intersection(verts, self.vertices, n)
            if h is None:
                return verts, False
        elif self.kind == "sphere":
            if clip.distance_point_polytope(self.centre, verts) >= self.radius:
                return verts, False
            n = np.asarray(parent_centroid, dtype=float) - self.centre
            norm = float(np.linalg.norm(n))
            n = n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
            h = float(n @ self.centre) + self.radius
        else:
            n, h = self.normal, self.offset
            if np.all(verts @ n >= h):
                return verts, False
        size = float(np.ptp(verts, axis=0).max())
        return clip.clip_keep_above(verts, n, h + 1e-9 * size), True


@dataclass
class Replacement:
    """The fragments of one parent and its mass balance (kg)."""

    bodies: list = field(default_factory=list)    # NewBody, in cell order
    fragment_masses_kg: list = field(default_factory=list)
    fines_mass_kg: float = 0.0
    crushed_mass_kg: float = 0.0
    fines_lump_mass_kg: float = 0.0
    n_clipped: int = 0
    max_density_factor: float = 1.0
    potential_kept: bool = False          # placed again keeping each clipped cell's potential energy
    fines_own_mass_kg: float = 0.0        # fines placed at their own centroid (the parts clipped away)
    fines_own_moment_kg_m: float = 0.0    # their sum of m z

    def fines_potential_j(self, g: float, parent_z_m: float) -> float:
        """m g z of the fines: the parts clipped away at their own centroids, the rest at the parent's."""
        return g * ((self.fines_mass_kg - self.fines_own_mass_kg) * parent_z_m + self.fines_own_moment_kg_m)


def obstacles_near(verts, atoms, exclude_body: int, planes) -> list:
    """The spheres (atoms not of the parent's multisphere body ``exclude_body``, of every process, in
    tag order) whose bounding box meets the parent cell's, and every wall plane."""
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    r = atoms.r
    near = np.all((atoms.x + r[:, None] >= lo) & (atoms.x - r[:, None] <= hi), axis=1) & (atoms.body != exclude_body)
    rows = atoms.gather(near, "x", "r")
    out = [Obstacle("sphere", centre=row[1:4].copy(), radius=float(row[4])) for row in rows]
    out += [Obstacle("plane", normal=np.asarray(p.normal, dtype=float), offset=float(p.offset)) for p in planes]
    return out


def batch_obstacles(verts, made) -> list:
    """The fragments ``made`` earlier in the same batch (NewBody list) whose cell's box meets the box of
    the parent cell ``verts``, as polytopes: they are not in LIGGGHTS until the batch is inserted, and
    two pieces of a family refined at one step can have interpenetrating cells (the YADE scenes'
    ``replace.bodies_in_box``, docs/breakage-callback.md section 4)."""
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    cells = (np.asarray(b.vertices_m, dtype=float) for b in made)
    return [Obstacle("polytope", vertices=v) for v in cells if np.all(v.min(axis=0) <= hi) and np.all(v.max(axis=0) >= lo)]


def fragments_of(cells, cell_volumes_m3, fines_index, parent_mass_kg: float, density_kg_per_m3: float,
                 parent_centroid, velocity, omega, obstacles, min_size_m: float, crush_fraction: float,
                 parent_id: int, generation: int, gap_rel: float = 1e-6, potential_kept: bool = False) -> Replacement:
    """The NewBody list of a parent's cells (module doc). ``potential_kept`` (item 7 of
    yade_scripts/breakage/replace.py, for a replacement whose lift the parent's kinetic energy cannot
    pay): a clipped fragment keeps only its clipped cell's share of the mass, and the part clipped
    away goes to the fines at that part's own centroid, so the cell's potential energy is kept."""
    vols = [float(v) for v in cell_volumes_m3]
    v_parent = math.fsum(vols)
    c_p = np.asarray(parent_centroid, dtype=float)
    v_p, w_p = np.asarray(velocity, dtype=float), np.asarray(omega, dtype=float)
    res = Replacement(potential_kept=potential_kept)
    for k, cell in enumerate(cells):
        m_k = parent_mass_kg * vols[k] / v_parent
        if k == fines_index:
            res.fines_lump_mass_kg += m_k
            continue
        if (6.0 * vols[k] / math.pi) ** (1.0 / 3.0) < min_size_m:
            continue
        cell = np.asarray(cell, dtype=float)
        mid = cell.mean(axis=0)
        verts = mid + (1.0 - gap_rel) * (cell - mid)
        reach = float(np.sqrt(((verts - mid) ** 2).sum(axis=1)).max())
        whole = verts
        clipped = False
        for ob in obstacles:
            if ob.kind == "sphere" and float(np.linalg.norm(ob.centre - mid)) >= ob.radius + reach:
                continue
            verts, was = ob.clip(verts, c_p)
            if verts is None:
                break
            clipped |= was
        kept = float(ConvexHull(verts).volume) if verts is not None else 0.0
        if verts is None or kept < crush_fraction * vols[k]:
            res.crushed_mass_kg += m_k
            continue
        res.n_clipped += int(clipped)
        _, c_k, _ = mass_properties(verts)
        if potential_kept and clipped:
            whole_m3, c_whole, _ = mass_properties(whole)
            if kept < whole_m3:
                m_gone = m_k * (1.0 - kept / whole_m3)
                z_gone = (whole_m3 * c_whole[2] - kept * c_k[2]) / (whole_m3 - kept)
                res.crushed_mass_kg += m_gone
                res.fines_own_mass_kg += m_gone
                res.fines_own_moment_kg_m += m_gone * float(z_gone)
                m_k -= m_gone
        res.max_density_factor = max(res.max_density_factor, m_k / (density_kg_per_m3 * kept))
        res.bodies.append(NewBody(vertices_m=verts, mass_kg=m_k, velocity=tuple(v_p + np.cross(w_p, c_k - c_p)),
                                  omega=tuple(w_p), parent_id=parent_id, generation=generation + 1,
                                  volume_m3=m_k / density_kg_per_m3))
        res.fragment_masses_kg.append(m_k)
    res.fines_mass_kg = parent_mass_kg - math.fsum(res.fragment_masses_kg)
    return res


def instant_energy_j(body: NewBody, g: float) -> tuple[float, float]:
    """(kinetic, potential) energy (J) of a fragment as it will be inserted: m v^2 / 2 + w . I w / 2,
    I the inertia of its clipped cell at its mass (as ``bodies.RockBodies.insert`` gives LIGGGHTS),
    and m g z of the cell's centroid."""
    vol, c, g2 = mass_properties(body.vertices_m)
    inertia = (body.mass_kg / vol) * (np.trace(g2) * np.eye(3) - g2)
    v, w = np.asarray(body.velocity, dtype=float), np.asarray(body.omega, dtype=float)
    return 0.5 * body.mass_kg * float(v @ v) + 0.5 * float(w @ inertia @ w), body.mass_kg * g * float(c[2])


def never_add_energy(rep: Replacement, parent_mechanical_j: float, fines_mechanical_j: float, g: float,
                     energies=None) -> tuple:
    """Scale the fragments' velocities and spins of ``rep`` by one factor so that fragments + fines hold
    no more kinetic + potential energy than the parent (``parent_mechanical_j``) did; returns
    (energy taken (J), the factor). Nothing changes when they hold no more. ``energies``: the
    fragments' :func:`instant_energy_j`, where the caller has them already (the lift check).

    >>> cube = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    >>> r = Replacement(bodies=[NewBody(vertices_m=cube, mass_kg=2.0, velocity=(2.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0))])
    >>> take, factor = never_add_energy(r, parent_mechanical_j=3.0, fines_mechanical_j=0.0, g=0.0)
    >>> round(take, 12), round(factor ** 2, 12), r.bodies[0].velocity     # 4 J of kinetic energy against 3 J
    (1.0, 0.75, (1.7320508075688772, 0.0, 0.0))
    """
    energies = energies if energies is not None else [instant_energy_j(b, g) for b in rep.bodies]
    ke = math.fsum(e[0] for e in energies)
    excess = ke + math.fsum(e[1] for e in energies) + fines_mechanical_j - parent_mechanical_j
    if not (excess > 0.0 and ke > 0.0):
        return 0.0, 1.0
    take = min(excess, ke)
    factor = math.sqrt(max(ke - take, 0.0) / ke)
    for b in rep.bodies:
        b.velocity = tuple(float(x) * factor for x in b.velocity)
        b.omega = tuple(float(x) * factor for x in b.omega)
    return take, factor
