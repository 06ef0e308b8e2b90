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
from .ground import ROCK_BODY_MASK
from .run_end import AllAtRest, FirstImpact, ImpactOver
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
    bid = make_rock_polyhedron(v, params, registry, velocity=(0.0, 0.0, -params["impact_velocity_m_per_s"]), O=O)
    O.bodies[bid].mask = ROCK_BODY_MASK     # yade_scripts/ground.py: what a rock body touches
    return bid


class RockfallMonitor:
    """End condition, guards and summary of a rockfall run.

    After the first contact the run ends by ``params["end"]["criterion"]``
    (:mod:`yade_scripts.run_end`: by default when every rock body is at rest or has left the
    domain), or at ``max_time_s``: then, unless the criterion is ``"max_time"``, the run is
    **cut** (``summary["cut"]``). Each check first parks the bodies that have left the domain
    (``keeper``, :class:`yade_scripts.ground.DomainKeeper`). Guard (raises SceneFailure, the run
    is recorded as failed): a rock body's centroid below the bed's bottom (no functor there: it
    would pass through). Summary: initial and final rock kinetic energy, the block's first
    contact point (``first_contact_xyz_m``, the mean of its contact points at the first check
    that finds any; where the block broke before a check saw its contacts, the contact point and
    time of its first breakage, ledger.csv's first row), the descent of its centroid, end_reason,
    the counts of the last check.
    """

    def __init__(self, params: dict, registry, rock_id: int, xyzr: np.ndarray, O=None, breakage=None, keeper=None):
        self.O = O or yade.O
        self.params = params
        self.registry = registry
        self.rock_id = rock_id
        self.keeper = keeper
        self.breakage = breakage
        self.z0 = self.O.bodies[rock_id].state.pos[2]
        self.ke0 = self._ke()
        self.touched = False
        end = params.get("end", {"criterion": "max_time"})
        self.criterion = end["criterion"]
        z_top = float((xyzr[:, 2] + xyzr[:, 3]).max())
        if self.criterion == "impact_over":
            self.test = ImpactOver(params, registry, self.O, breakage, z_top)
        elif self.criterion == "first_impact":
            self.test = FirstImpact(registry, rock_id, breakage)
        elif self.criterion == "rest":
            self.test = AllAtRest(params, registry, self.O, breakage, keeper)
        else:
            self.test = None
        self.summary = {"ke_rock_initial_j": self.ke0, "ke_rock_final_j": None, "block_descent_m": 0.0,
                        "first_contact_time_s": None, "first_contact_xyz_m": None, "end_reason": None,
                        "end_criterion": self.criterion, "end_time_s": None, "cut": False}

    def _ke(self) -> float:
        return sum(kinetic_energy_j(self.O.bodies[i]) for i in self.registry.ids())

    def _first_contact(self):
        pts = [i.geom.contactPoint for cid in self.registry.contact_ids(self.rock_id)
               for i in self.O.bodies[cid].intrs() if i.isReal]
        if not pts:
            return None
        return [float(sum(p[k] for p in pts) / len(pts)) for k in range(3)]

    def _first_breakage(self):
        """(time, contact point) of the first breakage, for a block that broke between two checks;
        (now, None) without a ledger row that has one."""
        rows = self.breakage.ledger.ledger if self.breakage is not None else []
        if rows and rows[0].get("contact_x_m") is not None:
            r = rows[0]
            return float(r["time_s"]), [float(r["contact_x_m"]), float(r["contact_y_m"]), float(r["contact_z_m"])]
        return self.O.time, None

    def update(self) -> bool:
        O = self.O
        if self.keeper is not None:
            self.keeper.update()
        for i in self.registry.ids():
            p = O.bodies[i].state.pos
            if p[2] < 0.0:
                raise SceneFailure(f"guard bed_bottom: rock body {i} went below the bed bottom (z = {p[2]:.4g} m)")
        if not self.touched and self.rock_id in self.registry:
            xyz = self._first_contact()
            if xyz is not None:
                self.touched = True
                self.summary["first_contact_time_s"] = O.time
                self.summary["first_contact_xyz_m"] = xyz
        elif not self.touched:     # the block broke before a check saw its contacts
            self.touched = True
            self.summary["first_contact_time_s"], self.summary["first_contact_xyz_m"] = self._first_breakage()
        ke = self._ke()
        self.summary["ke_rock_final_j"] = ke
        self.summary["block_descent_m"] = self.z0 - O.bodies[self.rock_id].state.pos[2] if self.rock_id in self.registry else None
        if self.touched and ke < self.params["stop_ke_fraction"] * max(self.ke0, 1e-300) and self.criterion != "rest":
            return self._end("rest")
        if self.touched and self.test is not None and self.test.check():
            self.summary["end_counts"] = dict(self.test.last)
            return self._end(self.criterion if self.criterion != "rest" else "rest")
        if O.time >= self.params["max_time_s"]:
            if self.test is not None:
                self.summary["end_counts"] = dict(self.test.last)
            self.summary["cut"] = self.criterion != "max_time"
            return self._end("max_time")
        return False

    def _end(self, reason: str) -> bool:
        self.summary["end_reason"] = reason
        self.summary["end_time_s"] = float(self.O.time)
        if self.keeper is not None:
            self.summary["left_domain"] = len(self.keeper.parked)
        return True
