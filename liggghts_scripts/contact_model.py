"""The contact law of the LIGGGHTS scenes and its parameters from data/materials.toml (docs/engines.md).

LIGGGHTS' Hertz-Mindlin law (``pair_style gran model hertz tangential history``, the same for
``fix wall/gran``), parameters per atom type (``fix property/global``), mapped from the
lithology's row of data/materials.toml (params["material"]) and steel's:

============================  ==========================================  =========================
materials.toml                LIGGGHTS                                    per
============================  ==========================================  =========================
young_pa (E)                  youngsModulus                               atom type
poisson (nu)                  poissonsRatio                               atom type
restitution (e)               coefficientRestitution                      type pair
friction_static (mu)          coefficientFriction                         type pair
density_kg_per_m3             atom density (bed), template density (rock) atom
============================  ==========================================  =========================

Atom types: 1 the ground, the bed spheres and the walls (the lithology) or the drop-weight
test's anvil (steel: LIGGGHTS wants the types in use to start at 1), 2 the rock bodies (the
lithology), 3 steel (the drop-weight ball). A pair with a rock takes the rock's
restitution (as YADE's scenes: every rock contact is damped to the lithology's e, also against
steel); friction is the smaller of the two (YADE's FrictMat rule). Hertz: F_n = k_n delta - gamma_n
v_n with k_n = 4/3 Y* sqrt(R* delta), 1/Y* = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2, R* = R_1 R_2 /
(R_1 + R_2) (a plane: R* = R), gamma_n = -2 sqrt(5/6) beta sqrt(2 Y* sqrt(R* delta) m*), beta =
ln e / sqrt(ln^2 e + pi^2): the restitution is e at every impact speed.

YADE's rockfall scene uses a linear law instead (ViscElMat, k = 2 E R1 R2 / (R1 + R2), and the
rock contact law of yade_scripts/contact.py); docs/engines.md says what that changes.
"""
from __future__ import annotations

import math

import numpy as np

BED_TYPE, ROCK_TYPE, STEEL_TYPE = 1, 2, 3
N_TYPES = 3


def effective_modulus_pa(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Y* of two Hertzian bodies: 1 / ((1 - nu1^2) / E1 + (1 - nu2^2) / E2)."""
    return 1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2)


def hertz_force_n(delta_m, r_eff_m, y_eff_pa):
    """Elastic normal force (N) of a Hertz contact: 4/3 Y* sqrt(R*) delta^(3/2) (0 for delta <= 0)."""
    d = np.maximum(np.asarray(delta_m, dtype=float), 0.0)
    return 4.0 / 3.0 * np.asarray(y_eff_pa) * np.sqrt(np.asarray(r_eff_m) * d) * d


def hertz_energy_j(delta_m, r_eff_m, y_eff_pa):
    """Elastic energy (J) stored in a Hertz contact: 8/15 Y* sqrt(R*) delta^(5/2) = 2/5 F delta."""
    d = np.maximum(np.asarray(delta_m, dtype=float), 0.0)
    return 8.0 / 15.0 * np.asarray(y_eff_pa) * np.sqrt(np.asarray(r_eff_m) * d) * d * d


class ContactMap:
    """Per-type material values of one run and the LIGGGHTS commands that set them."""

    def __init__(self, params: dict, ground: str = "rock"):
        """``ground``: the material of atom type 1, the bed and its walls ("rock", the rockfall) or the
        anvil ("steel", the drop-weight test)."""
        rock = params["material"]
        steel = params.get("impactor_material") or rock
        self.materials = {BED_TYPE: steel if ground == "steel" else rock, ROCK_TYPE: rock, STEEL_TYPE: steel}
        self.rock = rock

    def young(self, t: int) -> float:
        return float(self.materials[t]["young_pa"])

    def poisson(self, t: int) -> float:
        return float(self.materials[t]["poisson"])

    def y_eff(self, t1: int, t2: int) -> float:
        """Y* of a contact between atom types t1 and t2 (Pa)."""
        return effective_modulus_pa(self.young(t1), self.poisson(t1), self.young(t2), self.poisson(t2))

    def restitution(self, t1: int, t2: int) -> float:
        """The rock's e for any pair with the lithology (bed or rock), steel's for steel on steel."""
        if self.materials[t1] is not self.rock and self.materials[t2] is not self.rock:
            return float(self.materials[STEEL_TYPE]["restitution"])
        return float(self.rock["restitution"])

    def friction(self, t1: int, t2: int) -> float:
        return min(float(self.materials[t1]["friction_static"]), float(self.materials[t2]["friction_static"]))

    def commands(self) -> str:
        """``fix property/global`` lines of the Hertz-Mindlin law (module doc)."""
        types = range(1, N_TYPES + 1)
        e = " ".join(repr(self.young(t)) for t in types)
        nu = " ".join(repr(self.poisson(t)) for t in types)
        rest = " ".join(repr(self.restitution(a, b)) for a in types for b in types)
        mu = " ".join(repr(self.friction(a, b)) for a in types for b in types)
        return "\n".join([
            f"fix m_E all property/global youngsModulus peratomtype {e}",
            f"fix m_nu all property/global poissonsRatio peratomtype {nu}",
            f"fix m_e all property/global coefficientRestitution peratomtypepair {N_TYPES} {rest}",
            f"fix m_mu all property/global coefficientFriction peratomtypepair {N_TYPES} {mu}",
            "hard_particles yes   # moduli above 1 GPa in SI units (LIGGGHTS refuses them otherwise)",
            "pair_style gran model hertz tangential history",
            "pair_coeff * *",
        ])

    def wall_command(self, fix_id: str, plane: str, position_m: float) -> str:
        """A flat wall of the bed's material (atom type 1), Hertz-Mindlin as the pairs."""
        return (f"fix {fix_id} all wall/gran model hertz tangential history primitive type {BED_TYPE} "
                f"{plane} {position_m!r}")


def wave_speed_m_per_s(material: dict) -> float:
    """P-wave speed sqrt(E / rho) (m/s) of a material row."""
    return math.sqrt(float(material["young_pa"]) / float(material["density_kg_per_m3"]))


def timestep_s(params: dict, pwave_step_s: float, d_min_m: float, v_ref_m_per_s: float) -> dict:
    """The time step and its terms, by the rule of yade_scripts/timestep.py (the same numbers for the
    same bodies): dt = min(safety x min_i (d_i / 2) / c_i, overlap_fraction x min_i d_i / v).

    ``pwave_step_s``: min over the moving bodies of half their equivalent diameter (a sphere: its
    radius; a rock body: d_eq / 2) over their material's sqrt(E / rho); ``d_min_m``: the smallest of
    those diameters; ``v_ref_m_per_s``: the speed of the overlap bound (the impact speed, or with
    overlap_speed "current" the fastest body now).
    """
    fid = params["fidelity"]
    overlap = fid["overlap_per_step_fraction"] * d_min_m / v_ref_m_per_s if v_ref_m_per_s > 0 else math.inf
    dt = min(fid["timestep_safety"] * pwave_step_s, overlap)
    if not (dt > 0 and math.isfinite(dt)):
        raise RuntimeError(f"time step is not a positive finite number (P-wave {pwave_step_s}, overlap {overlap})")
    return {"pwave_step_s": pwave_step_s, "safety": fid["timestep_safety"], "d_min_m": d_min_m,
            "overlap_speed_m_per_s": v_ref_m_per_s, "overlap_step_s": overlap, "dt_s": dt}
