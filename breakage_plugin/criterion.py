"""Energy-based breakage criterion with damage (paper Eqs. 6-9).

Paper (Vergara et al., "Scaling laws for rockfall impact fragmentation ..."):

* Eq. 6  Pb   = 1 - exp[-S * Ecum * (d/dref)]
* Eq. 7  Ecum = E'cum + E - Emin
* Eq. 8  Emin = Emin,ref * (d/dref)          (the paper's literal text)
* Eq. 9  t10  = A * {1 - exp[-S * Ecum * (d/dref)]}

Eq. 8 contradicts the paper's own sources (Vogel & Peukert 2003; Shi & Kojovic
2007), where d * Emin is a material constant, i.e. Emin = Emin,ref * dref/d
(small particles are stronger). Both scalings are implemented and named in
:data:`EMIN_SCALINGS`; the default is ``"vogel_peukert"``. See
``docs/breakage-model.md`` for why (the literal form makes metre-size blocks
essentially unbreakable).

Energy convention used by :func:`breakage_probability` and :func:`t10`: their
first argument is ``E'cum + E`` in J/kg, the specific energy of the current
stressing event plus the damage stored by earlier events that did not break
the particle. The function subtracts Emin(d), clamps at 0 (Pb = t10 = 0 at or
below the threshold) and applies Eq. 6 / Eq. 9. The damage itself is tracked
with :func:`damage_after_event` / :func:`accumulate_damage`: only the part of an
event's energy above Emin(d) is stored.

All functions broadcast over numpy arrays; scalar inputs give a float.
Pure numpy (runs on numpy 1.24 inside YADE and on current releases).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .materials import Material, as_material
from .validation import check_finite_nonneg, check_positive

__all__ = [
    "EMIN_SCALINGS",
    "DEFAULT_EMIN_SCALING",
    "rock_material",
    "min_specific_energy",
    "excess_specific_energy",
    "breakage_probability",
    "t10",
    "damage_after_event",
    "accumulate_damage",
    "DamageHistory",
]

#: names of the size scalings of Emin: "vogel_peukert" (Emin,ref*dref/d, default), "paper" (Emin,ref*d/dref)
EMIN_SCALINGS = ("vogel_peukert", "paper")
DEFAULT_EMIN_SCALING = "vogel_peukert"


def rock_material(material) -> Material:
    """A Material with breakage parameters (a Material, a lithology name or a dict)."""
    mat = as_material(material)
    missing = [
        k for k in ("d_ref_m", "e_min_ref_j_per_kg", "selection_s_kg_per_j", "t10_max")
        if getattr(mat, k) is None
    ]
    if missing or not mat.tn_alpha_beta:
        raise ValueError(
            f"material {mat.name!r} has no breakage parameters ({', '.join(missing) or 'tn_alpha_beta'} missing)"
        )
    return mat


def _check_scaling(emin_scaling: str) -> str:
    if emin_scaling not in EMIN_SCALINGS:
        raise ValueError(f"emin_scaling must be one of {EMIN_SCALINGS}, got {emin_scaling!r}")
    return emin_scaling


def _out(value, *inputs):
    """float if every input was a scalar, else the array."""
    if all(np.ndim(x) == 0 and not isinstance(x, np.ndarray) for x in inputs):
        return float(value)
    return value


def _emin(d, mat: Material, emin_scaling: str):
    ratio = d / mat.d_ref_m
    if emin_scaling == "vogel_peukert":
        return mat.e_min_ref_j_per_kg / ratio
    return mat.e_min_ref_j_per_kg * ratio


def min_specific_energy(d_m, material, emin_scaling: str = DEFAULT_EMIN_SCALING):
    """Threshold specific energy Emin(d) in J/kg of a particle of size ``d_m``.

    ``"vogel_peukert"`` (default): Emin = Emin,ref * dref / d (Vogel & Peukert 2003:
    d * Emin is a material constant). ``"paper"``: Emin = Emin,ref * d / dref, the
    literal paper Eq. 8. Example: limestone, d = 0.02 m: 15.8 * 0.011 / 0.02 =
    8.69 J/kg (vogel_peukert), 15.8 * 0.02 / 0.011 = 28.73 J/kg (paper).
    """
    mat = rock_material(material)
    _check_scaling(emin_scaling)
    d = check_positive("d_m", d_m)
    return _out(_emin(np.asarray(d, dtype=float), mat, emin_scaling), d_m)


def excess_specific_energy(e_cum_j_per_kg, d_m, material, emin_scaling: str = DEFAULT_EMIN_SCALING):
    """Ecum of paper Eq. 7 in J/kg: max(E'cum + E - Emin(d), 0).

    ``e_cum_j_per_kg`` is E'cum + E (stored damage plus the current event's
    specific energy), >= 0.
    """
    mat = rock_material(material)
    _check_scaling(emin_scaling)
    e = np.asarray(check_finite_nonneg("e_cum_j_per_kg", e_cum_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    return _out(np.maximum(e - _emin(d, mat, emin_scaling), 0.0), e_cum_j_per_kg, d_m)


def _saturation(e_cum_j_per_kg, d_m, mat: Material, emin_scaling: str):
    """1 - exp(-S * Ecum * d/dref), the common factor of Eqs. 6 and 9."""
    e = np.asarray(check_finite_nonneg("e_cum_j_per_kg", e_cum_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    ecum = np.maximum(e - _emin(d, mat, emin_scaling), 0.0)
    return -np.expm1(-mat.selection_s_kg_per_j * ecum * (d / mat.d_ref_m))


def breakage_probability(e_cum_j_per_kg, d_m, material, emin_scaling: str = DEFAULT_EMIN_SCALING):
    """Breakage probability Pb of one stressing event (paper Eqs. 6-8).

    ``e_cum_j_per_kg``: E'cum + E in J/kg, the specific energy of the current
    event plus the damage stored by earlier non-breaking events (>= 0). The
    function forms Ecum = max(E'cum + E - Emin(d), 0) (Eq. 7, Emin per
    ``emin_scaling``) and returns Pb = 1 - exp(-S * Ecum * d/dref) (Eq. 6), so
    Pb = 0 at or below the threshold. ``d_m``: particle size in m (> 0).
    Broadcasts e and d; scalars give a float.

    Example: limestone, d = 0.02 m, E'cum + E = 30 J/kg (vogel_peukert):
    Emin = 8.69, Ecum = 21.31, Pb = 1 - exp(-0.033 * 21.31 * 0.02/0.011) = 0.722.
    """
    mat = rock_material(material)
    _check_scaling(emin_scaling)
    return _out(_saturation(e_cum_j_per_kg, d_m, mat, emin_scaling), e_cum_j_per_kg, d_m)


def t10(e_cum_j_per_kg, d_m, material, emin_scaling: str = DEFAULT_EMIN_SCALING):
    """Fineness index t10 (fraction of the parent mass passing d/10, in [0, A]), paper Eq. 9.

    Same energy convention as :func:`breakage_probability`: ``e_cum_j_per_kg``
    is E'cum + E (J/kg); Ecum = max(E'cum + E - Emin(d), 0) (Eq. 7) and
    t10 = A * (1 - exp(-S * Ecum * d/dref)), A = ``material.t10_max``.
    t10 = 0 at or below the threshold. Returned as a fraction (not percent).
    """
    mat = rock_material(material)
    _check_scaling(emin_scaling)
    return _out(mat.t10_max * _saturation(e_cum_j_per_kg, d_m, mat, emin_scaling), e_cum_j_per_kg, d_m)


def damage_after_event(e_damage_j_per_kg, e_event_j_per_kg, d_m, material,
                       emin_scaling: str = DEFAULT_EMIN_SCALING):
    """New stored damage E'cum (J/kg) after an event the particle SURVIVED.

    E'cum_after = E'cum_before + max(E - Emin(d), 0): only the part of the
    event's specific energy above the threshold accumulates (paper Eq. 7 and
    the notes §1); an event below Emin leaves the damage unchanged (no healing).
    Call it once per stressing event that did not break the particle; a
    particle that breaks passes no damage to its fragments (they start at 0).
    Broadcasts; scalars give a float.
    """
    mat = rock_material(material)
    _check_scaling(emin_scaling)
    dmg = np.asarray(check_finite_nonneg("e_damage_j_per_kg", e_damage_j_per_kg), dtype=float)
    e = np.asarray(check_finite_nonneg("e_event_j_per_kg", e_event_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    new = dmg + np.maximum(e - _emin(d, mat, emin_scaling), 0.0)
    return _out(new, e_damage_j_per_kg, e_event_j_per_kg, d_m)


@dataclass(frozen=True, eq=False)
class DamageHistory:
    """Per-event record of :func:`accumulate_damage` (arrays of length n_events, J/kg).

    ``e_damage_before``: E'cum stored before each event; ``e_cum``: Ecum of Eq. 7,
    max(E'cum + E - Emin, 0); ``e_damage_after``: E'cum after the event if the
    particle survives it; ``breakage_probability``: Pb of each event (Eq. 6);
    ``survival_probability``: probability of surviving events 0..k, prod(1 - Pb).
    """

    e_min_j_per_kg: float
    e_damage_before: np.ndarray
    e_cum: np.ndarray
    e_damage_after: np.ndarray
    breakage_probability: np.ndarray
    survival_probability: np.ndarray


def accumulate_damage(event_energies_j_per_kg, d_m, material,
                      emin_scaling: str = DEFAULT_EMIN_SCALING,
                      e_damage0_j_per_kg: float = 0.0) -> DamageHistory:
    """Damage history of one particle of size ``d_m`` under a sequence of events.

    Assumes the particle survives every event (the history a YADE callback
    builds while no draw breaks it). For event k with specific energy E_k:
    Ecum_k = max(E'cum_k + E_k - Emin, 0) (Eq. 7), Pb_k from Eq. 6,
    E'cum_{k+1} = E'cum_k + max(E_k - Emin, 0) (only the part above Emin is stored).
    ``e_damage0_j_per_kg``: damage stored before the first event.
    """
    mat = rock_material(material)
    _check_scaling(emin_scaling)
    e = np.atleast_1d(np.asarray(check_finite_nonneg("event_energies_j_per_kg", event_energies_j_per_kg), dtype=float))
    if e.ndim != 1:
        raise ValueError(f"event_energies_j_per_kg must be 1-D, got shape {e.shape}")
    d = check_positive("d_m", d_m)
    if np.ndim(d) != 0:
        raise ValueError(f"d_m must be a scalar size for one particle, got {d_m!r}")
    d = float(d)
    dmg0 = check_finite_nonneg("e_damage0_j_per_kg", e_damage0_j_per_kg)
    emin = float(_emin(d, mat, emin_scaling))
    after = dmg0 + np.cumsum(np.maximum(e - emin, 0.0))
    before = np.concatenate(([dmg0], after))[:-1]
    ecum = np.maximum(before + e - emin, 0.0)
    pb = -np.expm1(-mat.selection_s_kg_per_j * ecum * (d / mat.d_ref_m))
    return DamageHistory(
        e_min_j_per_kg=emin,
        e_damage_before=before,
        e_cum=ecum,
        e_damage_after=after,
        breakage_probability=pb,
        survival_probability=np.cumprod(1.0 - pb),
    )
