"""The one numerical fidelity of the rockfall scene, the same for every job (docs/convergence.md).

A fidelity is every numerical setting of a rockfall run, each relative to the block it
simulates (on a bed shared by an event's blocks, relative to the event's largest block: every
smaller block then meets a relatively larger bed). ``rockfrag run``'s defaults, the quick study,
the paper preset, ``calibrate-field`` and ``validate`` all take :data:`DEFAULT_FIDELITY`;
``rockfrag convergence --jobs`` shows it and tests/host/test_job_fidelity.py holds it. A
parameter fitted at this fidelity is used only at it.

Why each value (seed 1, limestone D = 0.5 m; docs/convergence.md has the table):

* bed side 3 D: 9 and 15 D move E1 by +1.0 % (h 50 m) and -2.9 % (h 200 m) on a D/5 ground;
* bed depth 1 D: within 9 % of 3 D on a D/5 ground, but not converged on the D/10 ground: E1
  +14.2 % (h 50 m) and +15.7 % (h 200 m) against 2 D (medians of three seeds, +3 to +39 %); 2 D
  costs 3 to 6 times the CPU. The same 2 D bed with its lower half of grains twice as coarse
  (``bed_base_depth_factor`` 1) is within 10 % of it on every seed (medians +1.1 and +2.0 %) at
  1.0 to 1.4 times the 1 D bed's CPU. On the quick study's D/4 ground 1 D is +17 / +20 % (h 16.5 /
  60 m, four seeds) and the base, settled too thick in so narrow a box, is worse: not the default;
* rigid walls (``"omitted"``): absorbing walls move E1 by -3.7 %;
* time step 0.3 of the P-wave step: +5.1 % against 0.15;
* breakage callback every step: 5 steps move E1 by +2.2 %;
* smallest simulated fragment 0.1 D: not converged (on a D/4 ground Br moves by 0.03 to 0.04
  from 0.2 to 0.1 D at h 16.5 and 60 m, but by +0.11 at 200 m and +0.09 again to 0.05 D, where
  the cascade breaks every fragment down to the cut-off); a halving costs 3 to 17 times the CPU;
* rest at 0.1 sqrt(g D): within 0.3 % of 0.05 in the unbroken block's run-out at h 6 m (D/4
  ground); not yet measured where blocks break.

The bed's grain is not in it: it is the ground (the paper's D/10 on the grid), each job's own.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Fidelity:
    """The numerical settings of a rockfall run, relative to the block (or the event's largest)."""

    bed_extent_D: float            # bed side / D
    bed_depth_D: float             # bed depth / D
    bed_far_field: str             # what bounds the bed (yade_scripts/far_field.py)
    timestep_safety: float         # fraction of the P-wave step
    breakage_period_steps: int     # breakage callback period
    min_fragment_D: float          # smallest simulated fragment / D (below: fines)
    end_criterion: str             # how a run ends (yade_scripts/run_end.py)
    end_rest_speed_fraction: float  # at rest: slower than this x sqrt(g D)

    def as_dict(self) -> dict:
        return asdict(self)


#: the fidelity of every rockfall job (module docstring)
DEFAULT_FIDELITY = Fidelity(bed_extent_D=3.0, bed_depth_D=1.0, bed_far_field="omitted", timestep_safety=0.3,
                            breakage_period_steps=1, min_fragment_D=0.1, end_criterion="rest",
                            end_rest_speed_fraction=0.1)


def departures(fitted_at: dict | None, fidelity: Fidelity = DEFAULT_FIDELITY) -> dict:
    """The settings where a parameter's fitting fidelity (``fitted_at``: a provenance's
    ``fidelity`` table, data/materials.toml) differs from ``fidelity``: {name: (fitted, now)}.
    No ``fidelity`` recorded: {"fidelity": ("not recorded", ...)}, never silently equal.

    >>> departures({"bed_extent_D": 2.0, "bed_depth_D": 0.5, "min_fragment_D": 0.25})
    {'bed_extent_D': (2.0, 3.0), 'bed_depth_D': (0.5, 1.0), 'min_fragment_D': (0.25, 0.1)}
    >>> departures({"bed_extent_D": 3.0, "bed_depth_D": 1.0})
    {}
    """
    if not fitted_at:
        return {"fidelity": ("not recorded", "one fidelity")}
    now = fidelity.as_dict()
    return {k: (v, now[k]) for k, v in fitted_at.items() if k in now and v != now[k]}
