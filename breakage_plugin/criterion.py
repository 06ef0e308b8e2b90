"""Energy-based breakage criterion with damage (paper Eqs. 6-9).

Paper (Vergara et al., "Scaling laws for rockfall impact fragmentation ..."):

* Eq. 6  Pb   = 1 - exp[-S * Ecum * (d/dref)]
* Eq. 7  Ecum = E'cum + E - Emin
* Eq. 8  Emin = Emin,ref * (d/dref)          (the paper's literal text)
* Eq. 9  t10  = A * {1 - exp[-S * Ecum * (d/dref)]}

Eq. 8 contradicts the paper's own sources (Vogel & Peukert 2003; Shi & Kojovic
2007), where d * Emin is a material constant, i.e. Emin = Emin,ref * dref/d
(small particles are stronger). Emin(d) and the size factor d/dref of Eqs. 6
and 9 are one named choice, the size law (``size_law.py``: "paper",
"vogel_peukert", "power", "tavares"); every function takes it as its fourth
argument (a name, a dict or a :class:`SizeLaw`; a law's parameters default to
the material's). See ``docs/breakage-model.md`` for the evidence behind the
default.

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

import math
from dataclasses import dataclass

import numpy as np

from .materials import Material, as_material
from .size_law import SIZE_LAWS, SizeLaw, as_size_law
from .validation import check_finite_nonneg, check_positive

__all__ = [
    "EMIN_SCALINGS",
    "DEFAULT_EMIN_SCALING",
    "SIZE_LAWS",
    "SizeLaw",
    "size_law_of",
    "rock_material",
    "min_specific_energy",
    "excess_specific_energy",
    "breakage_probability",
    "t10",
    "damage_after_event",
    "accumulate_damage",
    "DamageHistory",
    "excess_probability",
    "excess_t10",
    "StressOutcome",
    "stressing_outcome",
    "breaking_energy_bound_j_per_kg",
    "T10_RULES",
    "DEFAULT_T10_RULE",
    "breakage_t10",
]

#: how a breaking body's t10 follows from its event (:func:`breakage_t10`)
T10_RULES = ("stressing", "pb", "beyond_strength")
#: the default of every scene: the fineness of the whole stressing. A body broken during its loading
#: (the default event rule) first splits with t10 = A Pb(Ecum) at the moment it broke (paper Eq. 9,
#: whose exponent is Eq. 6's; Ansys Rocky's Ab-T10 model generates the fragments "respecting the
#: t10 value" of the e_cum with which the particle broke); once the stressing is over, its fragments
#: are refined to A Pb of the whole stressing's energy (``breakage_plugin.families``: Table 3's A and b
#: are fits of t10 measured on the products of whole drop-weight impacts). ``"pb"``: the first split
#: alone (docs/breakage-model.md, "The t10 rule")
DEFAULT_T10_RULE = "stressing"

#: the size laws without parameters: "vogel_peukert" (Emin,ref*dref/d), "paper" (Emin,ref*d/dref)
EMIN_SCALINGS = ("vogel_peukert", "paper")
#: the default size law of every function here (a name; parameters from the material)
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


def size_law_of(emin_scaling, material) -> SizeLaw:
    """The :class:`SizeLaw` named or given by ``emin_scaling`` (parameters from ``material``)."""
    if isinstance(emin_scaling, str) and emin_scaling not in SIZE_LAWS:
        raise ValueError(f"emin_scaling (size law) must be one of {SIZE_LAWS}, got {emin_scaling!r}")
    return as_size_law(emin_scaling, rock_material(material))


def _check_scaling(emin_scaling, mat: Material) -> SizeLaw:
    return size_law_of(emin_scaling, mat)


def _out(value, *inputs):
    """float if every input was a scalar, else the array."""
    if all(np.ndim(x) == 0 and not isinstance(x, np.ndarray) for x in inputs):
        return float(value)
    return value


def _emin(d, mat: Material, law: SizeLaw):
    return law.min_energy(d, mat.d_ref_m, mat.e_min_ref_j_per_kg)


def min_specific_energy(d_m, material, emin_scaling=DEFAULT_EMIN_SCALING):
    """Threshold specific energy Emin(d) in J/kg of a particle of size ``d_m``.

    ``"vogel_peukert"`` (default): Emin = Emin,ref * dref / d (Vogel & Peukert 2003:
    d * Emin is a material constant). ``"paper"``: Emin = Emin,ref * d / dref, the
    literal paper Eq. 8. Example: limestone, d = 0.02 m: 15.8 * 0.011 / 0.02 =
    8.69 J/kg (vogel_peukert), 15.8 * 0.02 / 0.011 = 28.73 J/kg (paper).
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    d = check_positive("d_m", d_m)
    return _out(_emin(np.asarray(d, dtype=float), mat, law), d_m)


def excess_specific_energy(e_cum_j_per_kg, d_m, material, emin_scaling=DEFAULT_EMIN_SCALING):
    """Ecum of paper Eq. 7 in J/kg: max(E'cum + E - Emin(d), 0).

    ``e_cum_j_per_kg`` is E'cum + E (stored damage plus the current event's
    specific energy), >= 0.
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    e = np.asarray(check_finite_nonneg("e_cum_j_per_kg", e_cum_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    return _out(np.maximum(e - _emin(d, mat, law), 0.0), e_cum_j_per_kg, d_m)


def _saturation(e_cum_j_per_kg, d_m, mat: Material, law: SizeLaw):
    """1 - exp(-S * Ecum * g(d)), the common factor of Eqs. 6 and 9 (g = d/dref in the paper)."""
    e = np.asarray(check_finite_nonneg("e_cum_j_per_kg", e_cum_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    ecum = np.maximum(e - _emin(d, mat, law), 0.0)
    return -np.expm1(-mat.selection_s_kg_per_j * ecum * law.size_factor(d, mat.d_ref_m))


def breakage_probability(e_cum_j_per_kg, d_m, material, emin_scaling=DEFAULT_EMIN_SCALING):
    """Breakage probability Pb of one stressing event (paper Eqs. 6-8).

    ``e_cum_j_per_kg``: E'cum + E in J/kg, the specific energy of the current
    event plus the damage stored by earlier non-breaking events (>= 0). The
    function forms Ecum = max(E'cum + E - Emin(d), 0) (Eq. 7, Emin per
    ``emin_scaling``) and returns Pb = 1 - exp(-S * Ecum * d/dref) (Eq. 6), so
    Pb = 0 at or below the threshold. ``d_m``: particle size in m (> 0).
    Broadcasts e and d; scalars give a float. For a damaged body this equals Pb(Ecum) of
    :func:`stressing_outcome` only for an event above Emin; an event below Emin does not
    count there at all (the body's criterion is :func:`stressing_outcome`).

    Example: limestone, d = 0.02 m, E'cum + E = 30 J/kg (vogel_peukert):
    Emin = 8.69, Ecum = 21.31, Pb = 1 - exp(-0.033 * 21.31 * 0.02/0.011) = 0.722.
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    return _out(_saturation(e_cum_j_per_kg, d_m, mat, law), e_cum_j_per_kg, d_m)


def t10(e_cum_j_per_kg, d_m, material, emin_scaling=DEFAULT_EMIN_SCALING):
    """Fineness index t10 (fraction of the parent mass passing d/10, in [0, A]), paper Eq. 9.

    Same energy convention as :func:`breakage_probability`: ``e_cum_j_per_kg``
    is E'cum + E (J/kg); Ecum = max(E'cum + E - Emin(d), 0) (Eq. 7) and
    t10 = A * (1 - exp(-S * Ecum * d/dref)), A = ``material.t10_max``.
    t10 = 0 at or below the threshold. Returned as a fraction (not percent).
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    return _out(mat.t10_max * _saturation(e_cum_j_per_kg, d_m, mat, law), e_cum_j_per_kg, d_m)


def damage_after_event(e_damage_j_per_kg, e_event_j_per_kg, d_m, material,
                       emin_scaling=DEFAULT_EMIN_SCALING):
    """New stored damage E'cum (J/kg) after an event the particle SURVIVED.

    E'cum_after = E'cum_before + max(E - Emin(d), 0): only the part of the
    event's specific energy above the threshold accumulates (paper Eq. 7 and
    the notes §1); an event below Emin leaves the damage unchanged (no healing).
    Call it once per stressing event that did not break the particle; a
    particle that breaks passes no damage to its fragments (they start at 0).
    Broadcasts; scalars give a float.
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    dmg = np.asarray(check_finite_nonneg("e_damage_j_per_kg", e_damage_j_per_kg), dtype=float)
    e = np.asarray(check_finite_nonneg("e_event_j_per_kg", e_event_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    new = dmg + np.maximum(e - _emin(d, mat, law), 0.0)
    return _out(new, e_damage_j_per_kg, e_event_j_per_kg, d_m)


def excess_probability(e_excess_j_per_kg, d_m, material, emin_scaling=DEFAULT_EMIN_SCALING):
    """Pb of Eq. 6 at an accumulated excess energy Ecum (J/kg, already above Emin): 1 - exp(-S Ecum g(d)).

    The criterion of a body with strength u (:func:`stressing_outcome`) compares this with u.
    Broadcasts; scalars give a float.
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    x = np.asarray(check_finite_nonneg("e_excess_j_per_kg", e_excess_j_per_kg), dtype=float)
    d = np.asarray(check_positive("d_m", d_m), dtype=float)
    return _out(-np.expm1(-mat.selection_s_kg_per_j * x * law.size_factor(d, mat.d_ref_m)), e_excess_j_per_kg, d_m)


def excess_t10(e_excess_j_per_kg, d_m, material, emin_scaling=DEFAULT_EMIN_SCALING):
    """t10 of Eq. 9 at an accumulated excess energy Ecum (J/kg): A * :func:`excess_probability`."""
    mat = rock_material(material)
    return mat.t10_max * excess_probability(e_excess_j_per_kg, d_m, mat, emin_scaling)


def breakage_t10(pb: float, strength: float, material, rule: str = DEFAULT_T10_RULE) -> float:
    """t10 (fraction) of a body that breaks with Pb(Ecum) = ``pb`` >= its ``strength`` u.

    * ``"stressing"`` (:data:`DEFAULT_T10_RULE`) and ``"pb"`` (the paper): Eq. 9 with the same exponent
      as Eq. 6, t10 = A Pb; under "stressing" the fragments are refined once the stressing is over
      (``breakage_plugin.families``, the breakage callback).
    * ``"beyond_strength"``: t10 = A (Pb - u) / (1 - u) = A [1 - exp(-S g (Ecum - E_u))],
      E_u the energy at which Pb reaches u: the fineness follows the energy beyond the
      body's own breakage energy (a body that just reaches its strength splits into a few
      large pieces), as Tavares's model takes the progeny from the ratio of the stressing
      energy to the particle's own fracture energy. Not a default: a body broken at the moment
      its strength is reached gets t10 of one step's overshoot, about 0 (docs/breakage-model.md).
    """
    mat = rock_material(material)
    p, u = float(pb), float(strength)
    if not (0.0 <= p <= 1.0 and 0.0 <= u <= 1.0):
        raise ValueError(f"pb={pb!r} and strength={strength!r} must lie in [0, 1]")
    if rule in ("pb", "stressing"):
        return float(mat.t10_max * p)
    if rule == "beyond_strength":
        return float(mat.t10_max * max(p - u, 0.0) / (1.0 - u)) if u < 1.0 else 0.0
    raise ValueError(f"t10 rule must be one of {T10_RULES}, got {rule!r}")


@dataclass(frozen=True)
class StressOutcome:
    """What one stressing event does to a body of strength u (see :func:`stressing_outcome`). J/kg."""

    counts: bool              # E > Emin(d): the event accumulates damage and may break the body
    e_min_j_per_kg: float
    e_excess_j_per_kg: float  # Ecum of Eq. 7 after the event: E'cum + (E - Emin) if it counts, else E'cum
    pb: float                 # Pb(Ecum) of Eq. 6, the cumulative breakage probability after the event
    broke: bool               # counts and Pb(Ecum) >= u
    e_damage_after_j_per_kg: float  # stored damage if the body survives (= e_excess_j_per_kg)


def stressing_outcome(e_damage_j_per_kg: float, e_event_j_per_kg: float, d_m: float, strength: float,
                      material, emin_scaling=DEFAULT_EMIN_SCALING) -> StressOutcome:
    """One stressing event of a body of size ``d_m``, stored damage E'cum and strength u in [0, 1).

    The body's strength u is drawn once, when the body is created (Rocky's breakage models give
    every particle a strength at creation and break it when P(e_cum) exceeds it; LIGGGHTS-PFM
    draws a "breakability" per particle). Pb(Ecum) of Eq. 6 is a cumulative probability of the
    accumulated energy, so the body breaks at the first event where it reaches u:

    * an event with E <= Emin(d) does not count: damage and outcome unchanged, never breaks;
    * otherwise Ecum = E'cum + E - Emin(d) (Eq. 7) and the body breaks iff Pb(Ecum) >= u;
      a survivor stores E'cum = Ecum.

    With u uniform on [0, 1), the probability of breaking by an event is Pb(Ecum): the paper's
    Pb, whatever the number of events it took to accumulate Ecum.
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    dmg = float(check_finite_nonneg("e_damage_j_per_kg", e_damage_j_per_kg))
    e = float(check_finite_nonneg("e_event_j_per_kg", e_event_j_per_kg))
    d = float(check_positive("d_m", d_m))
    u = float(strength)
    if not 0.0 <= u <= 1.0:
        raise ValueError(f"strength must lie in [0, 1], got {strength!r}")
    emin = float(_emin(d, mat, law))
    counts = e > emin
    x = dmg + (e - emin) if counts else dmg
    pb = float(-np.expm1(-mat.selection_s_kg_per_j * x * float(law.size_factor(d, mat.d_ref_m))))
    broke = bool(counts and pb >= u)
    return StressOutcome(counts=bool(counts), e_min_j_per_kg=emin, e_excess_j_per_kg=x, pb=pb, broke=broke,
                         e_damage_after_j_per_kg=x)


#: relative margin of :func:`breaking_energy_bound_j_per_kg` (rounding of Eq. 6's inverse is ~1e-15)
BOUND_MARGIN = 1e-9


def breaking_energy_bound_j_per_kg(e_damage_j_per_kg: float, d_m: float, strength: float, material,
                                   emin_scaling=DEFAULT_EMIN_SCALING) -> float:
    """A lower bound of the event energy that breaks a body under :func:`stressing_outcome`, J/kg.

    Eq. 6 inverted: Pb(Ecum) >= u iff Ecum >= x* = -ln(1 - u) / (S g(d)), and Ecum = E'cum + E - Emin
    (Eq. 7) for a counting event (E > Emin), so the smallest breaking E is
    Emin + max(x* - E'cum, 0), less a margin of :data:`BOUND_MARGIN` of the terms for rounding
    (more as u -> 1, where Pb = u is ill-conditioned).
    Every event below the bound leaves the body whole; one at or above it must be checked with
    :func:`stressing_outcome` (the exact criterion). It is the breakage callback's cheap test,
    asked for every loaded body at every step (yade_scripts/breakage/end_queries.py). A strength
    of 1 or more returns 0 (no bound: the exact test is always asked).

    >>> b = breaking_energy_bound_j_per_kg(0.0, 0.5, 0.5, "limestone")
    >>> stressing_outcome(0.0, 0.999 * b, 0.5, 0.5, "limestone").broke
    False
    >>> stressing_outcome(0.0, 1.001 * b, 0.5, 0.5, "limestone").broke
    True
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    u = float(strength)
    if not 0.0 <= u < 1.0:
        return 0.0
    d = float(check_positive("d_m", d_m))
    dmg = float(check_finite_nonneg("e_damage_j_per_kg", e_damage_j_per_kg))
    emin = float(_emin(d, mat, law))
    x_star = -math.log1p(-u) / (mat.selection_s_kg_per_j * float(law.size_factor(d, mat.d_ref_m)))
    # Pb's rounding near u -> 1 is ~eps / (1 - u) relative to x*: the margin grows with it
    margin = BOUND_MARGIN + 1e-14 / (1.0 - u)
    return max(emin + max(x_star - dmg, 0.0) - margin * (emin + x_star + dmg), 0.0)


@dataclass(frozen=True, eq=False)
class DamageHistory:
    """Per-event record of :func:`accumulate_damage` (arrays of length n_events, J/kg).

    ``e_damage_before``: E'cum stored before each event; ``counts``: E > Emin (the event
    accumulates damage); ``e_cum``: Ecum of Eq. 7 after the event (E'cum + E - Emin if it
    counts, else E'cum); ``e_damage_after``: E'cum after the event if the particle survives it
    (= ``e_cum``); ``breakage_probability``: Pb(Ecum) of Eq. 6, the probability that a body of
    uniform random strength has broken by the end of the event; ``survival_probability``:
    1 - Pb(Ecum) (one strength per body: survival is not a product over events).
    """

    e_min_j_per_kg: float
    e_damage_before: np.ndarray
    counts: np.ndarray
    e_cum: np.ndarray
    e_damage_after: np.ndarray
    breakage_probability: np.ndarray
    survival_probability: np.ndarray


def accumulate_damage(event_energies_j_per_kg, d_m, material,
                      emin_scaling=DEFAULT_EMIN_SCALING,
                      e_damage0_j_per_kg: float = 0.0) -> DamageHistory:
    """Damage history of one particle of size ``d_m`` under a sequence of events.

    For event k with specific energy E_k: it counts if E_k > Emin; Ecum_k = E'cum_k +
    max(E_k - Emin, 0) (Eq. 7, only the part above Emin is stored, events below Emin change
    nothing); Pb_k = Pb(Ecum_k) (Eq. 6). A body of strength u breaks at the first counting
    event with Pb_k >= u (:func:`stressing_outcome`). ``e_damage0_j_per_kg``: damage stored
    before the first event.
    """
    mat = rock_material(material)
    law = _check_scaling(emin_scaling, mat)
    e = np.atleast_1d(np.asarray(check_finite_nonneg("event_energies_j_per_kg", event_energies_j_per_kg), dtype=float))
    if e.ndim != 1:
        raise ValueError(f"event_energies_j_per_kg must be 1-D, got shape {e.shape}")
    d = check_positive("d_m", d_m)
    if np.ndim(d) != 0:
        raise ValueError(f"d_m must be a scalar size for one particle, got {d_m!r}")
    d = float(d)
    dmg0 = check_finite_nonneg("e_damage0_j_per_kg", e_damage0_j_per_kg)
    emin = float(_emin(d, mat, law))
    after = dmg0 + np.cumsum(np.maximum(e - emin, 0.0))
    before = np.concatenate(([dmg0], after))[:-1]
    pb = -np.expm1(-mat.selection_s_kg_per_j * after * float(law.size_factor(d, mat.d_ref_m)))
    return DamageHistory(
        e_min_j_per_kg=emin,
        e_damage_before=before,
        counts=e > emin,
        e_cum=after,
        e_damage_after=after,
        breakage_probability=pb,
        survival_probability=1.0 - pb,
    )
