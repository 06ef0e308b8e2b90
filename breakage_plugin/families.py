"""How fine a body breaks that breaks at its strength: the family of its fragments (numpy + scipy).

A body breaks at the step where the loading work of its stressing so far reaches its strength
(Pb(Ecum) >= u; Ansys Rocky's and Altair EDEM's fast-breakage models replace it there, during
the loading). Its first fragments get t10 = A Pb at that moment (the paper's Eq. 9 at the
energy at which it broke). But the stressing goes on: in a drop-weight test the ball keeps
crushing the pieces, in a rockfall the pieces keep ploughing into the ground. Table 3's A and
b are fits of t10 measured on the products of a whole drop-weight impact against the energy of
that impact, so the fineness must follow the energy of the whole stressing, not of its first
moment. Measured with t10 from the moment of breakage alone (limestone, d = 5 cm, 4 levels x 8
to 15 trials): the pieces of the broken particle never broke again (their Emin is 2 to 5 times
the particle's under the Vogel-Peukert size law), so the products' t10 followed the particle's
strength u (t10 = A u) and not the energy: 0.12 to 0.32 at 7.9 to 49 J/kg where Eq. 9 gives
0.26 to 0.53 at the nominal energy.

So the fragments of a breakage form a **family** (:class:`Family`): while any of them is still
in the stressing that broke the parent (its own open stressing event), the loading work done on
them by bodies outside the family is added up; once the stressing is over, the parent's whole
energy is Ecum_total = Ecum at breakage + (that work) / M, and the family is **refined**: every
member at least d/10 across is broken once more with one common t10' (relative to its own
size, :func:`refinement_t10`), chosen so that the family's expected mass passing d/10 (d the
parent's size) is A Pb(Ecum_total). A member that breaks on its own meanwhile passes its place
to its fragments (one family per first breakage). The refinement's progeny are ordinary bodies
again, with strengths of their own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .progeny import progeny_passing

__all__ = ["Family", "family_passing", "refinement_t10"]


@dataclass
class Family:
    """The fragments of one breakage while the stressing that broke their parent goes on.

    ``members``: body id -> mass (kg) of the family's bodies now; ``passed_kg``: mass already finer
    than the parent's d/10 (fines of its breakages, members smaller than d/10 that left it).
    """

    root_id: int
    parent_mass_kg: float
    parent_d_m: float
    e_damage_j_per_kg: float          # the parent's stored damage before the stressing
    e_at_break_j_per_kg: float        # the stressing's specific energy when the parent broke
    e_min_j_per_kg: float             # the parent's Emin(d)
    t10_first: float                  # t10 its first fragments got
    members: dict = field(default_factory=dict)
    passed_kg: float = 0.0
    external_work_j: float = 0.0      # loading work on the members by bodies outside the family
    steps: int = 0

    def e_cum_total_j_per_kg(self) -> float:
        """Ecum of the parent's whole stressing (Eq. 7): its damage + the energy at breakage + the
        work done on its fragments since, per unit of its mass, less Emin."""
        e = self.e_at_break_j_per_kg + self.external_work_j / self.parent_mass_kg
        return self.e_damage_j_per_kg + max(e - self.e_min_j_per_kg, 0.0)


def family_passing(member_sizes_m, member_masses_kg, passed_kg: float, parent_mass_kg: float, parent_d_m: float,
                   t10_prime: float, material) -> float:
    """Expected mass fraction of the parent finer than d/10 if every member of size d_k >= d/10 broke
    with t10 = ``t10_prime`` (progeny curve of paper Eq. 10, ``progeny_passing``)."""
    sizes = np.asarray(member_sizes_m, dtype=float)
    masses = np.asarray(member_masses_kg, dtype=float)
    cut = parent_d_m / 10.0
    big = sizes >= cut
    frac = np.zeros(len(sizes))
    if big.any() and t10_prime > 0.0:
        frac[big] = [float(progeny_passing(cut / d, t10_prime, material)) for d in sizes[big]]
    frac[~big] = 1.0
    return (float(passed_kg) + float((masses * frac).sum())) / float(parent_mass_kg)


def refinement_t10(member_sizes_m, member_masses_kg, passed_kg: float, parent_mass_kg: float, parent_d_m: float,
                   target_t10: float, t10_max: float, material, tol: float = 1e-4) -> float:
    """The common t10' (in [0, t10_max]) of the members' breakage that brings the family's expected
    mass passing d/10 to ``target_t10`` (bisection: the passing fraction grows with t10'); 0 when
    the family already passes it, ``t10_max`` when even that falls short.

    >>> from breakage_plugin import load_material
    >>> lime = load_material("limestone")
    >>> t = refinement_t10([0.5], [1.0], 0.0, 1.0, 0.5, 0.2, lime.t10_max, lime)
    >>> round(t, 3)     # one member the parent's size: it breaks at the target itself
    0.2
    """
    now = family_passing(member_sizes_m, member_masses_kg, passed_kg, parent_mass_kg, parent_d_m, 0.0, material)
    if now >= target_t10:
        return 0.0
    hi = float(t10_max)
    if family_passing(member_sizes_m, member_masses_kg, passed_kg, parent_mass_kg, parent_d_m, hi, material) <= target_t10:
        return hi
    lo = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if family_passing(member_sizes_m, member_masses_kg, passed_kg, parent_mass_kg, parent_d_m, mid,
                          material) < target_t10:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def cumulative_pb(e_cum_j_per_kg: float, d_m: float, material, size_law) -> float:
    """Pb of Eq. 6 at an accumulated excess energy (J/kg) for the size law ``size_law``."""
    g = float(size_law.size_factor(d_m, material.d_ref_m))
    return -math.expm1(-material.selection_s_kg_per_j * e_cum_j_per_kg * g)
