"""Bodies and end condition of the drop-weight scene (runs inside YADE).

Geometry (z up, anvil top at z = 0): a fixed steel slab (side max(6 d, ball diameter),
thickness d) under one rock particle of size d resting on its most stable face
(:func:`yade_scripts.shapes.rest_on_stable_face`), ``placement_gap_fraction * d`` above
it (see RESTING_GAP_FRACTION); the 88 mm steel ball starts by the same gap above the
particle's highest vertex, centred over the particle's centroid, moving down at the impact
velocity (no gravity stage is simulated: the velocity is that of the fall). With
``impactor = "none"`` there is no ball and the particle itself starts above the anvil at
the impact velocity (the restitution test).
"""
from __future__ import annotations

import math

import numpy as np
import yade
from yade import Vector3, utils

from .contact import make_rock_polyhedron, steel_polyhedra_material, steel_sphere_material
from .polyhedron_body import polyhedron
from .shapes import box_vertices, cube_vertices, perturbed_sphere_hull, rest_on_stable_face


#: Not used: a particle resting 1e-6 d above the anvil (its face nearly coplanar with the
#: anvil's) made YADE abort with heap corruption ("malloc(): unaligned fastbin chunk") in
#: some seeds, presumably in the degenerate polyhedra intersection; so the particle
#: starts ``placement_gap_fraction`` d above the anvil like the ball above it, and the
#: ball presses it onto the anvil (it has fallen ~1e-7 m when the ball arrives).
RESTING_GAP_FRACTION = 1e-6


def add_anvil(params: dict, O=None) -> int:
    """The fixed steel anvil (a polyhedral slab, top face at z = 0); returns its id."""
    O = O or yade.O
    d = params["particle_size_m"]
    side = max(6.0 * d, params.get("ball_diameter_m", 0.0))
    mat = steel_polyhedra_material(params, length_m=d, O=O)
    verts = box_vertices(side, side, d, centre=(0.0, 0.0, -d / 2.0))
    body = polyhedron(mat, verts, fixed=True, color=(0.5, 0.5, 0.6))
    return O.bodies.append(body)


def particle_vertices(params: dict, rng: np.random.Generator) -> np.ndarray:
    """Vertices (m, centred) of the rock particle, resting orientation (stable face down)."""
    d = params["particle_size_m"]
    if params["particle_shape"] == "cube":
        return cube_vertices(d)
    v = perturbed_sphere_hull(rng, d, params["shape"]["n_vertices"], params["shape"]["roughness"])
    return rest_on_stable_face(v)


def add_particle(params: dict, registry, rng: np.random.Generator, O=None) -> int:
    """The rock particle ``placement_gap_fraction`` d above the anvil (at rest, or moving
    down when it is the impactor); registered; returns its id."""
    O = O or yade.O
    d = params["particle_size_m"]
    gap = params["placement_gap_fraction"] * d
    v = particle_vertices(params, rng)
    v = v - np.array([0.0, 0.0, v[:, 2].min() - gap])
    vel = (0.0, 0.0, 0.0)
    if params["impactor"] == "none":
        vel = (0.0, 0.0, -params["impact_velocity_m_per_s"])
    return make_rock_polyhedron(v, params, registry, velocity=vel, O=O)


def add_ball(params: dict, rock_id: int, O=None) -> int:
    """The steel ball, ``gap`` above the particle's highest vertex, moving down; returns its id."""
    O = O or yade.O
    rock = O.bodies[rock_id]
    top = max((rock.state.pos + rock.state.ori * v)[2] for v in rock.shape.v)
    r = params["ball_diameter_m"] / 2.0
    gap = params["placement_gap_fraction"] * params["particle_size_m"]
    centre = (rock.state.pos[0], rock.state.pos[1], top + r + gap)
    ball = utils.sphere(centre, r, material=steel_sphere_material(params, O), color=(0.7, 0.7, 0.7))
    ball.state.vel = Vector3(0.0, 0.0, -params["impact_velocity_m_per_s"])
    return O.bodies.append(ball)


def _in_contact(O, body_id: int) -> bool:
    return any(i.phys.normalForce.norm() > 0.0 for i in O.interactions.withBody(body_id))


class DropWeightMonitor:
    """End condition and summary of a drop-weight run.

    The impactor is the ball (or the particle with ``impactor = "none"``). The run ends
    ``post_separation_steps`` after the impactor has left its last contact moving up, or
    at ``max_time_s``. :attr:`summary`: impact and rebound velocity of the impactor (vz at
    the first record without contact after contact), ``rebound_ratio`` (= -v_rebound /
    v_impact), contact duration (between records), peak normal force on the impactor
    (sampled at the records), ``end_reason``.
    """

    def __init__(self, params: dict, impactor_id: int, O=None):
        self.O = O or yade.O
        self.params = params
        self.impactor_id = impactor_id
        self.v_imp = params["impact_velocity_m_per_s"]
        self.t_contact0 = None
        self.t_sep = None
        self.step_sep = None
        self.peak_force_n = 0.0
        self.summary = {"impact_velocity_m_per_s": self.v_imp, "rebound_velocity_m_per_s": None,
                        "rebound_ratio": None, "contact_duration_s": None, "peak_force_n": 0.0,
                        "end_reason": None}

    def update(self) -> bool:
        """Call after each record; returns True when the run should end."""
        O = self.O
        fsum = sum(i.phys.normalForce.norm() for i in O.interactions.withBody(self.impactor_id))
        self.peak_force_n = max(self.peak_force_n, fsum)
        self.summary["peak_force_n"] = self.peak_force_n
        touching = fsum > 0.0
        vz = O.bodies[self.impactor_id].state.vel[2]
        if touching and self.t_contact0 is None:
            self.t_contact0 = O.time
        if self.t_contact0 is not None and self.t_sep is None and not touching and vz > 0.0:
            self.t_sep, self.step_sep = O.time, O.iter
            self.summary.update(rebound_velocity_m_per_s=vz, rebound_ratio=vz / self.v_imp,
                                contact_duration_s=self.t_sep - self.t_contact0)
        if self.t_sep is not None and O.iter - self.step_sep >= self.params["post_separation_steps"]:
            self.summary["end_reason"] = "separated"
            return True
        if O.time >= self.params["max_time_s"]:
            self.summary["end_reason"] = "max_time"
            return True
        return False
