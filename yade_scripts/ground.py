"""The ground around the granular bed and the domain of a rockfall (runs inside YADE).

The paper's bed extends beyond 20 D; ours is a few D wide (docs/scenes.md). Around it the
ground goes on as an **apron**: four fixed polyhedral slabs of the lithology's material,
from the bed's bottom (z = 0) up to the bed's top, filling the ground from the bed's
lateral walls out to the edge of the **domain** (a square of side ``domain_extent_m``).
Inside the bed the slabs' inner faces are rigid walls for rock bodies (as the settling
box's lateral walls were before); above the bed's top they are a flat rigid ground on
which fragments land, bounce, slide and come to rest. Contacts with the apron get the
rock contact law of :mod:`yade_scripts.contact` (stiffness of a rock of size D, the
lithology's restitution and friction).

Collision masks (``Body.mask``; two bodies may touch if their masks share a bit) keep each
kind of body to what it touches:

======================  =====  ===========================================
body                    mask   touches
======================  =====  ===========================================
bed spheres             3      bed spheres, lateral and bottom walls, rocks
lateral walls           1      bed spheres only (rock bodies pass: apron)
bottom wall             3      bed spheres and rocks
rock bodies             62     bed spheres, bottom wall, rocks, apron
apron slabs             4, 8,  rocks only: each slab its own bit, so two slabs
                        16, 32 never interact (measured: the four slabs' mutual
                               potential interactions cost 16x the step of a
                               376-sphere bed; YADE 2023.02a has no
                               avoidSelfInteractionMask)
parked bodies           0      nothing
======================  =====  ===========================================

A rock body that leaves the bed is **handed on** (:class:`DomainKeeper`): by default its run-out
over the flat ground beyond is that of a lumped mass (``breakage_plugin.runout``); with
``run_out = "dem"`` it runs out on the apron in the DEM until it leaves the domain. Either way it
is then **parked**: its exit time, position and velocity are recorded, it stops moving (every
degree of freedom blocked, mask 0), so every table and VTK frame still holds its mass.
"""
from __future__ import annotations

import math

from yade import Vector3

from breakage_plugin.runout import lumped_runout

from .breakage.energy import body_kinetic_energy_j
from .contact import rock_material
from .polyhedron_body import polyhedron
from .shapes import box_vertices

BED_MASK = 1           # bit of the bed spheres and the walls that hold them
ROCK_MASK = 2          # bit of the rock bodies (block, fragments)
APRON_MASKS = (4, 8, 16, 32)   # one bit per apron slab
BED_SPHERE_MASK = BED_MASK | ROCK_MASK
BOTTOM_WALL_MASK = BED_MASK | ROCK_MASK
LATERAL_WALL_MASK = BED_MASK
ROCK_BODY_MASK = ROCK_MASK | sum(APRON_MASKS)
PARKED_MASK = 0


def slab_boxes(bed_half_m: float, domain_half_m: float, top_m: float) -> list:
    """(lx, ly, lz, centre) of the four slabs around a bed of half-side ``bed_half_m``, filling the
    ground out to ``domain_half_m`` from z = 0 to ``top_m`` (two long slabs along x, two short ones)."""
    if not domain_half_m > bed_half_m > 0:
        raise ValueError(f"the domain ({domain_half_m!r} m half-side) must be wider than the bed ({bed_half_m!r} m)")
    w = domain_half_m - bed_half_m
    zc = top_m / 2.0
    long_c = bed_half_m + w / 2.0
    return [(2.0 * domain_half_m, w, top_m, (0.0, long_c, zc)), (2.0 * domain_half_m, w, top_m, (0.0, -long_c, zc)),
            (w, 2.0 * bed_half_m, top_m, (long_c, 0.0, zc)), (w, 2.0 * bed_half_m, top_m, (-long_c, 0.0, zc))]


def add_apron(params: dict, top_m: float, O) -> list[int]:
    """Add the four apron slabs (fixed polyhedra, masks :data:`APRON_MASKS`); returns their ids."""
    bed = params["bed"]
    D = params["block_size_m"]
    mat = rock_material(params, D, O)     # as stiff as a rock of size D (two bars in series, contact.py)
    ids = []
    boxes = slab_boxes(bed["extent_m"] / 2.0, params["domain"]["extent_m"] / 2.0, top_m)
    for (lx, ly, lz, c), mask in zip(boxes, APRON_MASKS):
        b = polyhedron(mat, box_vertices(lx, ly, lz, centre=c), fixed=True, color=(0.55, 0.5, 0.45))
        b.mask = mask
        ids.append(O.bodies.append(b))
    return ids


#: how a piece that leaves the bed travels on (params["domain"]["run_out"])
RUN_OUTS = ("lumped", "dem")


class DomainKeeper:
    """Hands on the rock bodies that leave the bed (module doc), by ``params["domain"]["run_out"]``:

    * ``"lumped"`` (default): a body whose centroid leaves the bed's footprint (above its top: the
      slabs' inner faces hold it in below) is parked there and its run-out over the flat ground
      computed as a lumped mass (``breakage_plugin.runout``: flights, rebounds with the
      lithology's restitution and friction, sliding to rest); at the end of the run it is put at
      that rest position;
    * ``"dem"``: bodies run out on the apron in the DEM and are parked where their centroid leaves
      the domain.

    ``parked``: body id -> {"time_s", "x_m", "y_m", "z_m", "vx_m_per_s", ..., "kinetic_j"} at the
    hand-off, and for "lumped" the run-out's "rest_x_m", "rest_y_m", "rest_z_m", "runout_time_s".
    """

    def __init__(self, params: dict, registry, O, z_top_m: float = 0.0):
        self.O = O
        self.registry = registry
        dom = params["domain"]
        self.run_out = dom.get("run_out", "lumped")
        if self.run_out not in RUN_OUTS:
            raise ValueError(f"params['domain']['run_out'] must be one of {RUN_OUTS}, got {self.run_out!r}")
        self.half_m = (params["bed"]["extent_m"] if self.run_out == "lumped" else dom["extent_m"]) / 2.0
        self.z_top_m = float(z_top_m)
        m = params["material"]
        self._coeffs = (float(m["restitution"]), float(m["friction_static"]), float(params.get("gravity_m_per_s2", 9.81)),
                        float(params["end"]["rest_speed_m_per_s"]))
        self.parked: dict[int, dict] = {}

    def is_parked(self, bid: int) -> bool:
        return bid in self.parked

    def update(self) -> list[int]:
        """Hand on every rock body now outside the footprint (or domain); returns the ids parked by this call."""
        O, out = self.O, []
        for bid in self.registry.ids():
            if bid in self.parked:
                continue
            s = O.bodies[bid].state
            if abs(s.pos[0]) <= self.half_m and abs(s.pos[1]) <= self.half_m:
                continue
            rec = {"time_s": float(O.time), "x_m": float(s.pos[0]), "y_m": float(s.pos[1]),
                   "z_m": float(s.pos[2]), "vx_m_per_s": float(s.vel[0]),
                   "vy_m_per_s": float(s.vel[1]), "vz_m_per_s": float(s.vel[2]),
                   "speed_m_per_s": float(s.vel.norm()), "spin_rad_per_s": float(s.angVel.norm()),
                   "kinetic_j": body_kinetic_energy_j(O.bodies[bid]), "mass_kg": float(s.mass)}
            if self.run_out == "lumped":
                e, mu, g, v_rest = self._coeffs
                r = lumped_runout((rec["x_m"], rec["y_m"], rec["z_m"]),
                                  (rec["vx_m_per_s"], rec["vy_m_per_s"], rec["vz_m_per_s"]),
                                  0.5 * self.registry[bid].d_eq_m, self.z_top_m, e, mu, g, v_rest)
                rec.update(rest_x_m=r.rest_xyz_m[0], rest_y_m=r.rest_xyz_m[1], rest_z_m=r.rest_xyz_m[2],
                           runout_time_s=r.time_s, runout_bounces=r.bounces)
            # what the ground takes from it beyond the bed: its kinetic energy, and the potential energy
            # of its fall to where it rests (the lumped run-out); parked at the domain's edge ("dem"): the former
            drop = rec["z_m"] - rec.get("rest_z_m", rec["z_m"])
            rec["runout_loss_j"] = rec["kinetic_j"] + O.bodies[bid].state.mass * g_of(self._coeffs) * drop
            self.parked[bid] = rec
            park(self.O, self.registry, bid)
            out.append(bid)
        return out

    def place_at_rest(self) -> None:
        """At the end of a run: put every body handed to the lumped run-out at its rest position."""
        for bid, rec in self.parked.items():
            if "rest_x_m" in rec and bid in self.registry:
                self.O.bodies[bid].state.pos = Vector3(rec["rest_x_m"], rec["rest_y_m"], rec["rest_z_m"])


def g_of(coeffs) -> float:
    """Gravity (m/s2) of the keeper's (restitution, friction, g, rest speed)."""
    return coeffs[2]


def park(O, registry, bid: int) -> None:
    """Stop rock body ``bid`` where it is: no motion (all DOFs blocked, zero velocity), no contacts (mask 0)."""
    b = O.bodies[bid]
    b.state.vel = Vector3(0.0, 0.0, 0.0)
    b.state.angVel = Vector3(0.0, 0.0, 0.0)
    b.state.angMom = Vector3(0.0, 0.0, 0.0)
    b.state.blockedDOFs = "xyzXYZ"
    for cid in registry.contact_ids(bid):
        O.bodies[cid].mask = PARKED_MASK
    b.mask = PARKED_MASK


def horizontal_distance_m(x_m: float, y_m: float, origin) -> float:
    """Horizontal distance (m) of (x, y) from ``origin`` (x, y[, z])."""
    return math.hypot(x_m - origin[0], y_m - origin[1])
