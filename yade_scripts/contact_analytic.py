"""Analytic check of the rock contact law: a cube dropped flat on the anvil (runs inside YADE).

Run as a script in a directory holding ``case.json``::

    yade -j1 -x -n /path/to/yade_scripts/contact_analytic.py

``case.json``: {"params": the drop-weight scene's params.json content (impactor "none",
particle_shape "cube"), "functors": workflows.scene.scriptgen.functors(params),
"safeties": [time-step safety factors], "gap_fractions": [initial gaps, fraction of d]}.

For every (safety, gap) the scene is rebuilt with the drop-weight scene's own builders
(``drop_weight.add_anvil`` / ``add_particle``), the same functors and the same rock
contact law (:class:`yade_scripts.contact.RockContactLaw`: volumetric polyhedra law +
normal dashpot), time step from :func:`yade_scripts.timestep.set_timestep` with that
safety. Several gaps shift the phase of the first contact within a step, so the error
of a step size is seen over its phases, not at one lucky phase. Recorded every step:
contact start and end (first and last step with a real contact), the rebound velocity
(vz the step after separation), the peak elastic normal force (sum of the contacts'
normalForce) and the peak total normal force (elastic + dashpot, O.forces on the cube).
Writes ``contact_analytic.json`` (one record per drop) atomically.
"""
from __future__ import annotations

import json
import math
import os
import sys

with open("case.json") as _fh:   # yade runs this file with its own __file__: take the repository from the case
    sys.path.insert(0, json.load(_fh)["params"]["paths"]["repo"])

import numpy  # noqa: E402
import yade  # noqa: E402
from yade import O  # noqa: E402
from yade import wrapper as W  # noqa: E402

from yade_scripts import contact, drop_weight, timestep  # noqa: E402
from yade_scripts.outputs import write_json_atomic  # noqa: E402
from yade_scripts.registry import RockRegistry  # noqa: E402


class DropRecorder:
    """Per-step record of one drop (PyRunner after NewtonIntegrator); pauses YADE when done."""

    def __init__(self, rock_id: int, post_steps: int, max_steps: int):
        self.rock_id = rock_id
        self.post_steps = post_steps
        self.max_steps = max_steps
        self.t_start = self.t_end = None
        self.step_end = None
        self.v_rebound = None
        self.peak_elastic_n = 0.0
        self.peak_total_n = 0.0
        self.n_contact_steps = 0

    def __call__(self):
        fel = sum(i.phys.normalForce.norm() for i in O.interactions.withBody(self.rock_id) if i.isReal)
        touching = fel > 0.0
        if touching:
            self.n_contact_steps += 1
            if self.t_start is None:
                self.t_start = O.time
            self.peak_elastic_n = max(self.peak_elastic_n, fel)
            self.peak_total_n = max(self.peak_total_n, abs(O.forces.f(self.rock_id)[2]))
        elif self.t_start is not None and self.t_end is None:
            self.t_end, self.step_end = O.time, O.iter
            self.v_rebound = O.bodies[self.rock_id].state.vel[2]
        if (self.step_end is not None and O.iter - self.step_end >= self.post_steps) or O.iter >= self.max_steps:
            O.pause()


def one_drop(params: dict, functors: dict, safety: float, gap: float) -> dict:
    global rock_contacts, recorder  # PyRunner commands run in __main__'s namespace
    O.reset()
    p = json.loads(json.dumps(params))
    p["fidelity"]["timestep_safety"] = float(safety)
    p["placement_gap_fraction"] = float(gap)
    registry = RockRegistry()
    rng = numpy.random.default_rng([p["seed"], 0])
    drop_weight.add_anvil(p)
    rock_id = drop_weight.add_particle(p, registry, rng)
    rock_contacts = contact.RockContactLaw(p, registry)
    mk = lambda names: [getattr(W, n)() for n in names]  # noqa: E731
    O.engines = [W.ForceResetter(), W.InsertionSortCollider(mk(functors["bound"])),
                 W.InteractionLoop(mk(functors["ig2"]), mk(functors["ip2"]), mk(functors["law2"])),
                 W.PyRunner(command="rock_contacts()", iterPeriod=1),
                 W.NewtonIntegrator(gravity=(0.0, 0.0, -p["gravity_m_per_s2"]), damping=0.0),
                 W.PyRunner(command="recorder()", iterPeriod=1)]
    dt = timestep.set_timestep(O, p, registry)
    recorder = DropRecorder(rock_id, post_steps=5, max_steps=200000)
    O.run()
    O.wait()
    r = recorder
    st = O.bodies[rock_id].state
    return {"safety": safety, "gap_fraction": gap, "dt_s": dt, "steps": O.iter,
            "timestep_terms": timestep.timestep_terms(O, p, registry),
            "mass_kg": st.mass, "impact_velocity_m_per_s": p["impact_velocity_m_per_s"],
            "contact_start_s": r.t_start, "contact_end_s": r.t_end,
            "contact_duration_s": (r.t_end - r.t_start) if (r.t_end is not None and r.t_start is not None) else None,
            "contact_steps": r.n_contact_steps, "rebound_velocity_m_per_s": r.v_rebound,
            "rebound_ratio": (r.v_rebound / p["impact_velocity_m_per_s"]) if r.v_rebound is not None else None,
            "peak_elastic_force_n": r.peak_elastic_n, "peak_total_force_n": r.peak_total_n,
            "finite": all(math.isfinite(x) for x in (st.pos[2], st.vel[2]))}


def main():
    with open("case.json") as fh:
        case = json.load(fh)
    yade.log.setLevel("Polyhedra_support.cpp", yade.log.ERROR)
    out = []
    for s in case["safeties"]:
        for g in case["gap_fractions"]:
            out.append(one_drop(case["params"], case["functors"], s, g))
            print("rockfrag-progress: contact_analytic", json.dumps(out[-1]), flush=True)
    write_json_atomic("contact_analytic.json", {"status": "completed", "drops": out})


try:
    main()
except BaseException as exc:  # noqa: BLE001 - the host needs to know
    import traceback
    write_json_atomic("contact_analytic.json", {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                                                "traceback": traceback.format_exc()})
    sys.stdout.flush()
    os._exit(1)
sys.stdout.flush()
os._exit(0)
