"""The block and end condition of the rockfall scene (runs inside YADE).

The block (an irregular polyhedron of equivalent diameter D, random orientation from
the run's stream-0 generator) starts centred over the bed, its lowest vertex
``placement_gap_fraction`` bed-particle diameters above the highest bed sphere below
it, moving down at v = sqrt(2 g h): the free fall is not simulated.
"""
from __future__ import annotations

import numpy as np
import yade

from .bed import top_below
from .contact import make_rock_polyhedron
from .outputs import kinetic_energy_j
from .run_end import ImpactOver
from .runtime import SceneFailure
from .shapes import perturbed_sphere_hull, random_rotation


def add_block(params: dict, registry, rng: np.random.Generator, xyzr: np.ndarray, O=None) -> int:
    """Create and register the block; returns its id."""
    O = O or yade.O
    D = params["block_size_m"]
    v = perturbed_sphere_hull(rng, D, params["shape"]["n_vertices"], params["shape"]["roughness"])
    v = v @ random_rotation(rng).T
    top = top_below(xyzr, 0.0, 0.0, 0.6 * D)
    gap = params["placement_gap_fraction"] * params["bed"]["d_m"]
    v = v + np.array([0.0, 0.0, top + gap - v[:, 2].min()])
    return make_rock_polyhedron(v, params, registry, velocity=(0.0, 0.0, -params["impact_velocity_m_per_s"]), O=O)


class RockfallMonitor:
    """End condition, guards and summary of a rockfall run.

    Ends when, after the first contact, the kinetic energy of the rock bodies has fallen
    below ``stop_ke_fraction`` of its initial value ("rest"), or at ``max_time_s``; with
    params["end"]["criterion"] = "impact_over" also as soon as the impact and the breakage
    are over (:class:`yade_scripts.run_end.ImpactOver`; ``breakage`` is the scene's
    breakage callback or None). Guards (raise SceneFailure, the run is recorded as failed): a rock body's centroid
    below the bed's bottom or outside its extent (no functor there: it would pass
    through). Summary: initial and final rock kinetic energy, penetration of the block's
    centroid below its start, end_reason.
    """

    def __init__(self, params: dict, registry, rock_id: int, xyzr: np.ndarray, O=None, breakage=None):
        self.O = O or yade.O
        self.params = params
        self.registry = registry
        self.rock_id = rock_id
        self.z0 = self.O.bodies[rock_id].state.pos[2]
        self.ke0 = self._ke()
        self.touched = False
        self.half_extent = params["bed"]["extent_m"] / 2.0
        end = params.get("end", {"criterion": "max_time"})
        self.criterion = end["criterion"]
        self.impact_over = (ImpactOver(params, registry, self.O, breakage, float((xyzr[:, 2] + xyzr[:, 3]).max()))
                            if self.criterion == "impact_over" else None)
        self.summary = {"ke_rock_initial_j": self.ke0, "ke_rock_final_j": None, "block_descent_m": 0.0,
                        "first_contact_time_s": None, "end_reason": None, "end_criterion": self.criterion,
                        "end_time_s": None}

    def _ke(self) -> float:
        return sum(kinetic_energy_j(self.O.bodies[i]) for i in self.registry.ids())

    def update(self) -> bool:
        O = self.O
        for i in self.registry.ids():
            p = O.bodies[i].state.pos
            if p[2] < 0.0:
                raise SceneFailure(f"guard bed_bottom: rock body {i} went below the bed bottom (z = {p[2]:.4g} m)")
            if abs(p[0]) > self.half_extent or abs(p[1]) > self.half_extent:
                raise SceneFailure(f"guard bed_extent: rock body {i} left the bed's extent at ({p[0]:.3g}, {p[1]:.3g})")
        if not self.touched and any(len(O.interactions.withBody(c)) for i in self.registry.ids()
                                    for c in self.registry.contact_ids(i)):
            self.touched = True
            self.summary["first_contact_time_s"] = O.time
        ke = self._ke()
        self.summary["ke_rock_final_j"] = ke
        self.summary["block_descent_m"] = self.z0 - O.bodies[self.rock_id].state.pos[2] if self.rock_id in self.registry else None
        if self.touched and ke < self.params["stop_ke_fraction"] * max(self.ke0, 1e-300):
            return self._end("rest")
        if self.touched and self.impact_over is not None and self.impact_over.check():
            self.summary["impact_over_counts"] = dict(self.impact_over.last)
            return self._end("impact_over")
        if O.time >= self.params["max_time_s"]:
            return self._end("max_time")
        return False

    def _end(self, reason: str) -> bool:
        self.summary["end_reason"] = reason
        self.summary["end_time_s"] = float(self.O.time)
        return True
