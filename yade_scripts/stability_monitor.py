"""Stability monitor and guard for a generated scene (runs inside YADE; docs/stability.md).

``install(config_path)`` is called by the generated ``scene.py`` of a stability case (a
monitor hook, ``workflows/scene/scriptgen.py``) before its ``main()`` runs. It wraps two
functions of the scene's own modules, so the rest of the scene is unchanged:

* ``timestep.timestep_terms``: applies ``safety_override`` (a deliberately unstable
  time step, beyond what the spec accepts; recorded) and, on its first call (after the
  scene has set its engines), appends the per-step :class:`StabilityMonitor` PyRunner;
* ``runtime.check_state`` (called after every chunk of steps) and
  ``runtime.write_completion`` (called once at the end): raise
  ``SceneFailure("guard <check>: ...")`` once the monitor has tripped (it pauses YADE at
  the step it trips), so the run stops as failed, with the check named, and never writes
  its completion marker, whichever way the scene's loop is written.

Measured (worst over the run), with the bounds the host checks them against:

* ``finite``: every dynamic body's position and velocity finite;
* ``max_rock_speed_m_per_s``: fastest rock body (block or fragment), every step;
* ``max_overlap_fraction``: penetration depth / smaller body's size (sphere diameter,
  polyhedron d_eq; for two polyhedra the thinnest width of their overlap polytope, not
  YADE's equivalentPenetrationDepth, which is V^(1/3)) of every contact of a
  rock body every step, and of every contact every ``energy_period_steps``;
* ``max_energy_ratio``: (kinetic energy of all dynamic bodies + elastic energy of all
  contacts) / (its initial value + work of gravity so far),
  every ``energy_period_steps`` steps. Gravity work per body: m g (z when first seen - z
  now), kept when a body is removed (YADE's O.energy["gravWork"] was seen to miss most of
  it). Elastic energy: rock contacts from the scene's RockContactLaw; sphere-sphere and
  wall contacts Fn^2/2kn + Fs^2/2ks.

Guards (trip = pause + failure): non-finite state; energy ratio above
``guard_energy_ratio``; overlap above ``guard_overlap_fraction``; rock speed above
``guard_speed_m_per_s``. Results go to ``stability_monitor.json`` (atomically) at the
end of the run or when a guard trips.
"""
from __future__ import annotations

import json
import math
import sys

import yade
from yade.wrapper import PolyhedraGeom, Polyhedra, PyRunner, ScGeom, Sphere

from . import runtime, timestep
from .breakage.energy import contact_lever_m, intersection_depth_m, vec, world_vertices
from .outputs import kinetic_energy_j, write_json_atomic

OUT = "stability_monitor.json"


def _finite_vec(v) -> bool:
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


class StabilityMonitor:
    """Per-step measurements and guards (see the module doc)."""

    def __init__(self, O, params: dict, registry, config: dict):
        self.O = O
        self.params = params
        self.registry = registry
        self.cfg = config
        self.period = int(config.get("energy_period_steps", 10))
        self.size_cache: dict = {}
        self.max_overlap = 0.0
        self.max_overlap_at = None
        self.max_overlap_detail = None
        self.by_kind: dict = {}
        self.max_speed = 0.0
        self.max_speed_detail = None
        self._step_overlap: dict = {}   # (id1, id2) -> overlap fraction, this step (each measured once)
        self.max_energy_ratio = 0.0
        self.max_energy_at = None
        self.finite = True
        self.min_dt = O.dt
        self.max_dt_over_pwave = 0.0
        self.trip = None
        self.dt_terms = None
        self.n_calls = 0
        self.g = float(params.get("gravity_m_per_s2", 9.81))
        self.z_first: dict = {}
        self.z_last: dict = {}
        self.dead_work_j = 0.0
        self.alive_work_j = 0.0
        self.e0 = self.energy_j()

    # ------------------------------------------------------------------ measures
    def size_m(self, b) -> float:
        s = self.size_cache.get(b.id)
        if s is None:
            if isinstance(b.shape, Sphere):
                s = 2.0 * b.shape.radius
            elif b.id in self.registry:
                s = self.registry[b.id].d_eq_m
            elif isinstance(b.shape, Polyhedra):
                s = (6.0 * b.shape.GetVolume() / math.pi) ** (1.0 / 3.0)
            else:
                s = math.inf   # walls
            self.size_cache[b.id] = s
        return s

    def overlap_fraction(self, i) -> float:
        g = i.geom
        if isinstance(g, ScGeom):
            depth = g.penetrationDepth
        elif isinstance(g, PolyhedraGeom):
            depth = self.polyhedra_depth_m(i)
        else:
            return 0.0
        b1, b2 = self.O.bodies[i.id1], self.O.bodies[i.id2]
        size = min(self.size_m(b1), self.size_m(b2))
        return depth / size if size > 0 and math.isfinite(size) else 0.0

    def polyhedra_depth_m(self, i) -> float:
        """Penetration depth (m) of a PolyhedraGeom contact: the thinnest width of the overlap
        polytope (breakage.energy.intersection_depth_m) for two polyhedra, the deepest vertex
        beyond the plane for a wall. Not YADE's equivalentPenetrationDepth, which is V^(1/3)."""
        g = i.geom
        if not g.penetrationVolume > 0:
            return 0.0
        b1, b2 = self.O.bodies[i.id1], self.O.bodies[i.id2]
        if isinstance(b1.shape, Polyhedra) and isinstance(b2.shape, Polyhedra):
            return intersection_depth_m(world_vertices(b1), world_vertices(b2), vec(g.contactPoint))
        return 2.0 * contact_lever_m(self.O, i)   # wall-polyhedron: the lever is half the deepest vertex

    def elastic_j(self) -> float:
        law = sys.modules["__main__"].__dict__.get("rock_contacts")
        e = law.elastic_energy_j() if law is not None else 0.0
        for i in self.O.interactions:
            if not i.isReal or i.id1 in self.registry or i.id2 in self.registry:
                continue
            p = i.phys
            kn, ks = getattr(p, "kn", 0.0), getattr(p, "ks", 0.0)
            if kn > 0:
                e += 0.5 * p.normalForce.squaredNorm() / kn
            if ks > 0:
                e += 0.5 * p.shearForce.squaredNorm() / ks
        return e

    def energy_j(self) -> float:
        """Kinetic energy of the dynamic bodies + elastic energy of the contacts (J); also updates
        the gravity work: per body m g (z when first seen - z now), kept for bodies that are gone."""
        ke, g = 0.0, self.g
        alive = set()
        for b in self.O.bodies:
            if b is not None and b.dynamic:
                ke += kinetic_energy_j(b)
                z = b.state.pos[2]
                first = self.z_first.get(b.id)
                if first is None:
                    first = self.z_first[b.id] = (b.state.mass, z)
                self.z_last[b.id] = z
                alive.add(b.id)
        for bid in [i for i in self.z_first if i not in alive]:   # removed (broken) bodies: keep their work
            m, z0 = self.z_first.pop(bid)
            self.dead_work_j += m * g * (z0 - self.z_last.pop(bid, z0))
        self.alive_work_j = sum(m * g * (z0 - self.z_last[i]) for i, (m, z0) in self.z_first.items())
        return ke + self.elastic_j()

    def gravity_work_j(self) -> float:
        """Work of gravity on the bodies so far (J), from their heights (see energy_j)."""
        return self.dead_work_j + self.alive_work_j

    # ------------------------------------------------------------------ per step
    def _trip(self, check: str, value: float, bound: float, what: str):
        if self.trip is None:
            self.trip = {"check": check, "value": value, "bound": bound, "step": self.O.iter,
                         "time_s": self.O.time, "message": f"guard {check}: {what} = {value:.6g} > {bound:.6g} "
                                                           f"at step {self.O.iter} (t = {self.O.time:.6g} s)"}
            self.O.pause()

    def __call__(self):
        O = self.O
        self.n_calls += 1
        self._step_overlap = {}
        self.min_dt = min(self.min_dt, O.dt)
        cfg = self.cfg
        for rid in self.registry.ids():
            b = O.bodies[rid]
            st = b.state
            if not (_finite_vec(st.pos) and _finite_vec(st.vel)):
                self.finite = False
                self._trip("finite", float("nan"), 0.0, f"rock body {rid} position/velocity not finite")
                return
            sp = st.vel.norm()
            if sp > self.max_speed:
                self.max_speed = sp
                self._speed_detail(b, sp)
            if sp > cfg["guard_speed_m_per_s"]:
                self._trip("max_rock_speed", sp, cfg["guard_speed_m_per_s"], f"speed of rock body {rid} (m/s)")
            for i in O.interactions.withBody(rid):
                if i.isReal:
                    self._overlap(i)
        if O.iter % self.period == 0:
            for b in O.bodies:
                if b is not None and b.dynamic and not (_finite_vec(b.state.pos) and _finite_vec(b.state.vel)):
                    self.finite = False
                    self._trip("finite", float("nan"), 0.0, f"body {b.id} position/velocity not finite")
                    return
            for i in O.interactions:
                if i.isReal:
                    self._overlap(i)
            ratio = self.energy_j() / max(self.e0 + self.gravity_work_j(), 1e-300)
            if not math.isfinite(ratio):
                self.finite = False
                self._trip("finite", ratio, 0.0, "energy not finite")
                return
            if ratio > self.max_energy_ratio:
                self.max_energy_ratio, self.max_energy_at = ratio, (O.iter, O.time)
            if ratio > cfg["guard_energy_ratio"]:
                self._trip("energy", ratio, cfg["guard_energy_ratio"],
                           "(kinetic + elastic) / (initial + gravity work)")

    def _speed_detail(self, b, sp: float):
        """Where the fastest rock body is when it sets a new record: step, time, its mass and
        generation, and every contact it has (partner, kind, penetration / smaller size, partner speed)."""
        info = self.registry[b.id]
        contacts = []
        for i in b.intrs():
            if not i.isReal:
                continue
            other = i.id2 if i.id1 == b.id else i.id1
            ob = self.O.bodies[other]
            contacts.append({"id": other, "kind": self._kind(i), "overlap_fraction": self._overlap(i),
                             "speed_m_per_s": ob.state.vel.norm() if ob is not None else None})
        self.max_speed_detail = {"step": self.O.iter, "time_s": self.O.time, "body_id": b.id,
                                 "mass_kg": b.state.mass, "generation": getattr(info, "generation", None),
                                 "speed_m_per_s": sp, "velocity_m_per_s": [b.state.vel[0], b.state.vel[1], b.state.vel[2]],
                                 "contacts": contacts[:20], "n_contacts": len(contacts)}

    def _kind(self, i) -> str:
        r1, r2 = i.id1 in self.registry, i.id2 in self.registry
        if isinstance(i.geom, PolyhedraGeom):
            return "rock_rock" if r1 and r2 else "rock_polyhedron"
        if r1 or r2:
            return "rock_rock" if r1 and r2 else "rock_sphere_or_wall"
        return "bed"

    def _overlap(self, i) -> float:
        """Overlap fraction of a real interaction, measured and recorded (worst per kind, worst
        overall, guard) once per step however many rock bodies share it."""
        key = (i.id1, i.id2)
        f = self._step_overlap.get(key)
        if f is not None:
            return f
        f = self._step_overlap[key] = self.overlap_fraction(i)
        k = self._kind(i)
        if f > self.by_kind.get(k, 0.0):
            self.by_kind[k] = f
        if f > self.max_overlap:
            g = i.geom
            b1, b2 = self.O.bodies[i.id1], self.O.bodies[i.id2]
            sizes = [self.size_m(b1), self.size_m(b2)]
            detail = {"kind": k, "geom": type(g).__name__}
            if isinstance(g, PolyhedraGeom):
                detail.update(penetration_volume_m3=g.penetrationVolume, depth_m=f * min(sizes),
                              yade_equivalent_penetration_depth_m=g.equivalentPenetrationDepth)
            else:
                detail.update(depth_m=g.penetrationDepth)
            detail["sizes_m"] = sizes
            detail["relative_speed_m_per_s"] = (b1.state.vel - b2.state.vel).norm()
            self.max_overlap, self.max_overlap_at = f, (self.O.iter, self.O.time, i.id1, i.id2)
            self.max_overlap_detail = detail
        if f > self.cfg["guard_overlap_fraction"]:
            self._trip("max_overlap", f, self.cfg["guard_overlap_fraction"],
                       f"overlap / smaller body size of contact {i.id1}-{i.id2}")
        return f

    def result(self) -> dict:
        return {"finite": self.finite, "max_rock_speed_m_per_s": self.max_speed,
                "max_rock_speed_detail": self.max_speed_detail,
                "max_overlap_fraction": self.max_overlap, "max_overlap_at": self.max_overlap_at,
                "max_overlap_detail": self.max_overlap_detail, "max_overlap_by_kind": self.by_kind,
                "max_energy_ratio": self.max_energy_ratio, "max_energy_at": self.max_energy_at,
                "initial_energy_j": self.e0, "gravity_work_j": self.gravity_work_j(), "min_dt_s": self.min_dt,
                "steps_monitored": self.n_calls, "trip": self.trip, "config": self.cfg,
                "safety_override": self.cfg.get("safety_override"), "dt_terms_initial": self.dt_terms, "steps": self.O.iter, "time_s": self.O.time}

    def write(self, status: str):
        d = self.result()
        d["status"] = status
        write_json_atomic(OUT, d)


_state = {"monitor": None}


def install(config_path: str = "stability.json") -> None:
    """Wrap timestep.timestep_terms and runtime.check_state (see the module doc)."""
    with open(config_path) as fh:
        cfg = json.load(fh)
    orig_terms = timestep.timestep_terms
    orig_check = runtime.check_state

    def timestep_terms(O, params, registry):
        if cfg.get("safety_override") is not None:
            params["fidelity"]["timestep_safety"] = float(cfg["safety_override"])
        terms = orig_terms(O, params, registry)
        if _state["monitor"] is None:
            O.dt = terms["dt_s"]
            mon = StabilityMonitor(O, params, registry, cfg)
            mon.dt_terms = dict(terms)
            _state["monitor"] = mon
            sys.modules["__main__"].__dict__["_stability_monitor"] = mon
            O.engines = O.engines + [PyRunner(command="_stability_monitor()", iterPeriod=1,
                                              label="stability_monitor")]
        return terms

    def check_state(O, registry, params):
        mon = _state["monitor"]
        if mon is not None and mon.trip is not None:
            mon.write("failed")
            raise runtime.SceneFailure(mon.trip["message"])
        orig_check(O, registry, params)
        if mon is not None and O.iter % max(1, 20 * mon.period) < params["output"]["record_period_steps"]:
            mon.write("running")

    timestep.timestep_terms = timestep_terms
    runtime.check_state = check_state
    orig_completion = runtime.write_completion

    def write_completion(params, t_wall0, extra=None, O=None):
        mon = _state["monitor"]
        if mon is not None and mon.trip is not None:   # whatever ended the scene's loop, a trip fails the run
            mon.write("failed")
            raise runtime.SceneFailure(mon.trip["message"])
        if mon is not None:
            mon.write("completed")
            extra = dict(extra or {})
            extra["stability"] = {k: v for k, v in mon.result().items() if k != "config"}
        orig_completion(params, t_wall0, extra, O)

    runtime.write_completion = write_completion
    yade.O.trackEnergy = True
