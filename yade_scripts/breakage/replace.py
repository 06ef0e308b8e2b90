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

Representations: ``"polyhedron"`` (the clipped cell) or ``"sphere"`` (the
largest ball inside the clipped cell, its Chebyshev ball, so spheres never
overlap each other nor outside bodies; mass again that of the whole cell, so
its density is raised by V_cell / V_ball; its velocity is the parent's field at
the ball's centre). ``"polyhedron_above"`` keeps polyhedra for cells
larger than ``sphere_below_m`` and spheres below.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import yade
from yade import Vector3
from yade.wrapper import FrictMat, Polyhedra, Sphere, Wall

from . import clip
from .energy import vec, world_vertices
from ..polyhedron_body import polyhedron
from ..registry import RockInfo

REPRESENTATIONS = ("polyhedron", "sphere", "polyhedron_above")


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
    fragments_kinetic_j: float = 0.0


def _d_eq(volume_m3: float) -> float:
    return (6.0 * volume_m3 / math.pi) ** (1.0 / 3.0)


def external_contacts(O, parent_id: int, fragment_like=()):
    """[(other_id, normal from the other body towards the parent)] of every interaction of the parent."""
    out = []
    for i in O.bodies[parent_id].intrs():
        other = i.id2 if i.id1 == parent_id else i.id1
        if other in fragment_like or O.bodies[other] is None:
            continue
        g = i.geom
        if g is None:
            n = None
        else:
            n = vec(g.normal)
            if i.id1 == parent_id:     # YADE's normal points from id1 to id2
                n = -n
        out.append((other, n))
    return out


def _clip_against(verts, O, other_id, normal, parent_centroid):
    """Clip a fragment against one outside body; returns (vertices or None if nothing left, clipped?)."""
    ob = O.bodies[other_id]
    shape = ob.shape
    if isinstance(shape, Polyhedra):
        ov = world_vertices(ob)
        n = normal if normal is not None else parent_centroid - vec(ob.state.pos)
        n = n / np.linalg.norm(n)
        h = clip.max_projection_in_intersection(verts, ov, n)
        if h is None:
            return verts, False
    elif isinstance(shape, Sphere):
        c = vec(ob.state.pos)
        r = float(shape.radius)
        if clip.distance_point_polytope(c, verts) >= r:
            return verts, False
        n = normal if normal is not None else parent_centroid - c
        n = n / np.linalg.norm(n)
        h = float(n @ c) + r
    elif isinstance(shape, Wall):
        n = np.zeros(3)
        ax = shape.axis
        side = 1.0 if parent_centroid[ax] >= vec(ob.state.pos)[ax] else -1.0
        n[ax] = side
        h = side * vec(ob.state.pos)[ax]
        if np.all(verts @ n >= h):
            return verts, False
    else:
        return verts, False
    size = float(np.ptp(verts, axis=0).max())
    kept = clip.clip_keep_above(verts, n, h + 1e-9 * size)
    return kept, True


def _sphere_material(O, body_mat, params):
    """A FrictMat for sphere fragments with the lithology's E, nu, friction (cached on the callback)."""
    m = params["material"]
    mat = FrictMat(young=m["young_pa"], poisson=m["poisson"], density=m["density_kg_per_m3"],
                   frictionAngle=math.atan(m["friction_static"]), label="")
    O.materials.append(mat)
    return mat


def _make_polyhedron(O, verts, params, mat):
    try:
        from ..contact import rock_material
        mat = rock_material(params, _d_eq(clip.volume_m3(verts)), O)
    except Exception:   # contact.py not present: fall back to the parent's material
        pass
    return polyhedron(mat, verts)


def cancel_contact_forces(O, parent_id: int) -> None:
    """Take the parent's contact forces (normal + shear, from YADE's phys) off its partners.

    Needed when the replacement runs before NewtonIntegrator in the step: the forces of
    this step were already summed, and the parent's contacts would otherwise still push
    its partners (ball, anvil, bed) once after the parent is gone.
    """
    for i in O.bodies[parent_id].intrs():
        if not i.isReal:
            continue
        other = i.id2 if i.id1 == parent_id else i.id1
        ob = O.bodies[other]
        if ob is None or not ob.dynamic:
            continue
        f = i.phys.normalForce + getattr(i.phys, "shearForce", Vector3(0, 0, 0))
        f_on_other = f if other == i.id2 else -f
        O.forces.addF(other, -f_on_other)
        O.forces.addT(other, -(i.geom.contactPoint - ob.state.pos).cross(f_on_other))


def replace_body(O, registry, params: dict, parent_id: int, cells: list, fines_cell_index,
                 representation: str = "polyhedron", gap_rel: float = 1e-6, crush_fraction: float = 0.5,
                 min_size_m: float = 0.0, sphere_below_m: float = 0.0, sphere_mat=None,
                 before_newton: bool = False) -> Replacement:
    """Erase body ``parent_id`` and append its fragments (see the module docstring).

    ``cells``: list of (k, 3) world vertex arrays tiling the parent; ``fines_cell_index``:
    index of the fines lump in ``cells`` (or None). Cells whose equivalent diameter is below
    ``min_size_m`` go to the fines too. Returns a :class:`Replacement`.
    """
    if representation not in REPRESENTATIONS:
        raise ValueError(f"representation must be one of {REPRESENTATIONS}, got {representation!r}")
    pb = O.bodies[parent_id]
    pst = pb.state
    M = float(pst.mass)
    c_p = vec(pst.pos)
    v_p = vec(pst.vel)
    w_p = vec(pst.angVel)
    info = registry[parent_id]
    rho = info.density_kg_per_m3
    cell_vols = [clip.volume_m3(c) for c in cells]
    v_parent = math.fsum(cell_vols)
    contacts = external_contacts(O, parent_id)
    from .energy import body_kinetic_energy_j
    res = Replacement(parent_id=parent_id, parent_kinetic_j=body_kinetic_energy_j(pb))

    new_bodies = []    # (body, mass, representation)
    fines = []
    for k, cell in enumerate(cells):
        m_k = M * cell_vols[k] / v_parent
        if k == fines_cell_index:
            res.fines_lump_mass_kg += m_k
            fines.append(m_k)
            continue
        if _d_eq(cell_vols[k]) < min_size_m:
            fines.append(m_k)
            continue
        verts = clip.scale_about(cell, clip.centroid(cell), 1.0 - gap_rel)
        clipped = False
        for other, n in contacts:
            if verts is None:
                break
            verts, was = _clip_against(verts, O, other, n, c_p)
            clipped = clipped or was
        if verts is None or clip.volume_m3(verts) < crush_fraction * cell_vols[k]:
            res.crushed_mass_kg += m_k
            fines.append(m_k)
            continue
        res.n_clipped += int(clipped)
        rep = representation
        if rep == "polyhedron_above":
            rep = "polyhedron" if _d_eq(cell_vols[k]) >= sphere_below_m else "sphere"
        cen = clip.centroid(verts)
        if rep == "polyhedron":
            body = _make_polyhedron(O, verts, params, pb.material)
            vol_shape = float(body.shape.GetVolume())
            body.state.inertia = body.shape.GetInertia() * (m_k / vol_shape)
        else:
            cen, r = clip.chebyshev_ball(verts)
            r *= 1.0 - gap_rel
            if not r > 0:
                res.crushed_mass_kg += m_k
                fines.append(m_k)
                continue
            if sphere_mat is None:
                sphere_mat = _sphere_material(O, pb.material, params)
            body = yade.utils.sphere(Vector3(*map(float, cen)), r, material=sphere_mat, color=(0.8, 0.5, 0.3))
            vol_shape = 4.0 / 3.0 * math.pi * r ** 3
            i_s = 0.4 * m_k * r * r
            body.state.inertia = Vector3(i_s, i_s, i_s)
        body.state.mass = m_k
        res.max_density_factor = max(res.max_density_factor, m_k / (rho * vol_shape))
        pos = vec(body.state.pos)
        v = v_p + np.cross(w_p, pos - c_p)
        body.state.vel = Vector3(*map(float, v))
        body.state.angVel = Vector3(*map(float, w_p))
        body.mask = pb.mask
        new_bodies.append((body, m_k, rep))

    if before_newton:
        cancel_contact_forces(O, parent_id)
    O.bodies.erase(parent_id)
    registry.remove(parent_id)
    for body, m_k, rep in new_bodies:
        bid = O.bodies.append(body)
        registry.add(RockInfo(body_id=bid, lithology=info.lithology, volume_m3=m_k / rho, density_kg_per_m3=rho,
                              parent_id=parent_id, generation=info.generation + 1, representation=rep,
                              extra={"shape_volume_m3": float(body.shape.GetVolume()) if rep == "polyhedron"
                                     else 4.0 / 3.0 * math.pi * body.shape.radius ** 3}))
        res.fragment_ids.append(bid)
        res.fragment_masses_kg.append(m_k)
        res.fragments_kinetic_j += body_kinetic_energy_j(body)
    res.fines_mass_kg = M - math.fsum(res.fragment_masses_kg)
    return res
