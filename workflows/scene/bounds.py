"""Physical bounds of the scene inputs, each with its reason, the bounds of every count and
period, and the projected cost of a run.

Every size, height and speed a spec accepts lies in a range of :data:`BOUNDS`; every count and
period (seeds, record and breakage periods, threads, trials, bootstrap resamples, replicates,
blocks) in a range of :data:`COUNTS`; the reason stands beside each (docs/scenes.md, "Bounds",
gives the numbers behind them). The specs (``scene/specs.py``) check their fields with
:func:`check` and :func:`check_count`, the commands their options with :func:`check_count`, so
the same message names the parameter wherever it came from (a CLI option, a scene or sweep
file, an IBSD row), before anything expensive starts.

:func:`projected_cost` estimates, before YADE starts, how many bodies and steps a run will
have and an upper bound of its wall time on this kind of machine; ``rockfrag run`` derives
its default time limit from it (:func:`default_time_limit_s`).

Cost model (yade_scripts/timestep.py; docs/scenes.md, "Bounds"):
    dt = min(safety * d_min / (2 c), overlap_fraction * d_min / v_impact),  c = sqrt(E / rho)
    steps = max_time / dt
    wall <= startup + steps * (max(n_bodies / R, t_step) + t_poly * n_fragments)
d_min is the smallest body (the smallest bed sphere, the block or particle, the ball and, with
breakage on, the smallest fragment); R and t_step are the slowest body-step rate and the
slowest step measured in the completed runs of this machine (2 cores shared with other jobs);
with breakage on, n_fragments = (rock size / smallest fragment)^2 polyhedra (131 seen for 0.1 D)
cost t_poly each per step.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class Bound:
    """A closed range [lo, hi] (None: no bound on that side; ``lo_open``: lo itself excluded)."""

    lo: float | None
    hi: float | None
    why: str
    lo_open: bool = False


#: the smallest rockfall block (m). The simulated time is at least 20 ms (the scene's default
#: end) while the time step is proportional to D (the P-wave step of the D/10 bed spheres), so
#: the steps grow as 1/D: at the default fidelity a 0.05 m block takes 80,000 steps of 8,787
#: bodies, projected at most 3.3 h without breakage here (1 h at the median rate); 1e-6 m would
#: take 4e9 steps. Below 0.05 m a rock is a drop-weight particle (that scene covers 1 mm to 0.1 m).
BLOCK_SIZE_MIN_M = 0.05
#: the largest rockfall block (m): 5x the largest block of the paper's Table 4 (4 m) and of the
#: field events of Table 1 (Lluca's 8.47 m3, D = 2.5 m). A 20 m block (4,200 m3, 11 kt) is a rock
#: avalanche, not one block breaking on impact; the breakage model is calibrated on 5 cm particles.
BLOCK_SIZE_MAX_M = 20.0

BOUNDS = {
    "block_size_m": Bound(BLOCK_SIZE_MIN_M, BLOCK_SIZE_MAX_M,
                          "0.05 m: the steps grow as 1/D, and a 5 cm block already takes up to 3 h here at the "
                          "default fidelity; 20 m: 5x the paper's largest block"),
    "height_m": Bound(0.0, 2000.0,
                      "0: a block set on the bed; 2000 m, 198 m/s without drag, is above the highest rock walls "
                      "of ~1.3 km and the ~170 m/s terminal speed in air of a 1 m block; the paper's highest is 200 m"),
    "particle_size_m": Bound(0.001, 0.1,
                             "drop-weight particles: at 1 mm the time step is ~1e-7 s, at 0.1 m the 88 mm ball is "
                             "already smaller than the particle; the paper's are 45-53 mm"),
    "velocity_m_per_s": Bound(0.1, 10.0,
                              "drop-weight impact speeds: the paper's 1 to 2.5 m/s, widened to reach energies well "
                              "below and far above Emin"),
    "ball_diameter_m": Bound(0.01, 1.0,
                             "the ball's P-wave step is proportional to its diameter, 3e-7 s at 1 cm; the paper's "
                             "ball is 88 mm"),
    "bed_size_ratio": Bound(2.0, 50.0,
                            "D / bed sphere: at least 2, so that the block rests on several spheres; at most 50, "
                            "the spheres grow as its cube"),
    "bed_extent_factor": Bound(1.0, 50.0, "bed side / D: at least the block, at most 2.5x the paper's 20 D"),
    "bed_depth_factor": Bound(0.2, 20.0, "bed depth / D: 0.2 D holds two layers of D/10 spheres; 10x the paper's 2 D"),
    "bed_base_depth_factor": Bound(0.0, 40.0, "depth of the bed's coarser base / D: 0 (none) up to twice the "
                                   "bed's own limit (a field event's shared bed puts 2 D_max under a block of D_max / 20)"),
    "min_fragment_fraction": Bound(0.01, 1.0,
                                   "smallest fragment / rock size: every body's time step is proportional to the "
                                   "smallest fragment; 0.01 gives 100x smaller steps than the rock's"),
    "max_time_s": Bound(0.0, 60.0,
                        "simulated seconds: the rockfall's time guard is 10 sqrt(D / g) + 2 v / g, 17 s for a 4 m "
                        "block from 200 m (a piece thrown up at the impact speed falls back after 2 v / g = 12.8 s); "
                        "60 s at a 5e-6 s step would be 1.2e7 steps", lo_open=True),
    "gravity_m_per_s2": Bound(0.0, 30.0, "from none to above Jupiter's 24.8 m/s2"),
    "timestep_safety": Bound(0.01, 1.0,
                             "fraction of the P-wave step: above 1 the step is unstable; dt and the run's steps "
                             "follow it, and 0.01 already takes 30x the default 0.3's steps"),
    "overlap_per_step_fraction": Bound(1e-4, 0.1,
                                       "v dt / smallest body: 0.1 lets bodies overlap a tenth of a size per step; "
                                       "1e-4 already takes 20x the default 0.002's steps"),
    "size_law_d0_m": Bound(0.0, 100.0,
                           "the size (m) above which the strength stops falling: 5x the largest block (20 m); "
                           "beyond, every block follows the power law below d0, and at 1e308 (d0/d)^phi "
                           "overflows to Emin = nan"),
    "volume_m3": Bound(math.pi / 6.0 * BLOCK_SIZE_MIN_M ** 3, math.pi / 6.0 * BLOCK_SIZE_MAX_M ** 3,
                       "an in-situ block is one rockfall run: its equivalent diameter must lie in block_size_m's "
                       f"range [{BLOCK_SIZE_MIN_M:g}, {BLOCK_SIZE_MAX_M:g}] m"),
}

#: the cores of this machine (the bound of --threads and --workers)
CORES = os.cpu_count() or 1

#: counts and periods (integers): name -> Bound, lo and hi included
COUNTS = {
    "seed": Bound(0, 2 ** 63 - 1, "seeds are 64-bit integers in params.json, the manifests and numpy's seed "
                                  "sequences (TOML's integers are 64-bit too)"),
    "bed_seed": Bound(0, 2 ** 63 - 1, "a 64-bit integer, as every seed"),
    "record_period_steps": Bound(1, 10_000,
                                 "energy.csv gets a row and the run-end check runs every period: the default "
                                 "rockfall (1 m, h 10 m) takes 28,733 steps, so 10,000 leaves it three checks; "
                                 "at 1e18 the end is never checked"),
    "breakage_period_steps": Bound(1, 10_000,
                                   "breakage is evaluated every period: an impact's contacts last about 20 "
                                   "steps, and 10,000 is a third of the default rockfall's steps; at 2^63 "
                                   "breakage is never evaluated"),
    "post_separation_steps": Bound(1, 10 ** 9, "steps after the ball leaves the particle; the run ends at "
                                               "max_time_s anyway, and 1e9 steps are 10 s at a 1e-8 s step"),
    "vtk_frames": Bound(0, 10_000, "VTK snapshots over the run, each a file of every body: 10,000 files per run"),
    "end_checks": Bound(1, 1000, "consecutive run-end checks that must agree: 1,000 are 50,000 steps at the "
                                 "rockfall's default record period"),
    "shape_n_vertices": Bound(8, 500, "points of a rock's hull: 8 make a closed body with a volume; every contact "
                                      "of two polyhedra intersects their hulls at each step"),
    "bed_tiles": Bound(1, 8, "copies of the settled bed side by side in x and y (a large bed without settling one): "
                             "8 x 8 copies of the default 3 D bed are 24 D wide, 562,000 spheres at D/10"),
    "clump_max_spheres": Bound(1, 7, "contact spheres of a clump fragment: the clump layout places at most 7"),
    "threads": Bound(1, CORES, f"YADE's OpenMP threads: at most the {CORES} cores of this machine (more "
                               "only share them)"),
    "workers": Bound(1, 4 * CORES, f"YADE processes side by side: at most 4 per core ({4 * CORES} here); "
                                   "each is a single-threaded YADE of a few hundred MB"),
    "trials": Bound(1, 1000, "drop-weight trials per energy level: a trial takes about 4 s here, so 1,000 "
                             "at the 5 default levels are 5 h per lithology and size"),
    "levels": Bound(1, 100, "velocity levels between 1 and 2.5 m/s: 100 are 0.015 m/s apart"),
    "trials_per_process": Bound(1, 1000, "trials sharing one YADE process"),
    "particle_sizes": Bound(1, 100, "particle sizes of one campaign, each a full set of levels and trials"),
    "n_boot": Bound(0, 100_000, "bootstrap resamples per fit: 1,000 (the default) take about 25 s for 192 "
                                "runs here, 100,000 about 40 min"),
    "field_replicates": Bound(1, 10_000, "replicates per IBSD and parameter value of calibrate-field: "
                                         "200 take about 8 min here, 10,000 about 7 h"),
    "validation_replicates": Bound(1, 1000, "strength replicates of every in-situ block: each is a rockfall run"),
    "ibsd_seeds": Bound(1, 1000, "synthetic IBSD draws, each a full set of record runs"),
    "validation_seeds": Bound(1, 1000, "IBSD seeds of the ensemble, each a full set of block runs"),
    "ibsd_blocks": Bound(1, 10_000, "in-situ blocks of one IBSD: each is one rockfall run, and a sweep holds at "
                                    "most 10,000 points"),
    "seeds_reference": Bound(1, 100, "replicates at the reference setting of the accuracy study"),
}


def check_count(name: str, value, what: str | None = None) -> int:
    """``value`` if it is an integer inside ``COUNTS[name]``; else ValueError naming ``what``
    (default ``name``), the range and its reason. Never converts a float or a huge int."""
    b = COUNTS[name]
    what = what or name
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and math.isfinite(value) and value == int(value):
            value = int(value)
        else:
            raise ValueError(f"{what} must be an integer, got {value!r}")
    if value < b.lo or value > b.hi:
        shown = value if abs(value) < 10 ** 30 else f"an integer of {len(str(abs(value)))} digits"
        raise ValueError(f"{what} must be >= {b.lo:,} and <= {b.hi:,} ({b.why}), got {shown}")
    return value


#: most bed spheres a rockfall may have (estimated by :func:`bed_sphere_count`): the paper's
#: bed (D/10 spheres, 20 D wide, 2 D deep) holds about 900,000; settling one takes 20,400 steps
#: (docs/scenes.md), 1e6 spheres about two days at the 1.2e5 body-steps/s measured here.
MAX_BED_SPHERES = 1_000_000
#: solid fraction of a settled bed, fitted to the default bed (8,787 spheres in 3 D x 3 D x 1 D at
#: D/10); smaller beds hold fewer (88 to 94 spheres against 125 projected for 2 D x 2 D x 0.5 D at
#: D/4: the walls), so the count is an upper estimate
BED_SOLID_FRACTION = 0.51


def check_finite(what: str, value) -> None:
    """ValueError naming ``what`` unless ``value`` is a finite number (a bool is none; an integer
    beyond 64 bits is refused before ``math.isfinite`` would overflow on it)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what} must be a number, got {value!r}")
    if isinstance(value, int) and abs(value) > 2 ** 63 - 1:
        raise ValueError(f"{what} must be a 64-bit number, got an integer of {len(str(abs(value)))} digits")
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {value!r}")


def check(name: str, value, bound: Bound | None = None, what: str | None = None) -> None:
    """ValueError naming ``what`` (default ``name``), the range, its reason and the value, when
    ``value`` is not a finite number inside ``BOUNDS[name]`` (or ``bound``)."""
    b = bound or BOUNDS[name]
    what = what or name
    check_finite(what, value)
    low = b.lo is not None and (value < b.lo or (b.lo_open and value == b.lo))
    high = b.hi is not None and value > b.hi
    if low or high:
        lo = "" if b.lo is None else ("> " if b.lo_open else ">= ") + f"{b.lo:g}"
        hi = "" if b.hi is None else f"<= {b.hi:g}"
        rng = " and ".join(x for x in (lo, hi) if x)
        raise ValueError(f"{what} must be {rng} ({b.why}), got {value!r}")


def bed_sphere_count(bed_size_ratio: float, bed_extent_factor: float, bed_depth_factor: float) -> float:
    """Estimated spheres of a bed: solid fraction x bed volume / sphere volume (an upper estimate)."""
    d = 1.0 / bed_size_ratio
    volume = bed_extent_factor ** 2 * bed_depth_factor
    return BED_SOLID_FRACTION * volume / (math.pi / 6.0 * d ** 3)


# --------------------------------------------------------------------------- cost
#: slowest body-step rate (body-steps per wall second) of the 14 completed rockfall runs without
#: breakage on this machine, 2 cores shared with other helpers' YADE (median 1.7e5; the default
#: rockfall 1.2e5, docs/scenes.md)
SLOWEST_BODY_STEPS_PER_S = 6.0e4
#: slowest step (s) of a small scene without breakage in those runs (94 bodies: 1.6 ms)
SLOWEST_STEP_S = 1.6e-3
#: wall time per step and per polyhedral fragment in contact (s): every touching pair of
#: polyhedra is a CGAL intersection per step; 131 fragments of a 0.5 m block (fragments down to
#: 0.1 D) took about 0.6 s a step (docs/sweeps.md), 130 of a 0.12 m block 0.5 s (docs/validation.md)
POLYHEDRON_STEP_S = 4.6e-3
#: YADE's start-up and the writing of the outputs (s): at most 19 s beside the stepping loop
STARTUP_S = 20.0
#: the time limit ``rockfrag run`` gives a run: this many times the projected upper wall time,
#: and at least :data:`MIN_TIME_LIMIT_S`
TIME_LIMIT_FACTOR = 3.0
MIN_TIME_LIMIT_S = 600.0


@dataclass(frozen=True)
class Cost:
    """Projected size and cost of one run (upper estimates)."""

    n_bodies: int
    d_min_m: float
    dt_s: float
    steps: int
    wall_upper_s: float

    def describe(self) -> str:
        return (f"{self.n_bodies:,} bodies, dt {self.dt_s:.2g} s, {self.steps:,} steps, at most "
                f"{_duration(self.wall_upper_s)} here")


def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else (f"{s / 60:.0f} min" if s < 7200 else f"{s / 3600:.1f} h")


def projected_cost(spec) -> Cost:
    """The projected bodies, time step, steps and upper wall time of a validated spec (module doc).

    >>> from workflows.scene.kinds.drop_weight import DropWeightSpec
    >>> projected_cost(DropWeightSpec("limestone", 0.02, 2.5)).describe()   # the ball sets the step
    '3 bodies, dt 1.1e-06 s, 9,056 steps, at most 34 s here'
    """
    from breakage_plugin import load_material

    mat = load_material(spec.lithology)
    c_rock = math.sqrt(mat.young_pa / mat.density_kg_per_m3)
    size = spec.rock_size_m()
    others, n = spec.cost_terms()   # the scene kind's bodies beside the rock (the bed, the ball)
    sizes = [(size, c_rock)] + list(others)
    max_time = spec.max_time_s if spec.max_time_s is not None else spec.default_max_time_s()
    if spec.breakage_enabled:
        d_frag = spec.min_fragment_size_m if spec.min_fragment_size_m is not None else 0.1 * size
        sizes.append((d_frag, c_rock))
    d_min = min(d for d, _ in sizes)
    pwave = min(0.5 * d / c for d, c in sizes)
    v = spec.impact_velocity_m_per_s()
    dt = min(spec.timestep_safety * pwave, spec.overlap_per_step_fraction * d_min / v if v > 0 else math.inf)
    if not (math.isfinite(dt) and dt > 0):   # the bounds of the spec keep it positive; never divide by it otherwise
        raise ValueError(f"the projected time step of this scene is {dt!r} s: check timestep_safety and "
                         "overlap_per_step_fraction")
    steps = int(math.ceil(max_time / dt))
    per_step = max(n / SLOWEST_BODY_STEPS_PER_S, SLOWEST_STEP_S)
    if spec.breakage_enabled:
        per_step += POLYHEDRON_STEP_S * (size / d_frag) ** 2
    return Cost(n, d_min, dt, steps, STARTUP_S + steps * per_step)


def default_time_limit_s(spec) -> float:
    """The wall-time limit of a run nobody gave one: :data:`TIME_LIMIT_FACTOR` x the projected upper
    wall time, at least :data:`MIN_TIME_LIMIT_S` (s)."""
    return max(MIN_TIME_LIMIT_S, TIME_LIMIT_FACTOR * projected_cost(spec).wall_upper_s)
