"""What every scene spec shares: its common fields, their validation, and params.json's common part.

A spec is a frozen dataclass holding every input of one run (SI units, in the names); each
scene kind (``workflows/scene/kinds/<kind>.py``) subclasses :class:`SceneSpec` with its own
fields. ``validate()`` raises ValueError naming the parameter and its value, before any engine
starts; ``to_params()`` gives the ``params.json`` that the generated ``scene.py`` reads inside
the engine; ``to_dict()`` / ``specs.scene_from_dict`` round-trip a spec.

Fidelity knobs (``FIDELITY_FIELDS`` of each class) are the discretisation choices an
accuracy study varies one at a time; every other field is physics or bookkeeping.

The option vocabularies below are read again on the engine side (yade_scripts/,
breakage_plugin/); tests/host/test_vocabularies.py ties each to its engine-side copy.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field, make_dataclass

from breakage_plugin import DEFAULT_T10_RULE, SIZE_LAWS, T10_RULES, as_size_law, known_materials, load_material
from breakage_plugin.events import EVENT_RULES as TRACKER_EVENT_RULES
from breakage_plugin.size_law import MATERIAL_FIELDS

from .. import __version__
from ..core.paths import REPO_ROOT
from ..core.physics import G_M_PER_S2
from . import bounds

#: fragment representations (yade_scripts/breakage/replace.py REPRESENTATIONS)
REPRESENTATIONS = ("polyhedron", "sphere", "clump", "polyhedron_above")
#: the smaller cells of "polyhedron_above" (yade_scripts/breakage/replace.py SMALL_REPRESENTATIONS)
SMALL_REPRESENTATIONS = ("sphere", "clump")
#: what fragments get of the parent's contact energy (yade_scripts/breakage/replace.py FRAGMENT_RELEASES)
FRAGMENT_RELEASES = ("parent", "contact_energy")
#: the default size law of the breakage criterion (docs/breakage-model.md says why)
DEFAULT_SIZE_LAW = "tavares"
#: stressing-event rules: the tracker's (breakage_plugin/events.py) and "impact_within", the impact's
#: events with a body broken within its open impact once the loading work so far breaks it
#: (yade_scripts/breakage/callback.py WITHIN_IMPACT_RULE)
EVENT_RULES = TRACKER_EVENT_RULES + ("impact_within",)
#: generators of a run's draws (yade_scripts/draws.py DRAW_MODES)
DRAW_MODES = ("independent", "paired")
#: where a body's breakage draws come from (yade_scripts/draws.py BREAKAGE_DRAWS; the first is the default)
BREAKAGE_DRAWS = ("stream", "lineage")
#: how a rockfall ends (yade_scripts/run_end.py CRITERIA)
END_CRITERIA = ("rest", "impact_over", "max_time", "first_impact")
#: how one body is judged at rest (yade_scripts/run_end.py REST_RULES; the first is the default)
REST_RULES = ("contact", "window")
#: how a piece that leaves a rockfall's bed travels on (yade_scripts/ground.py RUN_OUTS)
RUN_OUTS = ("lumped", "dem")
#: the speed of the time step's overlap bound (yade_scripts/timestep.py OVERLAP_SPEEDS)
OVERLAP_SPEEDS = ("impact", "current")

#: VTK frames: one every frame time scale / vtk_frames, and at most this fraction of the time simulated
#: so far apart (a long run-out then gets about 23 frames per decade of time)
VTK_GROWTH = 0.1

#: the engine a spec runs in unless it says otherwise (workflows/run/engines.py holds the registry)
DEFAULT_ENGINE = "yade"

#: fidelity knobs shared by every scene
COMMON_FIDELITY = ("timestep_safety", "overlap_per_step_fraction", "timestep_overlap_speed", "collider_verlet_dist",
                   "min_fragment_size_m",
                   "breakage_period_steps", "fragment_representation", "polyhedron_above_fraction",
                   "small_fragment_representation", "clump_max_spheres", "fragment_volume_tol")
#: units of params.json's keys that every scene has (each kind adds its own ``UNITS``)
COMMON_UNITS = {"rock_size_m": "m (equivalent-sphere diameter)", "impact_velocity_m_per_s": "m/s", "gravity_m_per_s2": "m/s^2", "max_time_s": "s (simulated)",
                "fidelity.min_fragment_size_m": "m", "material": "SI (see key names)", "seed": "integer"}


def check_number(name, value, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    """ValueError naming ``name`` unless ``value`` is a finite number (an integer with ``integer``)
    in the range [lo, hi] (``lo_open`` / ``hi_open``: that end excluded)."""
    bounds.check_finite(name, value)
    if integer and int(value) != value:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}, got {value!r}")


def check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")


#: a spec's overrides of the size laws' parameters, one field per parameter (breakage_plugin/size_law.py
#: declares them; ``size_law_<p>``, as the lithology's field): None takes the lithology's value
_SizeLawOverrides = make_dataclass(
    "_SizeLawOverrides", [(f, float | None, field(default=None, kw_only=True)) for f in MATERIAL_FIELDS.values()],
    frozen=True, namespace={"__module__": __name__})


@dataclass(frozen=True, kw_only=True)
class SceneSpec(_SizeLawOverrides):
    """Fields common to every scene (keyword-only); a scene kind's spec subclasses it."""

    #: the smallest simulated fragment when ``min_fragment_size_m`` is None, x the initial rock size
    DEFAULT_MIN_FRAGMENT_FRACTION = 0.1

    # -- fidelity knobs
    timestep_safety: float = 0.3            # fraction of the P-wave step (yade_scripts/timestep.py)
    overlap_per_step_fraction: float = 0.002  # v * dt <= this * smallest body size
    timestep_overlap_speed: str = "impact"  # v of that bound: "impact" speed, or the "current" fastest body
    collider_verlet_dist: float = -0.5      # InsertionSortCollider.verletDist (< 0: x the smallest radius); cost only
    min_fragment_size_m: float | None = None  # None: DEFAULT_MIN_FRAGMENT_FRACTION x the initial rock size
    breakage_period_steps: int = 1          # breakage callback period (steps): 1 resolves the ~20-step impact contacts (docs/breakage-callback.md)
    fragment_representation: str = "polyhedron"   # or "sphere", "clump", "polyhedron_above" (docs/breakage-callback.md)
    polyhedron_above_fraction: float = 0.3  # "polyhedron_above": cells of d_eq >= this x the rock size stay polyhedra
    small_fragment_representation: str = "sphere"   # "polyhedron_above": the smaller cells as "sphere" or "clump"
    clump_max_spheres: int = 5              # contact spheres of a clump fragment (plus six mass points)
    fragment_volume_tol: float = 1e-3       # relative tolerance of the cells' volumes on the sampled ones
    # -- physics / breakage switches
    breakage_enabled: bool = False
    size_law: str = DEFAULT_SIZE_LAW           # Emin(d) and the size factor of S (breakage_plugin/size_law.py)
    event_rule: str = "impact_within"          # break during the loading, once the work so far reaches the strength
    t10_rule: str = DEFAULT_T10_RULE           # "stressing": the fineness of the whole stressing; "pb", "beyond_strength"
    fragment_release: str = "parent"           # "contact_energy": the fragments get their share of the parent's contact energy (a sensitivity, docs/scenes.md)
    breakage_record_only: bool = False         # track and record events, never break (offline evaluation)
    initial_strength: float | None = None      # strength u in [0, 1) of the initial rock body (None: drawn, the default)
    draws: str = "independent"                 # generators from the run's case and seed, or "paired" (seed only)
    breakage_draws: str = "stream"             # "lineage": each piece's strength and breakage draws keyed by its rank in its parent (draws.py)
    gravity_m_per_s2: float = G_M_PER_S2
    shape_n_vertices: int = 40              # points of the perturbed sphere (yade_scripts/shapes.py)
    shape_roughness: float = 0.3
    # -- run control and outputs
    max_time_s: float | None = None         # None: scene default
    record_period_steps: int | None = None  # energy.csv row / monitor check every N steps (None: scene default)
    vtk_frames: int = 20                    # VTK snapshots over max_time_s (plus first and last)
    guard_speed_factor: float = 10.0        # stop if a rock body is faster than this x impact speed (blow-up guard)
    engine: str = DEFAULT_ENGINE            # the engine that runs it (workflows/run/engines.py; checked there)

    #: the scene kind's name (``workflows/scene/kinds/<kind>.py`` sets it)
    kind = ""
    FIDELITY_FIELDS = COMMON_FIDELITY
    #: params.json units of the kind's own keys
    UNITS = {}
    #: energy.csv row / monitor check every N steps when ``record_period_steps`` is None
    DEFAULT_RECORD_PERIOD_STEPS = 10

    # ---------------------------------------------------------------- validation
    def validate(self):
        """Raise ValueError naming the first bad parameter; returns self."""
        if not isinstance(self.lithology, str) or self.lithology not in known_materials("rock"):
            raise ValueError(f"lithology must be one of {', '.join(known_materials('rock'))}, got {self.lithology!r}")
        bounds.check_count("seed", self.seed)
        bounds.check("timestep_safety", self.timestep_safety)
        bounds.check("overlap_per_step_fraction", self.overlap_per_step_fraction)
        check_choice("timestep_overlap_speed", self.timestep_overlap_speed, OVERLAP_SPEEDS)
        check_number("collider_verlet_dist", self.collider_verlet_dist, lo=-1.0, hi=1.0)
        if self.collider_verlet_dist == 0:
            raise ValueError("collider_verlet_dist must not be 0 (YADE would run the collider every step)")
        if self.min_fragment_size_m is not None:
            check_number("min_fragment_size_m", self.min_fragment_size_m, lo=0, lo_open=True)
            b = bounds.BOUNDS["min_fragment_fraction"]
            bounds.check("min_fragment_size_m", self.min_fragment_size_m / self.rock_size_m(),
                         what=f"min_fragment_size_m / rock size ({self.min_fragment_size_m!r} / {self.rock_size_m()!r})",
                         bound=b)
        bounds.check_count("breakage_period_steps", self.breakage_period_steps)
        check_choice("fragment_representation", self.fragment_representation, REPRESENTATIONS)
        check_number("polyhedron_above_fraction", self.polyhedron_above_fraction, lo=0, hi=1.0)
        check_choice("small_fragment_representation", self.small_fragment_representation, SMALL_REPRESENTATIONS)
        bounds.check_count("clump_max_spheres", self.clump_max_spheres)
        check_number("fragment_volume_tol", self.fragment_volume_tol, lo=0, hi=0.5, lo_open=True)
        if not isinstance(self.breakage_enabled, bool):
            raise ValueError(f"breakage_enabled must be true or false, got {self.breakage_enabled!r}")
        check_choice("size_law", self.size_law, SIZE_LAWS)
        for name in MATERIAL_FIELDS.values():   # a size-law parameter given; its physical bound, if it has one
            if getattr(self, name) is not None:
                check_number(name, getattr(self, name), lo=0)
                if name in bounds.BOUNDS:
                    bounds.check(name, getattr(self, name))
        self.resolved_size_law()
        check_choice("event_rule", self.event_rule, EVENT_RULES)
        check_choice("t10_rule", self.t10_rule, T10_RULES)
        check_choice("fragment_release", self.fragment_release, FRAGMENT_RELEASES)
        if not isinstance(self.breakage_record_only, bool):
            raise ValueError(f"breakage_record_only must be true or false, got {self.breakage_record_only!r}")
        if self.initial_strength is not None:
            check_number("initial_strength", self.initial_strength, lo=0, hi=1.0, hi_open=True)
        check_choice("draws", self.draws, DRAW_MODES)
        check_choice("breakage_draws", self.breakage_draws, BREAKAGE_DRAWS)
        bounds.check("gravity_m_per_s2", self.gravity_m_per_s2)
        bounds.check_count("shape_n_vertices", self.shape_n_vertices)
        check_number("shape_roughness", self.shape_roughness, lo=0, hi=0.9)
        if self.max_time_s is not None:
            bounds.check("max_time_s", self.max_time_s)
        if self.record_period_steps is not None:
            bounds.check_count("record_period_steps", self.record_period_steps)
        bounds.check_count("vtk_frames", self.vtk_frames)
        check_number("guard_speed_factor", self.guard_speed_factor, lo=1, lo_open=True)
        if not isinstance(self.engine, str) or not self.engine:
            raise ValueError(f"engine must be an engine's name, got {self.engine!r}")
        if self.fragment_release != "parent" and self.engine != DEFAULT_ENGINE:
            raise ValueError(f"fragment_release = {self.fragment_release!r} is built for the {DEFAULT_ENGINE} engine only, "
                             f"got engine {self.engine!r}")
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
        given = {"name": self.size_law, **{p: getattr(self, f) for p, f in MATERIAL_FIELDS.items()}}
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
        min_frag = (self.min_fragment_size_m if self.min_fragment_size_m is not None
                    else self.DEFAULT_MIN_FRAGMENT_FRACTION * self.rock_size_m())
        return {
            "scene": self.kind,
            "engine": self.engine,
            "spec": self.to_dict(),
            "rockfrag_version": __version__,
            "lithology": self.lithology,
            "seed": int(self.seed),
            "material": mat.to_dict(),
            "rock_size_m": float(self.rock_size_m()),   # the one rock body's d_eq (its mass balance, any kind)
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
                         "volume_tol": float(self.fragment_volume_tol),
                         # only when set: the params of the runs made before the option stay as they were
                         **({"fragment_release": self.fragment_release} if self.fragment_release != "parent" else {})},
            "draws": {"mode": self.draws, "key": self.draw_key(),
                      # only when set: the params of the runs made before the option stay as they were
                      **({"breakage": self.breakage_draws} if self.breakage_draws != BREAKAGE_DRAWS[0] else {})},
            "guards": {"speed_factor": float(self.guard_speed_factor)},
            "paths": {"repo": str(repo_root) if repo_root else str(REPO_ROOT)},
        }

    def default_max_time_s(self) -> float:
        """The simulated time of a run nobody gave ``max_time_s`` (s)."""
        raise NotImplementedError

    def frame_time_scale_s(self) -> float:
        """The time over which ``vtk_frames`` frames are spread (s): the kind's own time scale; the run's
        simulated time unless the kind says otherwise (a run that ends by physics: its impact's)."""
        return float(self.max_time_s) if self.max_time_s is not None else float(self.default_max_time_s())

    def own_params(self) -> dict:
        """params.json's keys of the kind's own fields (merged into the common ones); it may also
        add its fidelity knobs under ``"fidelity"`` by returning that key with the extra entries."""
        raise NotImplementedError

    def cost_terms(self) -> tuple[list, int]:
        """([(size m, P-wave speed m/s) of every non-rock body that sets the time step], bodies
        in the scene): the kind's part of ``bounds.projected_cost``."""
        raise NotImplementedError

    def to_params(self, repo_root: str | None = None) -> dict:
        """params.json content (see docs/scenes.md for every key)."""
        self.validate()
        p = self._common_params(repo_root)
        own = self.own_params()
        p["fidelity"].update(own.pop("fidelity", {}))
        p.update(own)
        p["max_time_s"] = float(self.max_time_s) if self.max_time_s is not None else float(self.default_max_time_s())
        rec = self.record_period_steps or self.DEFAULT_RECORD_PERIOD_STEPS
        p["output"] = {"record_period_steps": int(rec),
                       "vtk_period_s": self.frame_time_scale_s() / self.vtk_frames if self.vtk_frames else None,
                       "vtk_growth": VTK_GROWTH}
        p["units"] = {**COMMON_UNITS, **self.UNITS}
        return p
