"""Scene specifications: the drop-weight test and the rockfall on a granular bed.

A spec is a frozen dataclass holding every input of one run (SI units, in the names).
``validate()`` raises ValueError naming the parameter and its value, before YADE starts;
``to_params()`` gives the ``params.json`` that the generated ``scene.py`` reads inside
YADE; ``to_dict()`` / :func:`scene_from_dict` round-trip a spec (the TOML scene-file
form of ``rockfrag run --scene FILE``, :func:`load_scene_file`).

Fidelity knobs (``FIDELITY_FIELDS`` of each class) are the discretisation choices an
accuracy study varies one at a time; every other field is physics or bookkeeping.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from breakage_plugin import DEFAULT_T10_RULE, FIELD_T10_RULE, SIZE_LAWS, T10_RULES, as_size_law, known_materials, load_material

from .. import __version__
from ..core.paths import REPO_ROOT
from ..core.inpaths import read_input_text
from ..core.physics import G_M_PER_S2
from ..core.toml_locate import locate
from . import bounds
SCENE_KINDS = ("drop-weight", "rockfall")
REPRESENTATIONS = ("polyhedron", "sphere", "clump", "polyhedron_above")   # yade_scripts/breakage/replace.py
SMALL_REPRESENTATIONS = ("sphere", "clump")
EMIN_SCALINGS = ("vogel_peukert", "paper")
#: the default size law of the breakage criterion (docs/breakage-model.md says why)
DEFAULT_SIZE_LAW = "tavares"
#: breakage_plugin/events.py; "impact_within": the impact's events, a body broken within its
#: open impact once the loading work so far breaks it (yade_scripts/breakage/callback.py)
EVENT_RULES = ("impact", "first_drop", "impact_within")
DRAW_MODES = ("independent", "paired")              # yade_scripts/draws.py
END_CRITERIA = ("max_time", "impact_over")   # yade_scripts/run_end.py
OVERLAP_SPEEDS = ("impact", "current")        # yade_scripts/timestep.py

#: fidelity knobs shared by both scenes
COMMON_FIDELITY = ("timestep_safety", "overlap_per_step_fraction", "timestep_overlap_speed", "collider_verlet_dist",
                   "min_fragment_size_m",
                   "breakage_period_steps", "fragment_representation", "polyhedron_above_fraction",
                   "small_fragment_representation", "clump_max_spheres", "fragment_volume_tol")


def _check_number(name, value, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if isinstance(value, int) and abs(value) > 2 ** 63 - 1:   # math.isfinite would overflow on it
        raise ValueError(f"{name} must be a 64-bit number, got an integer of {len(str(abs(value)))} digits")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if integer and int(value) != value:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}, got {value!r}")


def _check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class _SceneSpec:
    """Fields common to both scenes (keyword-only)."""

    # -- fidelity knobs
    timestep_safety: float = 0.3            # fraction of the P-wave step (yade_scripts/timestep.py)
    overlap_per_step_fraction: float = 0.002  # v * dt <= this * smallest body size
    timestep_overlap_speed: str = "impact"  # v of that bound: "impact" speed, or the "current" fastest body
    collider_verlet_dist: float = -0.5      # InsertionSortCollider.verletDist (< 0: x the smallest radius); cost only
    min_fragment_size_m: float | None = None  # None: 0.1 x the initial rock size
    breakage_period_steps: int = 1          # breakage callback period (steps): 1 resolves the ~20-step impact contacts (docs/breakage-callback.md)
    fragment_representation: str = "polyhedron"   # or "sphere", "clump", "polyhedron_above" (docs/breakage-callback.md)
    polyhedron_above_fraction: float = 0.3  # "polyhedron_above": cells of d_eq >= this x the rock size stay polyhedra
    small_fragment_representation: str = "sphere"   # "polyhedron_above": the smaller cells as "sphere" or "clump"
    clump_max_spheres: int = 5              # contact spheres of a clump fragment (plus six mass points)
    fragment_volume_tol: float = 1e-3       # relative tolerance of the cells' volumes on the sampled ones
    # -- physics / breakage switches
    breakage_enabled: bool = False
    size_law: str = DEFAULT_SIZE_LAW           # Emin(d) and the size factor of S (breakage_plugin/size_law.py)
    size_law_gamma: float | None = None        # "power" exponent (None: the lithology's, data/materials.toml)
    size_law_d0_m: float | None = None         # "tavares" saturation size, m (None: the lithology's)
    size_law_phi: float | None = None          # "tavares" exponent below d0 (None: the lithology's)
    event_rule: str = "impact"                 # stressing event: one per impact, "first_drop" or "impact_within"
    t10_rule: str = DEFAULT_T10_RULE           # t10 of a breaking body: "pb" (A Pb) or "beyond_strength" (rockfall's)
    breakage_record_only: bool = False         # track and record events, never break (offline evaluation)
    initial_strength: float | None = None      # strength u in [0, 1) of the initial rock body (None: drawn, the default)
    draws: str = "independent"                 # generators from the run's case and seed, or "paired" (seed only)
    gravity_m_per_s2: float = G_M_PER_S2
    shape_n_vertices: int = 40              # points of the perturbed sphere (yade_scripts/shapes.py)
    shape_roughness: float = 0.3
    # -- run control and outputs
    max_time_s: float | None = None         # None: scene default
    record_period_steps: int | None = None  # energy.csv row / monitor check every N steps (None: scene default)
    vtk_frames: int = 20                    # VTK snapshots over max_time_s (plus first and last)
    guard_speed_factor: float = 10.0        # stop if a rock body is faster than this x impact speed (blow-up guard)

    kind = ""
    FIDELITY_FIELDS = COMMON_FIDELITY

    # ---------------------------------------------------------------- validation
    def validate(self):
        """Raise ValueError naming the first bad parameter; returns self."""
        if not isinstance(self.lithology, str) or self.lithology not in known_materials("rock"):
            raise ValueError(f"lithology must be one of {', '.join(known_materials('rock'))}, got {self.lithology!r}")
        bounds.check_count("seed", self.seed)
        bounds.check("timestep_safety", self.timestep_safety)
        bounds.check("overlap_per_step_fraction", self.overlap_per_step_fraction)
        _check_choice("timestep_overlap_speed", self.timestep_overlap_speed, OVERLAP_SPEEDS)
        _check_number("collider_verlet_dist", self.collider_verlet_dist, lo=-1.0, hi=1.0)
        if self.collider_verlet_dist == 0:
            raise ValueError("collider_verlet_dist must not be 0 (YADE would run the collider every step)")
        if self.min_fragment_size_m is not None:
            _check_number("min_fragment_size_m", self.min_fragment_size_m, lo=0, lo_open=True)
            b = bounds.BOUNDS["min_fragment_fraction"]
            bounds.check("min_fragment_size_m", self.min_fragment_size_m / self.rock_size_m(),
                         what=f"min_fragment_size_m / rock size ({self.min_fragment_size_m!r} / {self.rock_size_m()!r})",
                         bound=b)
        bounds.check_count("breakage_period_steps", self.breakage_period_steps)
        _check_choice("fragment_representation", self.fragment_representation, REPRESENTATIONS)
        _check_number("polyhedron_above_fraction", self.polyhedron_above_fraction, lo=0, hi=1.0)
        _check_choice("small_fragment_representation", self.small_fragment_representation, SMALL_REPRESENTATIONS)
        bounds.check_count("clump_max_spheres", self.clump_max_spheres)
        _check_number("fragment_volume_tol", self.fragment_volume_tol, lo=0, hi=0.5, lo_open=True)
        if not isinstance(self.breakage_enabled, bool):
            raise ValueError(f"breakage_enabled must be true or false, got {self.breakage_enabled!r}")
        _check_choice("size_law", self.size_law, SIZE_LAWS)
        for name in ("size_law_gamma", "size_law_d0_m", "size_law_phi"):
            if getattr(self, name) is not None:
                _check_number(name, getattr(self, name), lo=0)
        if self.size_law_d0_m is not None:
            bounds.check("size_law_d0_m", self.size_law_d0_m)
        self.resolved_size_law()
        _check_choice("event_rule", self.event_rule, EVENT_RULES)
        _check_choice("t10_rule", self.t10_rule, T10_RULES)
        if not isinstance(self.breakage_record_only, bool):
            raise ValueError(f"breakage_record_only must be true or false, got {self.breakage_record_only!r}")
        if self.initial_strength is not None:
            _check_number("initial_strength", self.initial_strength, lo=0, hi=1.0, hi_open=True)
        _check_choice("draws", self.draws, DRAW_MODES)
        bounds.check("gravity_m_per_s2", self.gravity_m_per_s2)
        bounds.check_count("shape_n_vertices", self.shape_n_vertices)
        _check_number("shape_roughness", self.shape_roughness, lo=0, hi=0.9)
        if self.max_time_s is not None:
            bounds.check("max_time_s", self.max_time_s)
        if self.record_period_steps is not None:
            bounds.check_count("record_period_steps", self.record_period_steps)
        bounds.check_count("vtk_frames", self.vtk_frames)
        _check_number("guard_speed_factor", self.guard_speed_factor, lo=1, lo_open=True)
        return self

    # ---------------------------------------------------------------- (de)serialisation
    def to_dict(self) -> dict:
        """Flat dict of the spec (with ``scene``), inverse of :func:`scene_from_dict`."""
        d = {"scene": self.kind}
        d.update({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        return d

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    def resolved_size_law(self) -> dict:
        """The size law with its parameters (spec overrides, else the lithology's), as params.json holds it."""
        given = {"name": self.size_law, "gamma": self.size_law_gamma, "d0_m": self.size_law_d0_m,
                 "phi": self.size_law_phi}
        try:
            return as_size_law(given, load_material(self.lithology)).to_dict()
        except ValueError as exc:
            raise ValueError(f"size_law={self.size_law!r}: {exc}") from None

    #: the fields that make a run's case: with draws = "independent" they enter its generators' seed
    DRAW_KEY_FIELDS = ("lithology",)

    def draw_key(self) -> list:
        """Two 32-bit words hashed from the scene kind and :attr:`DRAW_KEY_FIELDS` (yade_scripts/draws.py)."""
        case = {"scene": self.kind, **{k: getattr(self, k) for k in self.DRAW_KEY_FIELDS}}
        h = hashlib.sha256(json.dumps(case, sort_keys=True).encode()).digest()
        return [int.from_bytes(h[0:4], "little"), int.from_bytes(h[4:8], "little")]

    def rock_size_m(self) -> float:
        raise NotImplementedError

    def impact_velocity_m_per_s(self) -> float:
        raise NotImplementedError

    def _common_params(self, repo_root: str | None) -> dict:
        mat = load_material(self.lithology)
        min_frag = self.min_fragment_size_m if self.min_fragment_size_m is not None else 0.1 * self.rock_size_m()
        return {
            "scene": self.kind,
            "spec": self.to_dict(),
            "rockfrag_version": __version__,
            "lithology": self.lithology,
            "seed": int(self.seed),
            "material": mat.to_dict(),
            "impact_velocity_m_per_s": self.impact_velocity_m_per_s(),
            "gravity_m_per_s2": float(self.gravity_m_per_s2),
            "shape": {"n_vertices": int(self.shape_n_vertices), "roughness": float(self.shape_roughness)},
            "fidelity": {"timestep_safety": float(self.timestep_safety),
                         "overlap_per_step_fraction": float(self.overlap_per_step_fraction),
                         "overlap_speed": self.timestep_overlap_speed,
                         "collider_verlet_dist": float(self.collider_verlet_dist),
                         "min_fragment_size_m": float(min_frag),
                         "callback_period_steps": int(self.breakage_period_steps),
                         "fragment_representation": self.fragment_representation},
            "breakage": {"enabled": bool(self.breakage_enabled), "period_steps": int(self.breakage_period_steps),
                         "min_fragment_size_m": float(min_frag), "size_law": self.resolved_size_law(),
                         "event_rule": self.event_rule, "t10_rule": self.t10_rule,
                         "record_only": bool(self.breakage_record_only),
                         "initial_strength": None if self.initial_strength is None else float(self.initial_strength),
                         "representation": self.fragment_representation,
                         "sphere_below_m": float(self.polyhedron_above_fraction) * self.rock_size_m(),
                         "small_representation": self.small_fragment_representation,
                         "clump_max_spheres": int(self.clump_max_spheres),
                         "volume_tol": float(self.fragment_volume_tol)},
            "draws": {"mode": self.draws, "key": self.draw_key()},
            "guards": {"speed_factor": float(self.guard_speed_factor)},
            "paths": {"repo": str(repo_root) if repo_root else str(REPO_ROOT)},
        }


@dataclass(frozen=True)
class DropWeightSpec(_SceneSpec):
    """The paper's drop-weight calibration: a steel ball onto one rock particle on a steel anvil.

    ``particle_size_m`` is the particle's equivalent-sphere diameter; the ball starts just
    above it at ``velocity_m_per_s`` (the paper: 1 to 2.5 m/s; supported 0.1 to 10 m/s so
    that energies well below and far above Emin can be reached). ``impactor="none"``
    drops the particle itself on the anvil at that velocity (restitution checks);
    ``particle_shape="cube"`` gives the symmetric body for contact-law tests.
    """

    lithology: str
    particle_size_m: float
    velocity_m_per_s: float
    seed: int = 0
    ball_diameter_m: float = 0.088
    impactor: str = "ball"                 # "ball" or "none"
    particle_shape: str = "irregular"      # "irregular" or "cube"
    placement_gap_fraction: float = 0.01   # initial gaps, fraction of particle size
    post_separation_steps: int = 50

    kind = "drop-weight"
    DRAW_KEY_FIELDS = ("lithology", "particle_size_m", "velocity_m_per_s", "ball_diameter_m", "impactor",
                       "particle_shape")

    def validate(self):
        bounds.check("particle_size_m", self.particle_size_m)   # first: the common checks divide by it
        super().validate()
        bounds.check("velocity_m_per_s", self.velocity_m_per_s)
        bounds.check("ball_diameter_m", self.ball_diameter_m)
        _check_choice("impactor", self.impactor, ("ball", "none"))
        _check_choice("particle_shape", self.particle_shape, ("irregular", "cube"))
        _check_number("placement_gap_fraction", self.placement_gap_fraction, lo=0, hi=1.0, lo_open=True)
        bounds.check_count("post_separation_steps", self.post_separation_steps)
        return self

    def rock_size_m(self) -> float:
        return float(self.particle_size_m)

    def impact_velocity_m_per_s(self) -> float:
        return float(self.velocity_m_per_s)

    def to_params(self, repo_root: str | None = None) -> dict:
        """params.json content (see docs/scenes.md for every key)."""
        self.validate()
        p = self._common_params(repo_root)
        p.update({
            "impactor_material": load_material("steel").to_dict(),
            "particle_size_m": float(self.particle_size_m),
            "ball_diameter_m": float(self.ball_diameter_m),
            "impactor": self.impactor,
            "particle_shape": self.particle_shape,
            "placement_gap_fraction": float(self.placement_gap_fraction),
            "post_separation_steps": int(self.post_separation_steps),
            "max_time_s": float(self.max_time_s) if self.max_time_s is not None else 0.01,
        })
        rec = self.record_period_steps or 10
        p["output"] = {"record_period_steps": int(rec),
                       "vtk_period_s": p["max_time_s"] / self.vtk_frames if self.vtk_frames else None}
        p["units"] = _UNITS
        return p


@dataclass(frozen=True)
class RockfallSpec(_SceneSpec):
    """A block of size D (equivalent diameter, m) arriving from height h on a granular bed.

    The fall is not simulated: the block starts just above the bed with v = sqrt(2 g h).
    The bed (spheres of the lithology, diameter D / ``bed_size_ratio``) is a square of side
    ``bed_extent_factor`` D and depth ``bed_depth_factor`` D; see docs/scenes.md for
    the defaults and why they are smaller than the paper's 20 D.
    """

    lithology: str
    block_size_m: float
    height_m: float
    seed: int = 0
    # -- bed fidelity knobs
    bed_size_ratio: float = 10.0           # D / bed particle diameter
    bed_extent_factor: float = 3.0         # bed side / D
    bed_depth_factor: float = 1.0          # bed depth / D
    bed_far_field: str = "omitted"         # "omitted" (rigid walls at the extent) or "fixed"
    bed_free_zone_factor: float = 2.0      # side / D of the mobile zone when far field "fixed"
    # -- bed physics / bookkeeping
    bed_polydispersity: float = 0.1        # radii uniform in r (1 +- this)
    bed_seed: int = 0                      # the bed is shared by all block seeds
    placement_gap_fraction: float = 0.01   # gap above the bed, fraction of a bed particle
    stop_ke_fraction: float = 0.01         # end when rock kinetic energy < this x its initial value
    # -- run end (yade_scripts/run_end.py): "max_time" runs to rest or max_time_s; "impact_over"
    # also stops once every rock body is at rest or can no longer break (or, breakage off, flies free)
    end_criterion: str = "impact_over"
    end_rest_speed_fraction: float = 0.02  # at rest: in contact and slower than this x the impact speed
    end_checks: int = 2                    # consecutive monitor checks (record periods) that must agree
    end_energy_factor: float = 3.0         # margin on the run's largest event-energy / (v^2/2) ratio
    end_peak_fraction: float = 0.5         # a body's loading has peaked once its last event is <= this x its largest
    # -- the rockfall's own defaults of shared fidelity knobs, measured against the polyhedral
    # defaults they replace (docs/sweeps.md, bench/bench_paper_grid.py); the drop-weight keeps those
    timestep_overlap_speed: str = field(default="current", kw_only=True)
    collider_verlet_dist: float = field(default=-0.1, kw_only=True)
    fragment_representation: str = field(default="clump", kw_only=True)
    # the field's t10 rule: the one under which the field calibration meets Table 1 (docs/calibration.md,
    # "The t10 rule"); the drop-weight keeps the paper's t10 = A Pb, the form of Table 3's A and b
    t10_rule: str = field(default=FIELD_T10_RULE, kw_only=True)

    kind = "rockfall"
    DRAW_KEY_FIELDS = ("lithology", "block_size_m", "height_m")
    FIDELITY_FIELDS = COMMON_FIDELITY + ("bed_size_ratio", "bed_extent_factor", "bed_depth_factor",
                                         "bed_far_field", "bed_free_zone_factor", "end_criterion")

    def validate(self):
        bounds.check("block_size_m", self.block_size_m)   # first: the common checks divide by it
        super().validate()
        bounds.check("height_m", self.height_m)
        bounds.check("bed_size_ratio", self.bed_size_ratio)
        bounds.check("bed_extent_factor", self.bed_extent_factor)
        bounds.check("bed_depth_factor", self.bed_depth_factor)
        n_bed = bounds.bed_sphere_count(self.bed_size_ratio, self.bed_extent_factor, self.bed_depth_factor)
        if n_bed > bounds.MAX_BED_SPHERES:
            raise ValueError(f"bed_size_ratio, bed_extent_factor and bed_depth_factor ({self.bed_size_ratio:g}, "
                             f"{self.bed_extent_factor:g}, {self.bed_depth_factor:g}) give about {n_bed:,.0f} bed "
                             f"spheres, more than {bounds.MAX_BED_SPHERES:,} (the paper's 20 D bed holds about "
                             "900,000; settling 1e6 takes about two days here)")
        _check_choice("bed_far_field", self.bed_far_field, ("omitted", "fixed"))
        _check_number("bed_free_zone_factor", self.bed_free_zone_factor, lo=1.0, hi=self.bed_extent_factor)
        _check_number("bed_polydispersity", self.bed_polydispersity, lo=0, hi=0.5)
        bounds.check_count("bed_seed", self.bed_seed)
        _check_number("placement_gap_fraction", self.placement_gap_fraction, lo=0, hi=1.0, lo_open=True)
        _check_number("stop_ke_fraction", self.stop_ke_fraction, lo=0, hi=1.0, lo_open=True)
        _check_choice("end_criterion", self.end_criterion, END_CRITERIA)
        _check_number("end_rest_speed_fraction", self.end_rest_speed_fraction, lo=0, hi=1.0, lo_open=True)
        bounds.check_count("end_checks", self.end_checks)
        _check_number("end_energy_factor", self.end_energy_factor, lo=1.0, hi=1e6)
        _check_number("end_peak_fraction", self.end_peak_fraction, lo=0, hi=1.0, lo_open=True)
        return self

    def rock_size_m(self) -> float:
        return float(self.block_size_m)

    def impact_velocity_m_per_s(self) -> float:
        return math.sqrt(2.0 * self.gravity_m_per_s2 * self.height_m)

    def bed_params(self) -> dict:
        """The bed's own parameters (what its cache key hashes, with the material)."""
        D = float(self.block_size_m)
        return {"d_m": D / self.bed_size_ratio, "extent_m": D * self.bed_extent_factor,
                "depth_m": D * self.bed_depth_factor, "polydispersity": float(self.bed_polydispersity),
                "seed": int(self.bed_seed), "gravity_m_per_s2": float(self.gravity_m_per_s2)}

    def default_max_time_s(self) -> float:
        """Time to travel 2 D at the impact speed, at least 0.02 s: the block has come to rest
        (or left) well before in every case seen (docs/scenes.md)."""
        v = self.impact_velocity_m_per_s()
        return max(0.02, 2.0 * self.block_size_m / v) if v > 0 else 0.02

    def to_params(self, repo_root: str | None = None) -> dict:
        self.validate()
        p = self._common_params(repo_root)
        bed = self.bed_params()
        bed.update({"far_field": self.bed_far_field, "free_zone_m": self.block_size_m * self.bed_free_zone_factor,
                    "file": "bed.npz"})
        p.update({
            "block_size_m": float(self.block_size_m),
            "height_m": float(self.height_m),
            "bed": bed,
            "placement_gap_fraction": float(self.placement_gap_fraction),
            "stop_ke_fraction": float(self.stop_ke_fraction),
            "max_time_s": float(self.max_time_s) if self.max_time_s is not None else self.default_max_time_s(),
            "end": {"criterion": self.end_criterion, "rest_speed_fraction": float(self.end_rest_speed_fraction),
                    "rest_speed_m_per_s": float(self.end_rest_speed_fraction) * max(self.impact_velocity_m_per_s(), 1e-3),
                    "checks": int(self.end_checks), "energy_factor": float(self.end_energy_factor),
                    "peak_fraction": float(self.end_peak_fraction)},
        })
        p["fidelity"].update({"bed_size_ratio": float(self.bed_size_ratio),
                              "bed_extent_factor": float(self.bed_extent_factor),
                              "bed_depth_factor": float(self.bed_depth_factor),
                              "bed_far_field": self.bed_far_field,
                              "bed_free_zone_factor": float(self.bed_free_zone_factor),
                              "end_criterion": self.end_criterion})
        rec = self.record_period_steps or 50
        p["output"] = {"record_period_steps": int(rec),
                       "vtk_period_s": p["max_time_s"] / self.vtk_frames if self.vtk_frames else None}
        p["units"] = _UNITS
        return p


_UNITS = {"particle_size_m": "m (equivalent-sphere diameter)", "block_size_m": "m (equivalent-sphere diameter)",
          "height_m": "m", "impact_velocity_m_per_s": "m/s", "ball_diameter_m": "m", "gravity_m_per_s2": "m/s^2",
          "max_time_s": "s (simulated)", "bed.d_m": "m", "bed.extent_m": "m", "bed.depth_m": "m",
          "fidelity.min_fragment_size_m": "m", "material": "SI (see key names)", "seed": "integer"}

SPEC_CLASSES = {"drop-weight": DropWeightSpec, "rockfall": RockfallSpec}


class SceneKeyError(ValueError):
    """A bad scene parameter, with the key path (table, key) it was given at (for the file's line)."""

    def __init__(self, message: str, keypath: tuple = ()):
        super().__init__(message)
        self.keypath = tuple(keypath)


def _flatten(d: dict) -> tuple[dict, dict]:
    """(flat dict, key -> key path) of a scene table whose sub-tables group keys; a key given twice
    (top level and a sub-table, or two sub-tables) is refused, never overridden."""
    flat, where = {}, {}
    for k, v in d.items():
        inner, prefix = (v.items(), (k,)) if isinstance(v, dict) else (((k, v),), ())
        for kk, vv in inner:
            path = prefix + (kk,)
            if isinstance(vv, dict):
                raise SceneKeyError(f"[{'.'.join(path)}]: scene tables group keys one level deep, not more", path)
            if kk in flat:
                def said(p):
                    return "at the top level" if len(p) == 1 else f"in [{p[0]}]"
                raise SceneKeyError(f"{kk} is given twice ({said(where[kk])} and {said(path)}): give it once", path)
            flat[kk], where[kk] = vv, path
    return flat, where


def scene_from_dict(d: dict):
    """A validated spec from a flat dict with ``scene`` = "drop-weight" or "rockfall".

    Sub-tables (e.g. ``[fidelity]`` in a TOML file) group keys: they are merged into the flat
    keys, and a key given twice is refused (:class:`SceneKeyError`, with the key path). Unknown
    keys are refused, naming them.
    """
    if not isinstance(d, dict):
        raise ValueError(f"scene must be a table/dict, got {type(d).__name__}")
    flat, where = _flatten(d)
    kind = flat.pop("scene", None)
    if kind not in SPEC_CLASSES:
        raise SceneKeyError(f"scene must be one of {', '.join(SPEC_CLASSES)}, got {kind!r}", where.get("scene", ()))
    cls = SPEC_CLASSES[kind]
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(flat) - names)
    if unknown:
        raise SceneKeyError(f"unknown {kind} scene parameter(s): {', '.join(unknown)}", where[unknown[0]])
    required = [f.name for f in dataclasses.fields(cls)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [n for n in required if n not in flat]
    if missing:
        raise ValueError(f"{kind} scene lacks required parameter(s): {', '.join(missing)}")
    try:
        return cls(**flat).validate()
    except ValueError as exc:   # the parameter the message starts with: where it was given
        first = str(exc).split(" ", 1)[0]
        raise SceneKeyError(str(exc), where.get(first, ())) from None


def load_scene_file(path) -> object:
    """A validated spec from a TOML scene file (keys as in :func:`scene_from_dict`); errors name
    the file and the line of the key at fault."""
    path = Path(path)
    text = read_input_text(path, "scene file", "TOML")
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"scene file {str(path)!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ValueError(f"scene file {str(path)!r}: arrays or tables nested too deeply to be read") from None
    try:
        return scene_from_dict(d)
    except SceneKeyError as exc:
        line = locate(text, exc.keypath) if exc.keypath else None
        raise ValueError(f"scene file {str(path)}{f':{line}' if line else ''}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"scene file {str(path)}: {exc}") from None
