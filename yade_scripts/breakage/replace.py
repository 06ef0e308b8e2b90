"""Replace a broken rock body by its fragments (runs inside YADE).

Placement rules (docs/breakage-callback.md):

1. The fragments are the Laguerre cells of the parent (``breakage_plugin``),
   in world coordinates. One extra cell, the "fines lump" (target volume =
   the sampled fines volume), is cut with them and not simulated.
2. Every cell is scaled about its centroid by ``1 - gap_rel`` so neighbouring
   fragments do not touch at their shared faces (no zero-volume contacts,
   no stored energy between fragments).
3. A fragment that overlaps a body the parent was touching (ball, anvil,
   bed, other rocks) is clipped by the plane normal to that contact, at the
   deepest reach of the other body into it: the clipped fragment lies inside
   its cell and outside that body. The elastic energy the parent held in its
   contacts is therefore released at breakage (spent in fracture) and never
   handed to fragments; kinetic + elastic energy cannot grow. A fragment
   clipped to less than ``crush_fraction`` of its cell is crushed: its mass
   goes to the fines.
4. Mass is exact: fragment k gets m_k = M_parent * V_cell_k / V_parent, the
   mass of its whole cell, whatever clipping and the gap removed (its inertia
   is scaled by the same density factor); the fines get M_parent - fsum(m_k).
5. Fragments inherit the parent's rigid-body motion: v_k = v + w x (c_k - c),
   w_k = w.
6. Energy at the instant of the replacement (:class:`Replacement`): the parent's kinetic and
   potential energy (m g z, z from the bed's bottom) against the fragments' and the fines'
   (each fines cell at its centroid, moving with the parent's rigid field; its own spin is
   left out). Clipping moves a fragment's centroid away from the obstacle (up, on a bed), so
   the fragments' energy can exceed the parent's share: the excess is taken from the
   fragments' kinetic energy (their velocities scaled by one factor), so a replacement never
   adds mechanical energy (``energy_fix_j``).
7. Where that cannot be done, because the placement would lift more energy than the parent's kinetic
   energy can pay (a body at rest, or nearly, whose cells are clipped: a clump's cell reaches
   beyond its spheres, so grains that sit in its corners clip its progeny's cells deeply; measured:
   a refinement of pieces at rest in a quick-study crater lifted 0.14 to 27.6 J against 0.003 to
   0.3 J of kinetic energy, clipped cells at 1.3 to 2.0 times the rock's density), the cells are
   placed again keeping each clipped cell's potential energy exactly (up to the gap): a clump
   fragment takes its whole cell's mass, centroid and inertia with its contact spheres inside the
   clipped cell (as its parent did: a clump's mass is its cell's, its spheres fill less); where
   its mass points cannot reach that centroid, and for the other representations, the part
   clipped away goes to the fines at its own centroid (``crushed_mass_kg``). Only replacements that
   would lift take this second pass, so every other replacement is as in items 3-6.

Representations: ``"polyhedron"`` (the clipped cell) or ``"sphere"`` (the
largest ball inside the clipped cell, its Chebyshev ball, so spheres never
overlap each other nor outside bodies; mass again that of the whole cell, so
its density is raised by V_cell / V_ball; its velocity is the parent's field at
the ball's centre), or ``"clump"`` (a YADE clump of a few spheres inside the
clipped cell plus six mass points, with exactly the mass, centroid and inertia
tensor of the clipped cell at the whole cell's mass: ``clump_geometry``).
``"polyhedron_above"`` keeps polyhedra for cells larger than ``sphere_below_m``
and uses ``small_representation`` ("sphere" or "clump") below.

A fragment's spin is set through its angular momentum too: YADE integrates an
aspherical body (polyhedron, clump) from ``state.angMom`` and overwrites an
``angVel`` set alone (measured: the spin was lost at the first step).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

import yade
from yade import Vector3
from yade.wrapper import FrictMat, Polyhedra, Sphere, Wall

from breakage_plugin.geometry import tipping_resistance

from . import clip
from .clump_geometry import CONTACT_MASS_SHARE, clump_layout
from .energy import vec, world_vertices
from ..polyhedron_body import polyhedron
from ..registry import RockInfo

REPRESENTATIONS = ("polyhedron", "sphere", "clump", "polyhedron_above")
SMALL_REPRESENTATIONS = ("sphere", "clump")


@dataclass
class Replacement:
    parent_id: int
    fragment_ids: list = field(default_factory=list)
    fragment_masses_kg: list = field(default_factory=list)
    fines_mass_kg: float = 0.0
    crushed_mass_kg: float = 0.0       # part of fines_mass_kg: fragments clipped away at contacts
    fines_lump_mass_kg: float = 0.0    # part of fines_mass_kg: the fines cell
    n_clipped: int = 0
    max_density_factor: float = 1.0
    parent_kinetic_j: float = 0.0
    fragments_kinetic_j: float = 0.0   # after the fix (item 6 of the module doc)
    parent_potential_j: float = 0.0
    fragments_potential_j: float = 0.0
    fines_kinetic_j: float = 0.0
    fines_potential_j: float = 0.0
    energy_fix_j: float = 0.0          # kinetic energy taken from the fragments so that none is added
    velocity_scale: float = 1.0        # the factor their velocities were scaled by
    released_j: float = 0.0            # the parent's contact energy given to the fragments (release_j's share)
    potential_kept: bool = False       # item 7 of the module doc: placed again keeping each cell's potential energy
    release_speed_m_per_s: float = 0.0     # the speed of that radial expansion at the rms offset

    @property
    def mechanical_change_j(self) -> float:
        """(fragments + fines) - parent, kinetic + potential, after the fix: <= 0 up to rounding."""
        return (self.fragments_kinetic_j + self.fragments_potential_j + self.fines_kinetic_j
                + self.fines_potential_j - self.parent_kinetic_j - self.parent_potential_j)


def _d_eq(volume_m3: float) -> float:
    return (6.0 * volume_m3 / math.pi) ** (1.0 / 3.0)


def set_angular_velocity(state, w) -> None:
    """Give a body the angular velocity ``w`` (world frame), through its angular momentum as well:
    YADE's NewtonIntegrator advances aspherical bodies from ``angMom`` (world frame,
    R (I * (R^T w)) with I the principal inertia), so an ``angVel`` set alone is lost."""
    w = Vector3(*map(float, w))
    state.angVel = w
    wl = state.ori.conjugate() * w
    ine = state.inertia
    state.angMom = state.ori * Vector3(wl[0] * ine[0], wl[1] * ine[1], wl[2] * ine[2])


def _own_ids(registry, parent_id):
    return set(registry.contact_ids(parent_id)) if registry is not None and parent_id in registry else {parent_id}


def external_contacts(O, parent_id: int, fragment_like=(), registry=None):
    """[(other_id, normal from the other body towards the parent)] of every interaction of the parent
    (of its member spheres, for a clump)."""
    own = _own_ids(registry, parent_id)
    out = []
    for cid in sorted(own):
        for i in O.bodies[cid].intrs():
            other = i.id2 if i.id1 == cid else i.id1
            if other in own or other in fragment_like or O.bodies[other] is None:
                continue
            g = i.geom
            if g is None:
                n = None
            else:
                n = vec(g.normal)
                if i.id1 == cid:     # YADE's normal points from id1 to id2
                    n = -n
            out.append((other, n))
    return out


def bodies_in_box(O, lo, hi, skip=()) -> list:
    """Ids of the bodies whose bounding box meets the box [lo, hi] (m), those in ``skip`` left out.

    A clump's cell reaches beyond its contact spheres, so a body can lie inside the cell of
    a clump without touching it; when that clump breaks, its fragments must be clipped
    against such bodies too (a fragment placed across a bed sphere was shot out at 256 m/s).
    A body appended since the collider last ran (a fragment of an earlier replacement of the same
    batch) has no bound yet: its box is taken from its shape (:func:`shape_box`), or pieces of two
    families refined at one step are placed into each other (docs/breakage-callback.md, section 4).
    Mass points (not bounded) have no contacts and are left out.
    A Python loop over the scene's bodies (a few ms per thousand).
    """
    out = []
    for b in O.bodies:
        if b is None or b.id in skip or b.isClump or not b.bounded:
            continue
        box = (b.bound.min, b.bound.max) if b.bound is not None else shape_box(b)
        if box is None:
            continue
        bmin, bmax = box
        if all(bmin[k] <= hi[k] and bmax[k] >= lo[k] for k in range(3)):
            out.append(b.id)
    return out


def shape_box(b):
    """(min, max) corners (m) of the axis-aligned box of a sphere or polyhedron body from its shape
    and position, for a body the collider has not bounded yet; None for another shape."""
    if isinstance(b.shape, Sphere):
        c, r = vec(b.state.pos), float(b.shape.radius)
        return c - r, c + r
    if isinstance(b.shape, Polyhedra):
        v = world_vertices(b)
        return v.min(axis=0), v.max(axis=0)
    return None


class _Obstacle:
    """A body the parent touched, prepared once per replacement for clipping its fragments."""

    def __init__(self, O, other_id, normal, parent_centroid):
        ob = O.bodies[other_id]
        shape = ob.shape
        self.kind = None
        pos = vec(ob.state.pos)
        if isinstance(shape, Polyhedra):
            self.kind = "polyhedron"
            self.verts = world_vertices(ob)
            self.hs = clip.halfspaces(self.verts)
            self.center = self.verts.mean(axis=0)
            self.radius = float(np.sqrt(((self.verts - self.center) ** 2).sum(axis=1)).max())
            n = normal if normal is not None else parent_centroid - pos
        elif isinstance(shape, Sphere):
            self.kind = "sphere"
            self.center, self.radius = pos, float(shape.radius)
            n = normal if normal is not None else parent_centroid - pos
        elif isinstance(shape, Wall):
            self.kind = "wall"
            ax = shape.axis
            side = 1.0 if parent_centroid[ax] >= pos[ax] else -1.0
            n = np.zeros(3)
            n[ax] = side
            self.h = side * pos[ax]
            self.center, self.radius = None, math.inf
        else:
            return
        self.n = np.asarray(n, dtype=float) / np.linalg.norm(n)

    def far_from(self, center, radius) -> bool:
        """True if the bounding spheres do not meet (walls: never far)."""
        return self.center is not None and float(np.linalg.norm(self.center - center)) >= self.radius + radius

    def clip(self, verts, hull):
        """(vertices or None if nothing is left, clipped?) of the fragment ``verts`` against this body."""
        if self.kind == "polyhedron":
            if clip.separated_by_a_facet(verts, self.hs) or clip.separated_by_a_facet(self.verts, hull.equations):
                return verts, False
            h = clip.max_projection_in_intersection(verts, self.verts, self.n)
            if h is None:
                return verts, False
        elif self.kind == "sphere":
            if clip.distance_point_polytope(self.center, verts, hull) >= self.radius:
                return verts, False
            h = float(self.n @ self.center) + self.radius
        elif self.kind == "wall":
            h = self.h
            if np.all(verts @ self.n >= h):
                return verts, False
        else:
            return verts, False
        size = float(np.ptp(verts, axis=0).max())
        return clip.clip_keep_above(verts, self.n, h + 1e-9 * size), True


def _sphere_material(O, body_mat, params, density_factor: float = 1.0):
    """A FrictMat with the lithology's E, nu, friction (sphere fragments; clump members: lighter)."""
    m = params["material"]
    mat = FrictMat(young=m["young_pa"], poisson=m["poisson"], density=m["density_kg_per_m3"] * density_factor,
                   frictionAngle=math.atan(m["friction_static"]), label="")
    O.materials.append(mat)
    return mat


def _make_polyhedron(O, verts, params, mat, volume_m3=None):
    try:
        from ..contact import rock_material
        mat = rock_material(params, _d_eq(volume_m3 if volume_m3 is not None else clip.volume_m3(verts)), O)
    except Exception:   # contact.py not present: fall back to the parent's material
        pass
    return polyhedron(mat, verts)


@dataclass
class _PendingClump:
    """A clump fragment laid out but not yet in the scene (YADE appends clumps as a whole)."""

    layout: dict
    member_mat: object
    point_mat: object
    local_vertices: np.ndarray = None   # world vertices of the clipped cell (stored in the clump frame)

    def bodies(self, mask):
        out = []
        for c, r in zip(self.layout["centres"], self.layout["radii"]):
            b = yade.utils.sphere(Vector3(*map(float, c)), float(r), material=self.member_mat, color=(0.8, 0.5, 0.3))
            b.mask = mask
            out.append(b)
        for p in self.layout["points"]:
            b = yade.utils.sphere(Vector3(*map(float, p)), self.layout["point_radius_m"], material=self.point_mat)
            b.bounded = False       # a mass point: no contacts
            out.append(b)
        return out


def cancel_contact_forces(O, parent_id: int, registry=None) -> None:
    """Take the parent's contact forces (normal + shear, from YADE's phys) off its partners.

    Needed when the replacement runs before NewtonIntegrator in the step: the forces of
    this step were already summed, and the parent's contacts would otherwise still push
    its partners (ball, anvil, bed) once after the parent is gone.
    """
    own = _own_ids(registry, parent_id)
    for cid in sorted(own):
        for i in O.bodies[cid].intrs():
            if not i.isReal:
                continue
            other = i.id2 if i.id1 == cid else i.id1
            ob = O.bodies[other]
            if other in own or ob is None or not ob.dynamic:
                continue
            f = i.phys.normalForce + getattr(i.phys, "shearForce", Vector3(0, 0, 0))
            f_on_other = f if other == i.id2 else -f
            O.forces.addF(other, -f_on_other)
            O.forces.addT(other, -(i.geom.contactPoint - ob.state.pos).cross(f_on_other))


def _fines_energy(m_kg, cell, c_p, v_p, w_p, g, at=None):
    """(kinetic, potential) energy (J) of a fines cell of mass ``m_kg`` at its centroid (or at the
    point ``at``), moving with the parent's rigid field (centroid c_p, velocity v_p, spin w_p); its
    own spin left out."""
    c = clip.centroid(np.asarray(cell, dtype=float)) if at is None else np.asarray(at, dtype=float)
    v = v_p + np.cross(w_p, c - c_p)
    return 0.5 * m_kg * float(v @ v), m_kg * g * float(c[2])


def _scale_motion(O, ids, factor: float) -> None:
    """Multiply the velocity and spin (and angular momentum) of bodies ``ids`` by ``factor``."""
    for bid in ids:
        s = O.bodies[bid].state
        s.vel = s.vel * factor
        set_angular_velocity(s, vec(s.angVel) * factor)


#: what the fragments get of the contact energy the parent held (``params["breakage"]["fragment_release"]``):
#: "parent" nothing (the default: it is fracture work, item 3 of the module doc); "contact_energy" their
#: mass share of it, as a radial expansion about their mass centre (:func:`release_energy`)
FRAGMENT_RELEASES = ("parent", "contact_energy")


def expansion_speed_m_per_s(masses_kg, velocities, offsets_m, energy_j: float) -> float:
    """The speed u of the expansion dv_k = u d_k / L (d_k: fragment k's offset from the fragments' mass
    centre, L their mass-weighted rms offset) that adds ``energy_j`` of kinetic energy to fragments
    moving at ``velocities``: 1/2 M u^2 + u sum m_k v_k.d_k / L = energy_j, the positive root. The
    expansion changes neither momentum (sum m_k d_k = 0) nor angular momentum about the mass centre
    (d_k x d_k = 0). 0 if there is nothing to give or no offset (one fragment).

    >>> round(expansion_speed_m_per_s([1.0, 1.0], [[0, 0, 0], [0, 0, 0]], [[-1, 0, 0], [1, 0, 0]], 4.0), 12)
    2.0
    """
    m = np.asarray(masses_kg, dtype=float)
    d = np.asarray(offsets_m, dtype=float).reshape(-1, 3)
    M = float(m.sum())
    L = _rms_offset_m(m, d)
    if not (energy_j > 0.0 and L > 0.0):
        return 0.0
    b = float((m * (np.asarray(velocities, dtype=float).reshape(-1, 3) * d).sum(axis=1)).sum()) / L
    return (-b + math.sqrt(b * b + 2.0 * M * energy_j)) / M


def _rms_offset_m(masses_kg: np.ndarray, offsets_m: np.ndarray) -> float:
    """L, the mass-weighted rms of the offsets (m) from the mass centre (0 without mass)."""
    M = float(masses_kg.sum())
    return math.sqrt(float((masses_kg * (offsets_m * offsets_m).sum(axis=1)).sum()) / M) if M > 0 else 0.0


def release_energy(O, ids, energy_j: float) -> float:
    """Give bodies ``ids`` ``energy_j`` of kinetic energy as a radial expansion about their mass centre
    (:func:`expansion_speed_m_per_s`); returns the speed u applied (m/s)."""
    if len(ids) < 2 or not energy_j > 0.0:
        return 0.0
    st = [O.bodies[i].state for i in ids]
    m = np.array([s.mass for s in st], dtype=float)
    c = np.array([vec(s.pos) for s in st], dtype=float)
    v = np.array([vec(s.vel) for s in st], dtype=float)
    d = c - (m[:, None] * c).sum(axis=0) / m.sum()
    u = expansion_speed_m_per_s(m, v, d, energy_j)
    if u > 0.0:
        L = _rms_offset_m(m, d)
        for s, dk in zip(st, d):
            s.vel = s.vel + Vector3(*map(float, u * dk / L))
    return u


def replace_body(O, registry, params: dict, parent_id: int, cells: list, fines_cell_index,
                 representation: str = "polyhedron", gap_rel: float = 1e-6, crush_fraction: float = 0.5,
                 min_size_m: float = 0.0, sphere_below_m: float = 0.0, sphere_mat=None,
                 before_newton: bool = False, cell_volumes_m3=None, small_representation: str = "sphere",
                 clump_max_spheres: int = 5, release_j: float = 0.0) -> Replacement:
    """Erase body ``parent_id`` and append its fragments (see the module docstring).

    ``cells``: list of (k, 3) world vertex arrays tiling the parent; ``fines_cell_index``:
    index of the fines lump in ``cells`` (or None); ``cell_volumes_m3``: their volumes, if
    known (else from their hulls). Cells whose equivalent diameter is below ``min_size_m``
    go to the fines too. ``release_j``: energy (J) the parent's contacts held that the fragments get
    as kinetic energy, their mass share of it (:data:`FRAGMENT_RELEASES`; 0: none). Returns a
    :class:`Replacement`.
    """
    if representation not in REPRESENTATIONS:
        raise ValueError(f"representation must be one of {REPRESENTATIONS}, got {representation!r}")
    if small_representation not in SMALL_REPRESENTATIONS:
        raise ValueError(f"small_representation must be one of {SMALL_REPRESENTATIONS}, got {small_representation!r}")
    pb = O.bodies[parent_id]
    pst = pb.state
    M = float(pst.mass)
    c_p = vec(pst.pos)
    v_p = vec(pst.vel)
    w_p = vec(pst.angVel)
    info = registry[parent_id]
    rho = info.density_kg_per_m3
    mask = O.bodies[registry.contact_ids(parent_id)[0]].mask
    cell_vols = ([float(v) for v in cell_volumes_m3] if cell_volumes_m3 is not None
                 else [clip.volume_m3(c) for c in cells])
    v_parent = math.fsum(cell_vols)
    touching = external_contacts(O, parent_id, registry=registry)
    if info.representation == "clump":     # its cell reaches beyond its contact spheres: what else is there
        seen = {o for o, _ in touching}
        touching += [(o, None) for o in bodies_in_box(O, np.min([c.min(axis=0) for c in cells], axis=0),
                                                      np.max([c.max(axis=0) for c in cells], axis=0),
                                                      _own_ids(registry, parent_id)) if o not in seen]
    obstacles = [ob for ob in (_Obstacle(O, other, n, c_p) for other, n in touching) if ob.kind is not None]
    from .energy import body_kinetic_energy_j
    g = float(params.get("gravity_m_per_s2", 9.81))
    member_mat = None

    def to_fines(m_k, cell=None, at=None):
        fines.append(m_k)
        ke, pe = _fines_energy(m_k, cell, c_p, v_p, w_p, g, at=at)
        res.fines_kinetic_j += ke
        res.fines_potential_j += pe

    for potential_kept in (False, True):    # item 7 of the module doc: the second pass only if the first lifts
        res = Replacement(parent_id=parent_id, parent_kinetic_j=body_kinetic_energy_j(pb),
                          parent_potential_j=M * g * c_p[2], potential_kept=potential_kept)
        new_bodies = []    # (body or _PendingClump, mass, representation, shape volume, clipped cell)
        fines = []
        placed_potential_j = []
        for k, cell in enumerate(cells):
            m_k = M * cell_vols[k] / v_parent
            if k == fines_cell_index:
                res.fines_lump_mass_kg += m_k
                to_fines(m_k, cells[k])
                continue
            if _d_eq(cell_vols[k]) < min_size_m:
                to_fines(m_k, cells[k])
                continue
            cell = np.asarray(cell, dtype=float)
            mid = cell.mean(axis=0)                       # inside the convex cell: scaling about it keeps inside
            verts = mid + (1.0 - gap_rel) * (cell - mid)
            reach = float(np.sqrt(((verts - mid) ** 2).sum(axis=1)).max())
            hull = ConvexHull(verts)
            whole, whole_m3 = verts, float(hull.volume)
            clipped = False
            for ob in obstacles:
                if ob.far_from(mid, reach):
                    continue
                verts, was = ob.clip(verts, hull)
                if verts is None:
                    break
                if was:
                    clipped = True
                    hull = ConvexHull(verts)
            vol_kept = float(hull.volume) if verts is not None else 0.0
            if verts is None or vol_kept < crush_fraction * cell_vols[k]:
                res.crushed_mass_kg += m_k
                to_fines(m_k, cells[k])
                continue
            res.n_clipped += int(clipped)
            rep = representation
            if rep == "polyhedron_above":
                rep = "polyhedron" if _d_eq(cell_vols[k]) >= sphere_below_m else small_representation
            lay = None
            if potential_kept and clipped and vol_kept < whole_m3:   # item 7
                if rep == "clump":
                    if member_mat is None:
                        member_mat = _sphere_material(O, pb.material, params, CONTACT_MASS_SHARE)
                    try:
                        lay = clump_layout(verts, m_k, clump_max_spheres, member_density_kg_per_m3=member_mat.density,
                                           hull=hull, mass_verts=whole)
                    except ValueError:      # its mass points cannot reach the whole cell's centroid
                        lay = None
                if lay is None:
                    m_gone = m_k * (1.0 - vol_kept / whole_m3)
                    at = (whole_m3 * clip.centroid(whole) - vol_kept * clip.centroid(verts)) / (whole_m3 - vol_kept)
                    res.crushed_mass_kg += m_gone
                    to_fines(m_gone, at=at)
                    m_k -= m_gone
            if rep == "polyhedron":
                body = _make_polyhedron(O, verts, params, pb.material, vol_kept)
                vol_shape = float(body.shape.GetVolume())
                body.state.inertia = body.shape.GetInertia() * (m_k / vol_shape)
            elif rep == "sphere":
                cen, r = clip.chebyshev_ball(verts)
                r *= 1.0 - gap_rel
                if not r > 0:
                    res.crushed_mass_kg += m_k
                    to_fines(m_k, cells[k])
                    continue
                if sphere_mat is None:
                    sphere_mat = _sphere_material(O, pb.material, params)
                body = yade.utils.sphere(Vector3(*map(float, cen)), r, material=sphere_mat, color=(0.8, 0.5, 0.3))
                vol_shape = 4.0 / 3.0 * math.pi * r ** 3
                i_s = 0.4 * m_k * r * r
                body.state.inertia = Vector3(i_s, i_s, i_s)
            else:   # clump
                if member_mat is None:
                    member_mat = _sphere_material(O, pb.material, params, CONTACT_MASS_SHARE)
                if lay is None:
                    lay = clump_layout(verts, m_k, clump_max_spheres, member_density_kg_per_m3=member_mat.density,
                                       hull=hull)
                point_mat = FrictMat(density=lay["point_density_kg_per_m3"], young=member_mat.young,
                                     poisson=member_mat.poisson, frictionAngle=member_mat.frictionAngle)
                O.materials.append(point_mat)
                body = _PendingClump(lay, member_mat, point_mat, local_vertices=verts)
                vol_shape = vol_kept
                new_bodies.append((body, m_k, rep, vol_shape, verts))
                placed_potential_j.append(m_k * g * float(lay["centroid"][2]))
                res.max_density_factor = max(res.max_density_factor, m_k / (rho * vol_shape))
                continue
            body.state.mass = m_k
            res.max_density_factor = max(res.max_density_factor, m_k / (rho * vol_shape))
            body.mask = mask
            new_bodies.append((body, m_k, rep, vol_shape, verts))
            placed_potential_j.append(m_k * g * float(body.state.pos[2]))
        lift_j = (math.fsum(placed_potential_j) + res.fines_potential_j - res.parent_potential_j
                  + res.fines_kinetic_j - res.parent_kinetic_j)
        if potential_kept or not lift_j > 0.0:
            break

    if before_newton:
        cancel_contact_forces(O, parent_id, registry)
    O.bodies.erase(parent_id, info.representation == "clump")   # a clump goes with its members
    registry.remove(parent_id)
    for body, m_k, rep, vol_shape, cell_verts in new_bodies:
        extra = {"shape_volume_m3": vol_shape}
        if rep in ("clump", "sphere"):    # round members: they resist rolling as their cell does (contact.py)
            extra["rolling_mu"] = tipping_resistance(cell_verts)
        if rep == "clump":
            bid, ids = O.bodies.appendClumped(body.bodies(mask))
            n_members = len(body.layout["radii"])
            extra.update(members=list(ids[:n_members]), mass_points=list(ids[n_members:]))
            b = O.bodies[bid]
            b.state.mass = m_k        # YADE's sum of the members' masses, to the last bit
            rot = np.array([[b.state.ori.toRotationMatrix()[r][c] for c in range(3)] for r in range(3)])
            extra["local_vertices"] = ((body.local_vertices - vec(b.state.pos)) @ rot).tolist()   # R^T (v - pos)
        else:
            bid = O.bodies.append(body)
            b = O.bodies[bid]
        pos = vec(b.state.pos)
        b.state.vel = Vector3(*map(float, v_p + np.cross(w_p, pos - c_p)))
        set_angular_velocity(b.state, w_p)
        registry.add(RockInfo(body_id=bid, lithology=info.lithology, volume_m3=m_k / rho, density_kg_per_m3=rho,
                              parent_id=parent_id, generation=info.generation + 1, representation=rep, extra=extra))
        res.fragment_ids.append(bid)
        res.fragment_masses_kg.append(m_k)
        res.fragments_kinetic_j += body_kinetic_energy_j(b)
        res.fragments_potential_j += m_k * g * float(b.state.pos[2])
    res.fines_mass_kg = M - math.fsum(res.fragment_masses_kg)
    if release_j > 0.0 and res.fragment_ids:
        res.released_j = release_j * math.fsum(res.fragment_masses_kg) / M     # the fragments' mass share
        res.release_speed_m_per_s = release_energy(O, res.fragment_ids, res.released_j)
        if res.release_speed_m_per_s == 0.0:
            res.released_j = 0.0
        res.fragments_kinetic_j = math.fsum(body_kinetic_energy_j(O.bodies[i]) for i in res.fragment_ids)
    excess = res.mechanical_change_j - res.released_j     # what the placement added beyond the release
    if excess > 0.0 and res.fragments_kinetic_j > 0.0:    # item 6 of the module doc: never add energy
        take = min(excess, res.fragments_kinetic_j)
        res.velocity_scale = math.sqrt(max(res.fragments_kinetic_j - take, 0.0) / res.fragments_kinetic_j)
        _scale_motion(O, res.fragment_ids, res.velocity_scale)
        res.energy_fix_j = take
        res.fragments_kinetic_j = math.fsum(body_kinetic_energy_j(O.bodies[i]) for i in res.fragment_ids)
    return res
