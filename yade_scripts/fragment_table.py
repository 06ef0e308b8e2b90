"""fragments.csv's columns and rows, shared by both engines' writers (stdlib only).

One row per rock body at the run's end: its identity and size, where its centroid is and how fast
it moves, its ``state`` (:data:`FRAGMENT_STATES`), its horizontal ``travel_m`` from the block's
first contact point (empty without one), and for a body that left the bed where and how fast it
left (``exit_*``). yade_scripts/outputs.py and liggghts_scripts/outputs.py write it.
"""
from __future__ import annotations

import math

FRAGMENT_COLUMNS = ("id", "parent_id", "generation", "volume_m3", "mass_kg", "d_eq_m",
                    "x_m", "y_m", "z_m", "vx_m_per_s", "vy_m_per_s", "vz_m_per_s", "speed_m_per_s",
                    "state", "travel_m", "exit_time_s", "exit_x_m", "exit_y_m", "exit_z_m", "exit_speed_m_per_s")
#: a body's ``state`` at the end: "rest" (touching something, slower than the run's rest speed),
#: "moving" (a cut run), "run_out" (it left the bed and ran out as a lumped mass: x, y, z where it
#: came to rest, velocity zero, exit_* where and how fast it left the bed, yade_scripts/ground.py),
#: or "left_domain" (run_out "dem": parked where it left the domain, with the velocity it had)
FRAGMENT_STATES = ("rest", "moving", "run_out", "left_domain")


def rest_or_moving(fast_m_per_s: float, touching: bool, rest_speed_m_per_s=None, judged_at_rest: bool = False) -> str:
    """"rest" for a body touching something whose fastest material point (|v| + |w| d_eq / 2) is slower
    than the run's rest speed (without one: not moving at all), else "moving". ``judged_at_rest``: the
    run's rest rule "window" judged it at rest at its last check (yade_scripts/run_end.py ``RestRule``),
    which stands in for contact at this instant (a rattling piece may touch nothing just then).

    >>> rest_or_moving(0.05, True, 0.2), rest_or_moving(0.05, False, 0.2), rest_or_moving(0.05, True)
    ('rest', 'moving', 'moving')
    >>> rest_or_moving(0.05, False, 0.2, judged_at_rest=True), rest_or_moving(0.5, False, 0.2, judged_at_rest=True)
    ('rest', 'moving')
    """
    slow = fast_m_per_s < rest_speed_m_per_s if rest_speed_m_per_s is not None else fast_m_per_s == 0.0
    return "rest" if slow and (touching or judged_at_rest) else "moving"


def fragment_row(info, pos, vel, state: str, origin_xy=None, t_exit: str = "", exit_cols=None) -> list:
    """One row of fragments.csv (:data:`FRAGMENT_COLUMNS`; floats as repr, so a run's file is exact).

    >>> from types import SimpleNamespace as N
    >>> fragment_row(N(body_id=3, parent_id=1, generation=1, volume_m3=0.5, mass_kg=1350.0, d_eq_m=0.98),
    ...              (3.0, 4.0, 0.2), (0.0, 0.0, 0.0), "rest", origin_xy=(0.0, 0.0))[12:15]
    ['0.0', 'rest', '5.0']
    """
    travel = repr(math.hypot(pos[0] - origin_xy[0], pos[1] - origin_xy[1])) if origin_xy is not None else ""
    return ([info.body_id, info.parent_id, info.generation, repr(info.volume_m3), repr(info.mass_kg),
             repr(info.d_eq_m)] + [repr(float(x)) for x in pos] + [repr(float(x)) for x in vel]
            + [repr(math.sqrt(sum(float(x) * float(x) for x in vel))), state, travel, t_exit]
            + list(exit_cols or ["", "", "", ""]))
