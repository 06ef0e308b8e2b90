"""The time step of a scene (runs inside YADE).

``set_timestep(O, params, registry)`` sets and returns

    dt = min( safety * min_i r_i sqrt(rho_i / E_i),              (P-wave step)
              overlap_fraction * d_min / v_impact )              (overlap bound)

* The first term is YADE's ``PWaveTimeStep`` rule extended to polyhedra: over every
  dynamic body, r_i = half its equivalent diameter, E_i its Young's modulus (for a rock
  polyhedron the lithology's E, since its PolyhedraMat holds E / d_eq), rho_i its
  density. For the contact stiffnesses of :mod:`yade_scripts.contact` (k ~ E d) the
  oscillation period of a contact is about 2 pi * 2 r sqrt(rho/E), so the P-wave step is
  about a twelfth of it; ``safety`` (params["fidelity"]["timestep_safety"], default
  0.3) leaves room for the dashpot, which lowers the critical step of a linear
  spring-dashpot by sqrt(1 + zeta^2) - zeta (0.72 at e = 0.33).
* The second bounds the approach per step at impact: v * dt <=
  overlap_fraction * d_min (params["fidelity"]["overlap_per_step_fraction"], default
  0.002), d_min the smallest dynamic body's size. It governs fast impacts (h of 100 m
  and more on small bed particles). v is the impact speed (params["fidelity"]
  ["overlap_speed"] = "impact", the default) or, with "current", the speed of the fastest
  body of the scene now (the speed at which it can approach a resting one), never above
  the impact speed: once the impact has slowed everything down, the step is the P-wave
  step alone. With "current" the scene calls :func:`set_timestep` again at every monitor
  check.

The breakage callback calls it again after a replacement (smaller bodies, smaller step).
Bodies that are not rocks (bed, ball, anvil) never change within a run: their term is
computed once and kept in ``registry.static`` (a Python loop over 9,000 bed spheres
cost about 30 ms).
"""
from __future__ import annotations

import math

import yade
from yade.wrapper import Polyhedra, Sphere

#: the speeds of the overlap bound (params["fidelity"]["overlap_speed"]; the host's copy is
#: workflows/scene/spec_base.py OVERLAP_SPEEDS, tied by tests/host/test_vocabularies.py)
OVERLAP_SPEEDS = ("impact", "current")


def body_size_and_wave_speed(b, params: dict, registry) -> tuple[float, float]:
    """(equivalent diameter d (m), P-wave speed sqrt(E/rho) (m/s)) of one body."""
    if b.id in registry:
        info = registry[b.id]
        return info.d_eq_m, math.sqrt(params["material"]["young_pa"] / info.density_kg_per_m3)
    if isinstance(b.shape, Sphere):
        return 2.0 * b.shape.radius, math.sqrt(b.mat.young / b.mat.density)
    if isinstance(b.shape, Polyhedra):
        d = (6.0 * b.shape.GetVolume() / math.pi) ** (1.0 / 3.0)
        return d, math.sqrt(b.mat.young * d / b.mat.density)
    return math.inf, 0.0


def _scan(bodies, params, registry, rocks: bool) -> tuple[float, float]:
    """(min 0.5 d / c, min d) over the dynamic bodies that are rocks (or, rocks=False, are not)."""
    pwave, d_min = math.inf, math.inf
    for b in bodies:
        if b is None or not b.dynamic or b.isClumpMember or (b.id in registry) != rocks:
            continue    # a clump's size is its fragment's (registry), not its members'
        d, c = body_size_and_wave_speed(b, params, registry)
        if c > 0:
            pwave = min(pwave, 0.5 * d / c)
            d_min = min(d_min, d)
    return pwave, d_min


def _current_speed(O) -> float:
    """Largest speed (m/s) of a moving body now (a clump counts once, its members not).

    A Python loop (about 12 ms for 9,000 bodies, once per monitor check): YADE's
    ``NewtonIntegrator.maxVelocitySq`` is not the largest squared speed (it read 0.5 for a
    sphere moving at 10 m/s in YADE 2023.02a).
    """
    return math.sqrt(max((b.state.vel.squaredNorm() for b in O.bodies
                          if b is not None and b.dynamic and not b.isClumpMember), default=0.0))


def timestep_terms(O, params: dict, registry) -> dict:
    """The two candidate steps and what set them (see the module doc)."""
    fid = params["fidelity"]
    static = getattr(registry, "static", None)
    if static is not None and "timestep_others" in static:
        others = static["timestep_others"]
    else:
        others = _scan(O.bodies, params, registry, rocks=False)
        if static is not None:
            static["timestep_others"] = others
    rocks = _scan((O.bodies[i] for i in registry.ids()), params, registry, rocks=True)
    pwave, d_min = min(others[0], rocks[0]), min(others[1], rocks[1])
    v = v_impact = float(params.get("impact_velocity_m_per_s", 0.0))
    speed = fid.get("overlap_speed", OVERLAP_SPEEDS[0])
    if speed not in OVERLAP_SPEEDS:
        raise ValueError(f"params['fidelity']['overlap_speed'] must be one of {OVERLAP_SPEEDS}, got {speed!r}")
    if speed == "current" and O.iter > 0:
        v = min(v_impact, _current_speed(O))
    overlap = fid["overlap_per_step_fraction"] * d_min / v if v > 0 else math.inf
    return {"pwave_step_s": pwave, "safety": fid["timestep_safety"], "d_min_m": d_min, "overlap_speed_m_per_s": v,
            "overlap_step_s": overlap, "dt_s": min(fid["timestep_safety"] * pwave, overlap)}


def set_timestep(O=None, params: dict | None = None, registry=None) -> float:
    """Set ``O.dt`` from :func:`timestep_terms` and return it (s)."""
    O = O or yade.O
    terms = timestep_terms(O, params, registry)
    dt = terms["dt_s"]
    if not (dt > 0 and math.isfinite(dt)):
        raise RuntimeError(f"time step is not a positive finite number: {terms}")
    O.dt = dt
    return dt
