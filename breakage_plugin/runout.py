"""Run-out of a piece on flat ground as a lumped mass: flights, rebounds, sliding to rest (numpy only).

A piece that leaves the granular bed's footprint of a rockfall scene travels on over flat ground
of the lithology's material (the paper's bed extends beyond 20 D; ours is a few D wide). Its
motion there is the lumped-mass rebound model of rockfall trajectory codes (RockGIS: a block is a
point with position and velocity, following parabolic flights between impacts on the terrain,
each impact applying restitution and friction): here

* **flight**: z(t) = z0 + vz t - g t^2 / 2 until its centre is ``radius_m`` above the ground;
* **impact**: the normal speed is reversed and scaled by the restitution e (Table 2), the
  tangential speed loses the Coulomb impulse mu (1 + e) |v_n| (at most all of it);
* **sliding**: once a rebound's normal speed is below ``rest_speed_m_per_s``, it slides at the
  deceleration mu g to rest.

Spin and the piece's shape are left out (a lumped mass), and so are the other pieces.

>>> r = lumped_runout((0.0, 0.0, 1.0), (3.0, 0.0, 0.0), 0.05, 0.0, 0.5, 0.4, 9.81, 0.01)
>>> round(r.rest_xyz_m[0], 3), r.bounces > 0
(1.501, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["RunOut", "lumped_runout"]

#: rebounds after which a piece is taken to slide (a bound on the loop; never reached in practice)
MAX_BOUNCES = 10_000


@dataclass(frozen=True)
class RunOut:
    """Where and when a piece comes to rest (m, s from the hand-off), and how it got there."""

    rest_xyz_m: tuple
    time_s: float
    bounces: int
    flight_length_m: float     # horizontal distance covered in flights
    slide_length_m: float      # horizontal distance covered sliding


def lumped_runout(pos_m, vel_m_per_s, radius_m: float, z_ground_m: float, restitution: float, friction: float,
                  g_m_per_s2: float, rest_speed_m_per_s: float) -> RunOut:
    """The run-out of a piece at ``pos_m`` moving at ``vel_m_per_s`` over flat ground at ``z_ground_m``
    (module doc). ``radius_m``: the height of its centre above the ground when it touches it."""
    if not (0.0 <= restitution < 1.0 and friction >= 0.0 and g_m_per_s2 > 0.0 and radius_m >= 0.0):
        raise ValueError(f"lumped_runout: restitution {restitution!r} must be in [0, 1), friction {friction!r} "
                         f">= 0, g {g_m_per_s2!r} > 0 and radius {radius_m!r} >= 0")
    x, y, z = (float(c) for c in pos_m)
    vx, vy, vz = (float(c) for c in vel_m_per_s)
    z_touch = float(z_ground_m) + float(radius_m)
    t = flight = 0.0
    bounces = 0
    while bounces < MAX_BOUNCES:
        h = max(z - z_touch, 0.0)                      # flight down to the ground (or up and down again)
        tf = (vz + math.sqrt(vz * vz + 2.0 * g_m_per_s2 * h)) / g_m_per_s2 if (h > 0.0 or vz > 0.0) else 0.0
        x, y, t = x + vx * tf, y + vy * tf, t + tf
        flight += math.hypot(vx, vy) * tf
        vn = -(vz - g_m_per_s2 * tf)                   # speed into the ground at touch-down (>= 0)
        z = z_touch
        vt = math.hypot(vx, vy)
        dvt = min(vt, friction * (1.0 + restitution) * vn)
        if vt > 0.0:
            vx, vy = vx * (vt - dvt) / vt, vy * (vt - dvt) / vt
        vz = restitution * vn
        bounces += 1
        if vz < rest_speed_m_per_s:
            break
    vt = math.hypot(vx, vy)
    slide = vt * vt / (2.0 * friction * g_m_per_s2) if friction > 0.0 and vt > rest_speed_m_per_s else 0.0
    if slide > 0.0:
        x, y = x + vx / vt * slide, y + vy / vt * slide
        t += vt / (friction * g_m_per_s2)
    return RunOut(rest_xyz_m=(x, y, z), time_s=t, bounces=bounces, flight_length_m=flight, slide_length_m=slide)
