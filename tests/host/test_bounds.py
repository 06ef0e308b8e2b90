"""Physical bounds of the specs (workflows/scene/bounds.py) and the projected cost of a run.

The projection is checked against what was measured (docs/scenes.md): the default rockfall's
time step (5.0e-6 s) and steps (28,750), its wall time (35 min under load) below the projected
upper bound, and the tiny test rockfall's 12 s below its own.
"""
import math

import pytest

from workflows.cli.run import time_limit_s
from workflows.scene import bounds
from workflows.scene.specs import DropWeightSpec, RockfallSpec


def test_every_bound_says_why():
    for name, b in bounds.BOUNDS.items():
        assert len(b.why) > 20, name
        assert b.lo is None or b.hi is None or b.lo < b.hi


@pytest.mark.parametrize("field, lo, hi", [("block_size_m", 0.05, 20.0), ("height_m", 0.0, 2000.0)])
def test_rockfall_bounds_are_inclusive_and_refused_beyond(field, lo, hi):
    base = dict(lithology="limestone", block_size_m=1.0, height_m=10.0)
    for v in (lo, hi):
        RockfallSpec(**{**base, field: v}).validate()
    for v in (lo - 1e-9 if lo else -1e-9, hi * (1 + 1e-9), math.nan):
        with pytest.raises(ValueError, match=field):
            RockfallSpec(**{**base, field: v}).validate()


@pytest.mark.parametrize("field, value", [("particle_size_m", 1e-5), ("particle_size_m", 0.2), ("velocity_m_per_s", 0.01),
                                          ("velocity_m_per_s", 50.0), ("ball_diameter_m", 1e-4)])
def test_drop_weight_bounds(field, value):
    d = dict(lithology="limestone", particle_size_m=0.02, velocity_m_per_s=2.0)
    with pytest.raises(ValueError, match=field):
        DropWeightSpec(**{**d, field: value}).validate()


def test_bed_sphere_count_bound():
    assert bounds.bed_sphere_count(10, 3, 1) == pytest.approx(8787, rel=0.01)    # the default bed (measured 8,787)
    assert bounds.bed_sphere_count(10, 20, 2) < bounds.MAX_BED_SPHERES           # the paper's bed stays possible
    with pytest.raises(ValueError, match="bed spheres"):
        RockfallSpec("limestone", 1.0, 10.0, bed_size_ratio=40, bed_extent_factor=20).validate()


def test_smallest_fragment_is_bounded_relative_to_the_rock():
    RockfallSpec("limestone", 1.0, 10.0, min_fragment_size_m=0.01).validate()
    with pytest.raises(ValueError, match="min_fragment_size_m / rock size"):
        RockfallSpec("limestone", 1.0, 10.0, min_fragment_size_m=0.009).validate()


def test_projection_matches_the_measured_default_rockfall():
    c = bounds.projected_cost(RockfallSpec("limestone", 1.0, 10.0))
    assert c.dt_s == pytest.approx(5.0e-6, rel=0.02)       # docs/scenes.md: dt = 5.0e-6 s (P-wave term)
    spec = RockfallSpec("limestone", 1.0, 10.0)
    assert c.steps == pytest.approx(spec.default_max_time_s() / 5.0e-6, rel=0.02)   # to the time guard: an upper bound
    assert c.wall_upper_s > 35 * 60                         # measured 35 min under load
    tiny = RockfallSpec("limestone", 0.2, 2.0, bed_size_ratio=4, bed_extent_factor=2, bed_depth_factor=0.5,
                        max_time_s=0.02, end_criterion="max_time", breakage_enabled=True)
    assert bounds.projected_cost(tiny).wall_upper_s > 12.3   # measured 12.3 s (8,051 steps)


def test_smaller_blocks_cost_more_and_the_bound_stops_the_runaway():
    """Steps to the impact's time scale (the end "max_time"): dt and 2 D / v both scale with D, so the
    count does not, down to ~0.3 m where the 20 ms floor adds steps."""
    at = {D: bounds.projected_cost(RockfallSpec("limestone", D, 10.0, end_criterion="max_time")).steps
          for D in (0.05, 0.2, 1.0)}
    assert at[0.05] > at[0.2] == pytest.approx(at[1.0], rel=0.01)
    # the default bed on its base holds 10,959 bodies (8,787 on a rigid floor): 4.1 h, not a runaway
    assert bounds.projected_cost(RockfallSpec("limestone", 0.05, 10.0, end_criterion="max_time")).wall_upper_s < 5 * 3600


def test_default_time_limit_and_its_override():
    spec = RockfallSpec("limestone", 1.0, 10.0)
    limit = time_limit_s(None, spec)
    assert limit == pytest.approx(3 * bounds.projected_cost(spec).wall_upper_s)
    dw = DropWeightSpec("limestone", 0.02, 2.0)
    assert time_limit_s(None, dw) == bounds.MIN_TIME_LIMIT_S
    assert time_limit_s("120", spec) == 120.0 and time_limit_s("none", spec) is None
    for bad in ("0", "-1", "inf", "soon"):
        with pytest.raises(ValueError, match="--timeout"):
            time_limit_s(bad, spec)
