"""The one numerical fidelity of the rockfall scene, the same for every job (docs/convergence.md).

A fidelity is every numerical setting of a rockfall run, each relative to the block it
simulates (on a bed shared by an event's blocks, relative to the event's largest block: every
smaller block then meets a relatively larger bed). ``rockfrag run``'s defaults, the quick study,
the paper preset, ``calibrate-field`` and ``validate`` all take :data:`DEFAULT_FIDELITY`;
``rockfrag convergence --jobs`` shows it and tests/host/test_job_fidelity.py holds it. A
parameter fitted at this fidelity is used only at it.

Why each value (seed 1, limestone D = 0.5 m; docs/convergence.md has the table):

* bed side 3 D: 9 and 15 D move E1 by +1.0 % (h 50 m) and -2.9 % (h 200 m) on a D/5 ground;
* bed 1 D deep on a 2 D base of grains twice as coarse (``bed_base_depth_D``, ``bed_base_grain_factor``):
  a 1 D bed on the rigid floor is not converged (E1 against 2 D: +14.2 / +15.7 % on the D/10 ground
  at h 50 / 200 m, three seeds; against 3 D on the D/4 ground: +18.6 / +14.1 % at h 16.5 / 60 m,
  16 pairs of bed and block seeds), and 2 D of fine grains costs 2 to 6 times the CPU. On the D/10
  ground the 2 D base (of D/5 grains) is within 10 % of 2 D in each of six runs (medians of three
  seeds -3.8 % at h 50 m, +6.7 % at 200 m). On the D/4 ground a base of D/2 grains was within 10 % of
  3 D of fine grains in E1 (+6.6 / +5.2 %) but swallowed the pieces (next item), so there the base is
  of the ground's own grains: the bed is the 3 D reference itself (2 D of it: +2.5 / +0.6 %);
* rigid walls (``"omitted"``): absorbing walls move E1 by -3.7 %;
* time step 0.3 of the P-wave step: +5.1 % against 0.15;
* breakage callback every step: 5 steps move E1 by +2.2 %;
* smallest simulated fragment 0.1 D: the resolved Br (sizes above 0.1 D) is converged at h 200 m
  (-0.001 against 0.05 D, three seeds), not at 60 m (+0.22 / +0.36 / +0.11 from 0.2 D; -0.19
  against 0.05 D, one seed, the fragments' draws differing between cut-offs); the full-range Br is
  not converged anywhere pieces break again (+0.09 per halving at 200 m: the cascade breaks every
  simulated piece again, the fines below the cut-off never); a halving costs 2 to 53 times the CPU
  (D/4 ground, docs/convergence.md);
* the base's grain at most 2.5 times the smallest simulated fragment (``bed_base_grain_max_over_min_fragment``,
  :func:`base_grain_factor`): in a base of grains 5 and 4 times the smallest fragment (the D/4 ground's
  base of D/2 and of 0.4 D grains) the pieces go on sinking after the impact (the deepest by 0.13 to
  0.67 D from 0.3 to 0.6 s), in the ground's own grains (2.5 times) all but the odd piece keep their
  depths from 0.3 s (0 to 0.14 D; three pairs each, docs/convergence.md, "Where the pieces go"). On the grid's D/10 ground the base stays 0.2 D (2 times, not measured for sinking); on
  the quick study's D/4 ground the base is of the ground's grains, one layer 3 D deep; on a field
  event's D_max/5 ground 0.25 D_max;
* rest at 0.1 sqrt(g D): within 0.3 % of 0.05 in the unbroken block's run-out at h 6 m and within
  1 % in the one piece's travel at 200 m (D/4 ground); not yet measured where broken pieces settle
  for long.

The bed's grain is not in it: it is the ground (the paper's D/10 on the grid), each job's own.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Fidelity:
    """The numerical settings of a rockfall run, relative to the block (or the event's largest)."""

    bed_extent_D: float            # bed side / D
    bed_depth_D: float             # bed depth / D (of the ground's grains)
    bed_base_depth_D: float        # depth of the coarser base under it / D (0: a rigid floor under the bed)
    bed_base_grain_factor: float   # the base's grain / the bed's, at most
    bed_base_grain_max_over_min_fragment: float   # and at most this x the smallest simulated fragment
    bed_far_field: str             # what bounds the bed (yade_scripts/far_field.py)
    timestep_safety: float         # fraction of the P-wave step
    breakage_period_steps: int     # breakage callback period
    min_fragment_D: float          # smallest simulated fragment / D (below: fines)
    end_criterion: str             # how a run ends (yade_scripts/run_end.py)
    end_rest_speed_fraction: float  # at rest: slower than this x sqrt(g D)

    def as_dict(self) -> dict:
        return asdict(self)


#: the fidelity of every rockfall job (module docstring)
DEFAULT_FIDELITY = Fidelity(bed_extent_D=3.0, bed_depth_D=1.0, bed_base_depth_D=2.0, bed_base_grain_factor=2.0,
                            bed_base_grain_max_over_min_fragment=2.5,
                            bed_far_field="omitted", timestep_safety=0.3,
                            breakage_period_steps=1, min_fragment_D=0.1, end_criterion="rest",
                            end_rest_speed_fraction=0.1)


def base_grain_factor(bed_grain_over_D: float, min_fragment_D: float | None = None,
                      fidelity: Fidelity = DEFAULT_FIDELITY) -> float:
    """The base's grain / the bed's on a ground of grains ``bed_grain_over_D`` (x the block the bed is made
    for): ``bed_base_grain_factor``, but the base's grain no coarser than
    ``bed_base_grain_max_over_min_fragment`` x the smallest simulated fragment (``min_fragment_D``; default
    the fidelity's), and never finer than the bed's (1: the base is more of the ground's grains).

    The pieces must not sink into the base's pores (docs/convergence.md, "Where the pieces go"): in
    base grains 4 and 5 times the smallest fragment they do, in grains 2.5 times it all but the odd one
    keep their depths.

    >>> base_grain_factor(0.1)     # the grid's D/10 ground: a base of 0.2 D grains
    2.0
    >>> base_grain_factor(0.25)    # the quick study's D/4 ground: the ground's grains all the way down
    1.0
    >>> base_grain_factor(0.2)     # a field event's D_max/5 ground: 0.25 D_max
    1.25
    """
    f = fidelity
    frag = f.min_fragment_D if min_fragment_D is None else float(min_fragment_D)
    cap = f.bed_base_grain_max_over_min_fragment * frag / float(bed_grain_over_D)
    return float(max(1.0, min(f.bed_base_grain_factor, round(cap, 9))))


def departures(fitted_at: dict | None, fidelity: Fidelity = DEFAULT_FIDELITY) -> dict:
    """The settings where a parameter's fitting fidelity (``fitted_at``: a provenance's
    ``fidelity`` table, data/materials.toml) differs from ``fidelity``: {name: (fitted, now)}.
    No ``fidelity`` recorded, or a setting missing from it (one added since), is a departure too:
    never silently equal.

    >>> departures({"bed_extent_D": 2.0, "bed_depth_D": 0.5, "min_fragment_D": 0.25})["bed_depth_D"]
    (0.5, 1.0)
    >>> departures({**DEFAULT_FIDELITY.as_dict(), "bed_base_depth_D": 0.0})
    {'bed_base_depth_D': (0.0, 2.0)}
    >>> departures(DEFAULT_FIDELITY.as_dict())
    {}
    """
    if not fitted_at:
        return {"fidelity": ("not recorded", "one fidelity")}
    now = fidelity.as_dict()
    return {k: (fitted_at.get(k, "not recorded"), v) for k, v in now.items() if fitted_at.get(k, _MISSING) != v}


_MISSING = object()
