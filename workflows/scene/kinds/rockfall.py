"""Scene kind "rockfall": a block of size D arriving from height h on a settled granular bed.

Declared once here (``scene.kind``): the spec, the sweep axes (block size, height; the paper's
Table 4 grid), the options of ``rockfrag run rockfall``, the scene's bodies
(``yade_scripts/bed.py``, ``yade_scripts/rockfall.py``, the ground around the bed
``yade_scripts/ground.py``), its run end (``yade_scripts/run_end.py``: by physics, with a time
guard), the bed's sleep and the flights (``yade_scripts/flight.py``), its settled bed and the
framing and title of its pictures.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from breakage_plugin import load_material

from .. import bounds
from ..kind import Option, SceneKind, ScriptParts, format_length, register
from ..fidelity import DEFAULT_FIDELITY as _F
from ..fidelity import base_grain_factor
from ..spec_base import COMMON_FIDELITY, END_CRITERIA, REST_RULES, RUN_OUTS, SceneSpec, check_choice, check_number

NAME = "rockfall"

#: functors of the initial bodies: bed spheres (ViscElMat) in walls, and the block (a polyhedron) on them
_BED_AND_BLOCK = frozenset({
    "Bo1_Sphere_Aabb", "Bo1_Polyhedra_Aabb", "Bo1_Wall_Aabb",
    "Ig2_Sphere_Sphere_ScGeom", "Ig2_Wall_Sphere_ScGeom", "Ip2_ViscElMat_ViscElMat_ViscElPhys",
    "Law2_ScGeom_ViscElPhys_Basic",
    "Ig2_Sphere_Polyhedra_ScGeom", "Ip2_FrictMat_PolyhedraMat_FrictPhys", "Law2_ScGeom_FrictPhys_CundallStrack",
    # the block (or a polyhedral fragment) on the apron's slabs (yade_scripts/ground.py)
    "Ig2_Polyhedra_Polyhedra_PolyhedraGeom", "Ip2_PolyhedraMat_PolyhedraMat_PolyhedraPhys",
    "Law2_PolyhedraGeom_PolyhedraPhys_Volumetric"})


#: what bounds the bed: rigid walls ("omitted"), viscous walls that let waves out ("absorbing",
#: yade_scripts/far_field.py), or a rim of fixed spheres ("fixed"); yade_scripts/bed.py
FAR_FIELDS = ("omitted", "absorbing", "fixed")


@dataclass(frozen=True)
class RockfallSpec(SceneSpec):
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
    # the numerical ones default to the one fidelity of every job (workflows/scene/fidelity.py)
    bed_extent_factor: float = _F.bed_extent_D   # bed side / D
    bed_depth_factor: float = _F.bed_depth_D     # bed depth / D
    # a coarser base under the bed (grains bed_base_grain_factor x the bed's, depth bed_base_depth_factor D;
    # 0: none, a rigid floor under the bed): the compliance of a deeper bed at a fraction of its spheres.
    # None: the one fidelity's rule for this ground and fragment cut-off (fidelity.base_grain_factor);
    # 1: the base is more of the ground's grains (one layer, bed_depth_factor + bed_base_depth_factor deep)
    bed_base_depth_factor: float = _F.bed_base_depth_D
    bed_base_grain_factor: float | None = None
    bed_far_field: str = _F.bed_far_field        # FAR_FIELDS: rigid walls at the extent, absorbing walls, or fixed spheres
    bed_free_zone_factor: float = 2.0      # side / D of the mobile zone when far field "fixed"
    bed_tiles: int = 1                     # the bed is bed_tiles x bed_tiles copies of the settled bed side by side
    # -- bed physics / bookkeeping
    bed_polydispersity: float = 0.1        # radii uniform in r (1 +- this)
    bed_seed: int = 0                      # the bed is shared by all block seeds
    placement_gap_fraction: float = 0.01   # gap above the bed, fraction of a bed particle
    stop_ke_fraction: float = 0.01         # "max_time" and "impact_over": end when rock kinetic energy < this x its initial
    # -- the ground beyond the bed (yade_scripts/ground.py)
    run_out: str = "lumped"                # "lumped" (a lumped mass on flat ground) or "dem" (the apron, in the DEM)
    domain_extent_factor: float = 20.0     # run_out "dem": domain side / D (the paper's bed extends beyond 20 D)
    # -- run end (yade_scripts/run_end.py): "rest" ends by physics (every rock body at rest or handed on;
    # a run still going at max_time_s is "cut"); "max_time" runs to max_time_s; "impact_over" stops once no
    # rock body can break any more
    end_criterion: str = _F.end_criterion
    end_rest_speed_fraction: float = _F.end_rest_speed_fraction   # at rest: in contact and slower than this x sqrt(g D) (run_end.py)
    end_checks: int = 5                    # consecutive monitor checks (record periods) that must agree
    end_rest_rule: str = "contact"         # one body at rest: "contact" (touching at the check) or "window" (slow for 2 v_rest / g; run_end.py)
    end_energy_factor: float = 3.0         # margin on the run's largest event-energy / (v^2/2) ratio
    end_peak_fraction: float = 0.5         # a body's loading has peaked once its last event is <= this x its largest
    # -- the rockfall's own defaults of shared fidelity knobs, measured against the polyhedral
    # defaults they replace (docs/sweeps.md, bench/bench_paper_grid.py); the drop-weight keeps those
    timestep_overlap_speed: str = field(default="current", kw_only=True)
    timestep_safety: float = field(default=_F.timestep_safety, kw_only=True)
    breakage_period_steps: int = field(default=_F.breakage_period_steps, kw_only=True)
    collider_verlet_dist: float = field(default=-0.1, kw_only=True)
    fragment_representation: str = field(default="clump", kw_only=True)

    kind = NAME
    DEFAULT_MIN_FRAGMENT_FRACTION = _F.min_fragment_D
    DRAW_KEY_FIELDS = ("lithology", "block_size_m", "height_m")
    DEFAULT_RECORD_PERIOD_STEPS = 50
    UNITS = {"block_size_m": "m (equivalent-sphere diameter)", "height_m": "m", "bed.d_m": "m", "bed.extent_m": "m",
             "bed.depth_m": "m"}
    FIDELITY_FIELDS = COMMON_FIDELITY + ("bed_size_ratio", "bed_extent_factor", "bed_depth_factor",
                                         "bed_base_depth_factor", "bed_base_grain_factor",
                                         "bed_far_field", "bed_free_zone_factor", "run_out", "domain_extent_factor",
                                         "end_criterion")

    def validate(self):
        bounds.check("block_size_m", self.block_size_m)   # first: the common checks divide by it
        super().validate()
        bounds.check("height_m", self.height_m)
        bounds.check("bed_size_ratio", self.bed_size_ratio)
        bounds.check("bed_extent_factor", self.bed_extent_factor)
        bounds.check("bed_depth_factor", self.bed_depth_factor)
        bounds.check_count("bed_tiles", self.bed_tiles)
        bounds.check("bed_base_depth_factor", self.bed_base_depth_factor)
        if self.bed_base_depth_factor > 0 and self.bed_base_grain_factor is not None:
            check_number("bed_base_grain_factor", self.bed_base_grain_factor, lo=1.0, hi=10.0)
        n_bed = self.bed_sphere_count()
        if n_bed > bounds.MAX_BED_SPHERES:
            raise ValueError(f"bed_size_ratio, bed_extent_factor, bed_depth_factor and bed_base_depth_factor "
                             f"({self.bed_size_ratio:g}, {self.bed_extent_factor:g}, {self.bed_depth_factor:g}, "
                             f"{self.bed_base_depth_factor:g}) give about {n_bed:,.0f} bed "
                             f"spheres, more than {bounds.MAX_BED_SPHERES:,} (the paper's 20 D bed holds about "
                             "900,000; settling 1e6 takes about two days here)")
        check_choice("bed_far_field", self.bed_far_field, FAR_FIELDS)
        check_number("bed_free_zone_factor", self.bed_free_zone_factor, lo=1.0,
                     hi=self.bed_extent_factor * self.bed_tiles)
        check_number("bed_polydispersity", self.bed_polydispersity, lo=0, hi=0.5)
        bounds.check_count("bed_seed", self.bed_seed)
        check_number("placement_gap_fraction", self.placement_gap_fraction, lo=0, hi=1.0, lo_open=True)
        check_number("stop_ke_fraction", self.stop_ke_fraction, lo=0, hi=1.0, lo_open=True)
        check_choice("run_out", self.run_out, RUN_OUTS)
        check_number("domain_extent_factor", self.domain_extent_factor, lo=self.bed_extent_factor, hi=1000.0,
                     lo_open=True)
        check_choice("end_criterion", self.end_criterion, END_CRITERIA)
        check_number("end_rest_speed_fraction", self.end_rest_speed_fraction, lo=0, hi=1.0, lo_open=True)
        bounds.check_count("end_checks", self.end_checks)
        check_choice("end_rest_rule", self.end_rest_rule, REST_RULES)
        check_number("end_energy_factor", self.end_energy_factor, lo=1.0, hi=1e6)
        check_number("end_peak_fraction", self.end_peak_fraction, lo=0, hi=1.0, lo_open=True)
        return self

    def rock_size_m(self) -> float:
        return float(self.block_size_m)

    def impact_velocity_m_per_s(self) -> float:
        return math.sqrt(2.0 * self.gravity_m_per_s2 * self.height_m)

    def resolved_base_grain_factor(self) -> float:
        """The base's grain / the bed's: ``bed_base_grain_factor``, or where None the one fidelity's rule for
        this ground and this run's smallest fragment (workflows/scene/fidelity.base_grain_factor)."""
        if self.bed_base_grain_factor is not None:
            return float(self.bed_base_grain_factor)
        frag_D = (self.DEFAULT_MIN_FRAGMENT_FRACTION if self.min_fragment_size_m is None
                  else float(self.min_fragment_size_m) / float(self.block_size_m))
        return base_grain_factor(1.0 / float(self.bed_size_ratio), frag_D)

    def _layers(self) -> tuple[float, float]:
        """(depth of the ground's grains / D, depth of the coarser base / D): a base of the ground's own
        grains (factor 1) is one layer with the bed."""
        if self.bed_base_depth_factor > 0 and self.resolved_base_grain_factor() <= 1.0:
            return self.bed_depth_factor + self.bed_base_depth_factor, 0.0
        return self.bed_depth_factor, self.bed_base_depth_factor

    def identity_overrides(self) -> dict:
        """Resolved values that stand for defaults in the run's identity (workflows/scene/identity.py)."""
        return {"bed_base_grain_factor": self.resolved_base_grain_factor()}

    def bed_sphere_count(self) -> float:
        """About how many spheres the bed holds, its coarser base included."""
        depth_D, base_D = self._layers()
        n = bounds.bed_sphere_count(self.bed_size_ratio, self.bed_extent_factor * self.bed_tiles, depth_D)
        if base_D > 0:
            n += bounds.bed_sphere_count(self.bed_size_ratio / self.resolved_base_grain_factor(),
                                         self.bed_extent_factor * self.bed_tiles, base_D)
        return n

    def bed_params(self) -> dict:
        """The bed's own parameters (what its cache key hashes, with the material); ``base_d_m`` and
        ``base_depth_m`` only for a bed on a coarser base (yade_scripts/bed.py)."""
        D = float(self.block_size_m)
        depth_D, base_D = self._layers()
        bed = {"d_m": D / self.bed_size_ratio, "extent_m": D * self.bed_extent_factor,
               "depth_m": D * depth_D, "polydispersity": float(self.bed_polydispersity),
               "seed": int(self.bed_seed), "gravity_m_per_s2": float(self.gravity_m_per_s2)}
        if base_D > 0:
            bed.update({"base_d_m": bed["d_m"] * self.resolved_base_grain_factor(),
                        "base_depth_m": D * base_D})
        return bed

    def impact_time_s(self) -> float:
        """The impact's time scale: the time to travel 2 D at the impact speed, at least 0.02 s
        (the VTK frames are spaced on it, docs/pictures.md)."""
        v = self.impact_velocity_m_per_s()
        return max(0.02, 2.0 * self.block_size_m / v) if v > 0 else 0.02

    def frame_time_scale_s(self) -> float:
        """VTK frames follow the impact (its time scale), not the time guard."""
        return self.impact_time_s()

    def rest_speed_m_per_s(self) -> float:
        """The speed below which a body in contact is at rest: ``end_rest_speed_fraction`` x sqrt(g D)
        (at 0.1, sliding with friction 0.4 stops within about 1 % of D)."""
        return float(self.end_rest_speed_fraction) * math.sqrt(max(self.gravity_m_per_s2, 1e-3) * self.block_size_m)

    def rest_window_s(self) -> float:
        """Under ``end_rest_rule`` "window": 2 v_rest / g, the longest a body in free flight stays slower
        than v_rest (its velocity changes by g t; yade_scripts/run_end.py ``RestRule``)."""
        return 2.0 * self.rest_speed_m_per_s() / max(self.gravity_m_per_s2, 1e-3)

    def default_max_time_s(self) -> float:
        """The time guard under the "rest" end (a run it stops is cut): 10 sqrt(D / g), the time pieces
        take to settle in the bed, plus 2 v / g, the longest flight of a piece thrown up at the impact
        speed; under "max_time" and "impact_over", the impact time scale (docs/scenes.md)."""
        if self.end_criterion == "rest":
            g = max(self.gravity_m_per_s2, 1e-3)
            return 10.0 * math.sqrt(self.block_size_m / g) + 2.0 * self.impact_velocity_m_per_s() / g
        return self.impact_time_s()

    def own_params(self) -> dict:
        bed = self.bed_params()
        bed.update({"far_field": self.bed_far_field, "free_zone_m": self.block_size_m * self.bed_free_zone_factor,
                    "file": "bed.npz"})
        if self.bed_tiles > 1:   # the settled bed is the tile (its cache key); the scene's bed is the tiling
            bed.update({"tiles": int(self.bed_tiles), "tile_extent_m": bed["extent_m"],
                        "extent_m": bed["extent_m"] * self.bed_tiles})
        return {
            "block_size_m": float(self.block_size_m),
            "height_m": float(self.height_m),
            "bed": bed,
            "placement_gap_fraction": float(self.placement_gap_fraction),
            "stop_ke_fraction": float(self.stop_ke_fraction),
            "domain": {"extent_m": float(self.domain_extent_factor) * float(self.block_size_m), "run_out": self.run_out},
            "end": {"criterion": self.end_criterion, "rest_speed_fraction": float(self.end_rest_speed_fraction),
                    "rest_speed_m_per_s": self.rest_speed_m_per_s(),
                    "checks": int(self.end_checks), "energy_factor": float(self.end_energy_factor),
                    "peak_fraction": float(self.end_peak_fraction),
                    # only where it departs from the default, so the default runs' params (and names) stay as they were
                    **({"rest_rule": self.end_rest_rule, "rest_window_s": self.rest_window_s()}
                       if self.end_rest_rule != REST_RULES[0] else {})},
            "fidelity": {"bed_size_ratio": float(self.bed_size_ratio),
                         "bed_extent_factor": float(self.bed_extent_factor),
                         "bed_depth_factor": float(self.bed_depth_factor),
                         **({"bed_base_depth_factor": float(self.bed_base_depth_factor),
                             "bed_base_grain_factor": self.resolved_base_grain_factor()}
                            if self.bed_base_depth_factor > 0 else {}),
                         "bed_far_field": self.bed_far_field,
                         "bed_free_zone_factor": float(self.bed_free_zone_factor),
                         "run_out": self.run_out, "domain_extent_factor": float(self.domain_extent_factor),
                         "end_criterion": self.end_criterion},
        }

    def cost_terms(self) -> tuple[list, int]:
        """The smallest bed sphere; the block and the bed's spheres (an upper estimate)."""
        mat = load_material(self.lithology)
        d_bed = self.block_size_m / self.bed_size_ratio
        n = 1 + int(math.ceil(self.bed_sphere_count()))
        return [(d_bed * (1.0 - self.bed_polydispersity), math.sqrt(mat.young_pa / mat.density_kg_per_m3))], n


def script(params: dict) -> ScriptParts:
    """The settled bed (bed.npz, installed by the host), the block above it, the ground around the bed
    and the keeper that hands on the bodies leaving it; the run ends by ``yade_scripts/rockfall.py``'s
    monitor (``params["end"]``); the bed sleeps while no rock body is near it (``yade_scripts/flight.py``)."""
    brk = params["breakage"]["enabled"]
    absorbing = params["bed"]["far_field"] == "absorbing"
    absorbing_install = ('    absorbing_walls = far_field.AbsorbingWalls(params, O, bed_ids["walls"], xyzr)  # the walls as dashpots\n'
                         "    absorbing_walls.install(O)\n")
    top = "float((xyzr[:, 2] + xyzr[:, 3]).max())"
    bodies = ('    xyzr = bed.load(params["bed"]["file"])  # settled once, cached by the host\n'
              "    bed_ids = bed.add_bed(params, xyzr)\n"
              "    rock_id = rockfall.add_block(params, registry, rng, xyzr)\n"
              f"    apron_ids = ground.add_apron(params, {top}, O)  # the ground around the bed\n"
              f"    keeper = ground.DomainKeeper(params, registry, O, {top})  # hands on the bodies that leave the bed\n")
    after_monitor = (f"    sleep = flight.SleepControl(params, registry, O, bed_ids, {top}, keeper"
                     f"{', breakage' if brk else ''})  # the bed asleep while nothing is near it; flights at a large step\n")
    if brk:
        after_monitor += "    breakage.keeper = keeper  # a body handed on is no family member to refine\n"
    rested = ("                                rested=getattr(monitor.test, 'rested', None),  # the bodies the rest rule judged at rest\n"
              if params["end"].get("rest_rule", REST_RULES[0]) != REST_RULES[0] else "")
    outputs = ('    outputs.write_fragments_csv("fragments.csv", registry, parked=keeper.parked,\n'
               '                                origin_xy=monitor.summary["first_contact_xyz_m"],\n'
               f"{rested}"
               '                                rest_speed_m_per_s=params["end"]["rest_speed_m_per_s"])\n'
               "    recorder.record()  # the final state, for the energy budget\n"
               f"    monitor.summary.update(energy_budget=outputs.energy_budget(recorder, keeper.parked, "
               f"{'breakage' if brk else 'None'}, sleep),\n"
               "                           sleep=sleep.summary())\n")
    if absorbing:
        outputs += "    monitor.summary.update(far_field=absorbing_walls.summary())\n"
    return ScriptParts(modules=("bed", "flight", "ground", "rockfall") + (("far_field",) if absorbing else ()),
                       bodies=bodies,
                       functors=_BED_AND_BLOCK,
                       monitor=f"rockfall.RockfallMonitor(params, registry, rock_id, xyzr{', breakage=breakage' if brk else ''}"
                               ", keeper=keeper)",
                       sphere_ids='bed_ids["spheres"]', bed_ids='bed_ids["free"]', globals=("sleep",) + (("absorbing_walls",) if absorbing else ()),
                       after_contacts='    rock_contacts.ground_radius_m = {i: 0.5 * params["block_size_m"] for i in apron_ids}'
                                      "  # the apron: a rock of size D\n",
                       after_monitor=after_monitor, timestep_guard="not sleep.active",
                       step_lines="            elif monitor.touched:\n                sleep.check()  # can the bed sleep?\n",
                       engines='    O.engines = O.engines + [PyRunner(command="sleep()", iterPeriod=1, label="sleep_runner", dead=True)]\n'
                               + (absorbing_install if absorbing else ""),
                       before_outputs="    keeper.place_at_rest()  # the bodies handed to the lumped run-out, where they came to rest\n",
                       outputs=outputs)


def headline(params: dict) -> str:
    return (f"Rockfall, {params.get('lithology', '?')}: D = {format_length(float(params['block_size_m']))}, "
            f"h = {float(params['height_m']):g} m")


KIND = register(SceneKind(
    name=NAME, spec_class=RockfallSpec, help="a block of size D from height h onto a granular bed",
    axes=("block_size_m", "height_m"), axis_letters={"block_size_m": "D", "height_m": "h"}, name_prefix="rockfall",
    options=(Option("--block-size", "block_size_m", "equivalent diameter D (m)"),
             Option("--height", "height_m", "fall height h (m)")),
    script=script, headline=headline, size_field="block_size_m", zero_axes=("height_m",), settled_bed=True,
    frame_on_bed=True))
