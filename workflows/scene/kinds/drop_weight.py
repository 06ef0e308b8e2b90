"""Scene kind "drop-weight": the paper's calibration test, a steel ball onto one rock particle on a steel anvil.

Declared once here (``scene.kind``): the spec, the sweep axes (particle size, impact velocity),
the options of ``rockfrag run drop-weight``, the scene's bodies (``yade_scripts/drop_weight.py``)
and the title of its pictures.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from breakage_plugin import load_material

from .. import bounds
from ..kind import Option, SceneKind, ScriptParts, format_length, register
from ..spec_base import SceneSpec, check_choice, check_number

NAME = "drop-weight"

#: functors of the initial bodies: the rock polyhedron on the polyhedral anvil ...
_ANVIL = frozenset({"Bo1_Polyhedra_Aabb", "Ig2_Polyhedra_Polyhedra_PolyhedraGeom",
                    "Ip2_PolyhedraMat_PolyhedraMat_PolyhedraPhys", "Law2_PolyhedraGeom_PolyhedraPhys_Volumetric"})
#: ... and the steel ball (a sphere) on the rock
_BALL = frozenset({"Bo1_Sphere_Aabb", "Ig2_Sphere_Polyhedra_ScGeom", "Ip2_FrictMat_PolyhedraMat_FrictPhys",
                   "Law2_ScGeom_FrictPhys_CundallStrack"})


@dataclass(frozen=True)
class DropWeightSpec(SceneSpec):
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

    kind = NAME
    DRAW_KEY_FIELDS = ("lithology", "particle_size_m", "velocity_m_per_s", "ball_diameter_m", "impactor",
                       "particle_shape")
    UNITS = {"particle_size_m": "m (equivalent-sphere diameter)", "ball_diameter_m": "m"}

    def validate(self):
        bounds.check("particle_size_m", self.particle_size_m)   # first: the common checks divide by it
        super().validate()
        bounds.check("velocity_m_per_s", self.velocity_m_per_s)
        bounds.check("ball_diameter_m", self.ball_diameter_m)
        check_choice("impactor", self.impactor, ("ball", "none"))
        check_choice("particle_shape", self.particle_shape, ("irregular", "cube"))
        check_number("placement_gap_fraction", self.placement_gap_fraction, lo=0, hi=1.0, lo_open=True)
        bounds.check_count("post_separation_steps", self.post_separation_steps)
        return self

    def rock_size_m(self) -> float:
        return float(self.particle_size_m)

    def impact_velocity_m_per_s(self) -> float:
        return float(self.velocity_m_per_s)

    def default_max_time_s(self) -> float:
        return 0.01

    def own_params(self) -> dict:
        return {
            "impactor_material": load_material("steel").to_dict(),
            "particle_size_m": float(self.particle_size_m),
            "ball_diameter_m": float(self.ball_diameter_m),
            "impactor": self.impactor,
            "particle_shape": self.particle_shape,
            "placement_gap_fraction": float(self.placement_gap_fraction),
            "post_separation_steps": int(self.post_separation_steps),
        }

    def cost_terms(self) -> tuple[list, int]:
        """The ball (if any) beside the particle; three bodies."""
        if self.impactor != "ball":
            return [], 3
        steel = load_material("steel")
        return [(self.ball_diameter_m, math.sqrt(steel.young_pa / steel.density_kg_per_m3))], 3


def script(params: dict) -> ScriptParts:
    """The anvil, the particle and (``impactor = "ball"``) the ball; the run ends after the rebound."""
    ball = params["impactor"] == "ball"
    bodies = ("    drop_weight.add_anvil(params)\n"
              "    rock_id = drop_weight.add_particle(params, registry, rng)\n")
    if ball:
        bodies += "    ball_id = drop_weight.add_ball(params, rock_id)\n"
    impactor = "ball_id" if ball else "rock_id"
    return ScriptParts(modules=("drop_weight",), bodies=bodies, functors=_ANVIL | (_BALL if ball else frozenset()),
                       monitor=f"drop_weight.DropWeightMonitor(params, impactor_id={impactor})",
                       impactor_ids="[ball_id]" if ball else "[]", sphere_ids="[ball_id]" if ball else "[]")


def headline(params: dict) -> str:
    return (f"Drop-weight, {params.get('lithology', '?')}: d = {format_length(float(params['particle_size_m']))}, "
            f"v = {float(params['impact_velocity_m_per_s']):g} m/s")


KIND = register(SceneKind(
    name=NAME, spec_class=DropWeightSpec, help="88 mm steel ball onto one rock particle on a steel anvil",
    axes=("particle_size_m", "velocity_m_per_s"), axis_letters={"particle_size_m": "d", "velocity_m_per_s": "v"},
    name_prefix="dropweight",
    options=(Option("--particle-size", "particle_size_m", "equivalent diameter (m)"),
             Option("--velocity", "velocity_m_per_s", "impact velocity (m/s)", metavar="M_PER_S")),
    script=script, headline=headline, size_field="particle_size_m"))
