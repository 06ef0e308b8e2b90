"""Sampling the fragment volumes of a broken parent from its progeny curve.

:func:`sample_fragment_volumes` draws a list of fragment volumes whose mass
distribution follows :func:`breakage_plugin.progeny.progeny_passing` (paper
Eqs. 9-10), plus a record of the fines (everything below the minimum simulated
size). Sizes are equivalent-sphere diameters d = (6 V / pi)^(1/3); the parent's
size is d_parent = (6 V_parent / pi)^(1/3).

Method (see docs/breakage-model.md):

1. Size classes between ``min_size_m`` and d_parent, with edges at the curve's
   knots d_parent/n (n = 75 ... 1.2) and log-spaced between them, each at most
   a factor ``class_ratio`` (default 2^(1/4)) wide. Class k receives the volume
   V_parent * (F(b_k/d_parent) - F(a_k/d_parent)) of the progeny curve F; the
   volume below ``min_size_m`` is fines.
2. The classes are filled from the coarsest to the finest. Inside a class,
   fragment volumes are drawn with 1/V uniform between 1/V(b) and 1/V(a)
   (the number density of a mass uniform in ln d, as the curve is between
   its knots) and added while they fit in the class's budget. Then one
   candidate is drawn from the class's mass density (ln V uniform): if it fits
   it is added and filling goes on, else it is added with probability
   budget / volume (stochastic rounding). The class's left-over (not added) or
   overdraft (added) is passed to the finer classes and the fines so that
   each finer budget keeps its expectation (a martingale), and a class that
   could not hold a single fragment after the overdraft gets nothing in that
   branch (its share moves to the other branch). So every class receives its
   curve volume on average, up to the few cases where the unassigned volume
   caps a draw. No fragment ever exceeds the volume still unassigned, so
   budgets never turn negative and nothing is created twice.
3. Closure is exact: fines = V_parent - fsum(fragment volumes), a rounding
   residual is assigned to the fines (or, if that would make them negative, to
   the largest fragment); the fines are split into classes below
   ``min_size_m`` in proportion to the same curve.

Special cases: t10 = 0 (no breakage) gives one fragment equal to the parent
(if d_parent >= min_size_m). A parent not larger than ``min_size_m`` that breaks
(t10 > 0), or an unbroken parent smaller than ``min_size_m``, is all fines
(``n_fragments == 0``). Every fragment has d >= ``min_size_m``. A draw can
also leave a single fragment, or none, when the classes above ``min_size_m``
hold less volume than one fragment of their size: that is the stochastic
rounding at work, the expected class masses still follow the curve.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .criterion import rock_material
from .progeny import KNOT_N, progeny_passing
from .validation import check_fraction, check_int_at_least, check_positive, check_rng

__all__ = ["FragmentSample", "sample_fragment_volumes", "equivalent_diameter", "sphere_volume"]

_PI_6 = math.pi / 6.0


def equivalent_diameter(volume_m3):
    """Equivalent-sphere diameter (6 V / pi)^(1/3) in m."""
    return np.cbrt(np.asarray(volume_m3, dtype=float) / _PI_6)


def sphere_volume(d_m):
    """Volume pi d^3 / 6 in m^3 of a sphere of diameter ``d_m``."""
    return _PI_6 * np.asarray(d_m, dtype=float) ** 3


@dataclass(frozen=True, eq=False)
class FragmentSample:
    """Result of :func:`sample_fragment_volumes` (SI units, arrays read-only).

    ``volumes_m3``: fragment volumes, sorted descending, each with
    equivalent-sphere diameter >= ``min_size_m`` (may be empty).
    ``fines_volume_m3``: total volume below ``min_size_m``.
    ``fines_class_upper_m`` / ``fines_class_volume_m3``: the fines by size class;
    class j holds sizes in (upper[j+1], upper[j]], the last class (0, upper[-1]];
    upper[0] = ``min_size_m``; the volumes add up to ``fines_volume_m3``.
    """

    volumes_m3: np.ndarray
    fines_volume_m3: float
    fines_class_upper_m: np.ndarray
    fines_class_volume_m3: np.ndarray
    parent_volume_m3: float
    min_size_m: float
    t10: float

    @property
    def n_fragments(self) -> int:
        return int(self.volumes_m3.size)

    @property
    def total_volume_m3(self) -> float:
        """fsum of the fragment volumes plus the fines: equals the parent volume (rel. error < 1e-12)."""
        return math.fsum(self.volumes_m3.tolist()) + self.fines_volume_m3

    @property
    def sizes_m(self) -> np.ndarray:
        """Equivalent-sphere diameters of the fragments, descending."""
        return equivalent_diameter(self.volumes_m3)

    def to_dict(self) -> dict:
        """JSON-ready dict (lists of floats)."""
        return {
            "volumes_m3": self.volumes_m3.tolist(),
            "fines_volume_m3": self.fines_volume_m3,
            "fines_class_upper_m": self.fines_class_upper_m.tolist(),
            "fines_class_volume_m3": self.fines_class_volume_m3.tolist(),
            "parent_volume_m3": self.parent_volume_m3,
            "min_size_m": self.min_size_m,
            "t10": self.t10,
        }


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _fill_class(budget, unassigned, vmin, vmax, rng, out):
    """Fill one size class [vmin, vmax] (volumes) with fragments.

    Returns (budget, unassigned, decision): the budget left (< 0: an overdraft),
    the volume still unassigned, and ``(p, v, taken)`` if the class ended with the
    stochastic decision (fragment of volume v added with probability p), else None.
    """
    inv_min, inv_max = 1.0 / vmin, 1.0 / vmax
    mean_v = math.log(vmax / vmin) / (inv_min - inv_max)
    while budget > 0.0:
        n = min(int(budget / mean_v * 1.2) + 4, 1 << 20)
        v = 1.0 / (inv_min - rng.random(n) * (inv_min - inv_max))
        np.clip(v, vmin, vmax, out=v)
        cs = np.cumsum(v)
        j = int(np.searchsorted(cs, budget, side="right"))
        if j:
            out.append(v[:j])
            used = float(cs[j - 1])
            budget -= used
            unassigned -= used
        if j == n:
            continue
        # the fragment that decides the class is drawn from the class's volume (mass) density
        # (ln V uniform), not its number density: accepted with probability budget / V, the
        # mass it adds then has the class's mass distribution in size
        vj = vmin * (vmax / vmin) ** float(rng.random())
        if vj <= budget:
            out.append(np.array([vj]))
            budget -= vj
            unassigned -= vj
            continue
        vj = min(vj, unassigned)
        if vj < vmin:  # not even the smallest fragment of the class fits in what is left
            return budget, unassigned, None
        if vj <= budget:  # only when unassigned limits vj: take it all
            out.append(np.array([vj]))
            return budget - vj, unassigned - vj, None
        p = budget / vj
        taken = bool(rng.random() < p)
        if taken:
            out.append(np.array([vj]))
            budget -= vj
            unassigned -= vj
        return budget, unassigned, (p, vj, taken)
    return budget, unassigned, None


def _redistribute(finer, budget, decision, vmin_finer):
    """Pass class k's left-over (> 0) or overdraft (< 0) on to the finer budgets, in place.

    ``finer``: budgets of the fines (index 0) and of the classes finer than k (index j + 1
    for class j); ``vmin_finer``: the smallest fragment volume of those classes.
    Each finer budget stays a martingale (its expectation over the decision is unchanged),
    so every class receives its curve volume on average, while a class that cannot hold
    even one fragment after an overdraft gets budget 0 in that branch (its share goes to
    the branch where the coarse fragment was not taken). See docs/breakage-model.md.
    """
    total = float(finer.sum())
    if decision is None or total <= 0.0:
        if total > 0.0:
            finer *= max((total + budget) / total, 0.0)
        elif budget > 0.0:
            finer[0] += budget
        return
    p, v, taken = decision
    left = budget if not taken else v + budget      # left-over in the branch "not taken"
    over = v - left                                  # overdraft in the branch "taken"
    avail_taken = max(total - over, 0.0)
    infeasible = np.zeros(finer.size, dtype=bool)
    infeasible[1:] = vmin_finer > avail_taken
    s_feas = float(finer[~infeasible].sum())
    s_inf = total - s_feas
    alpha = avail_taken / s_feas if s_feas > 0.0 else math.inf
    if taken:
        if s_feas > 0.0:
            finer[infeasible] = 0.0
            finer[~infeasible] *= alpha
        else:  # nothing finer can take it: it is fines
            finer[:] = 0.0
            finer[0] = avail_taken
    else:
        if p * alpha <= 1.0:
            finer[infeasible] /= (1.0 - p)
            finer[~infeasible] *= (1.0 - p * alpha) / (1.0 - p)
        else:  # no exact split exists: keep the volume right, give it to the infeasible-if-taken classes
            finer[~infeasible] = 0.0
            finer[infeasible] *= (total + left) / s_inf


def _class_edges(min_size, d_parent, class_ratio):
    """Class edges from min_size to d_parent: the curve's knots d_parent/n inside, each
    segment cut log-evenly into classes at most ``class_ratio`` wide (the curve is then
    linear in ln d inside every class above d/75)."""
    x_min = min_size / d_parent
    points = [x_min] + [1.0 / n for n in KNOT_N[:-1] if 1.0 / n > x_min * (1 + 1e-6)] + [1.0]
    edges = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n_sub = max(1, math.ceil(math.log(b / a) / math.log(class_ratio) - 1e-9))
        edges.extend(a * (b / a) ** (i / n_sub) for i in range(1, n_sub + 1))
    edges = np.array(edges) * d_parent
    edges[0], edges[-1] = min_size, d_parent
    return edges


def _fines_classes(fines, upper, f):
    """Split ``fines`` over the classes below ``upper`` in proportion to F at upper (+ 0)."""
    n_classes = upper.size
    c = np.clip(f[:-1] - f[1:], 0.0, None)
    if fines <= 0.0:
        return upper, np.zeros(n_classes)
    total = math.fsum(c.tolist())
    if not total > 0.0:
        vols = np.zeros(n_classes)
        vols[0] = fines
        return upper, vols
    vols = fines * c / total
    k = int(np.argmax(vols))
    vols[k] = 0.0
    vols[k] = max(fines - math.fsum(vols.tolist()), 0.0)
    return upper, vols


# longer than 80 lines: 25 of them argument checks and docstring; the draw is one pass over the size classes
def sample_fragment_volumes(parent_volume_m3, t10, material, min_size_m, rng, *,
                            class_ratio: float = 2.0 ** 0.25, max_fragments: int = 100_000,
                            n_fines_classes: int = 12, fines_class_ratio: float = 2.0) -> FragmentSample:
    """Draw the fragment volumes of a parent of volume ``parent_volume_m3`` broken with ``t10``.

    ``t10``: fineness index in [0, 1] (paper Eq. 9; the t_n curve of Eq. 10 via
    :func:`~breakage_plugin.progeny.progeny_passing`). ``min_size_m``: smallest
    equivalent-sphere diameter created as a fragment (> 0); everything finer is
    fines. ``rng``: a ``numpy.random.Generator`` (the only randomness, so a seed
    reproduces the draw). ``class_ratio``: width of the size classes (> 1).
    ``max_fragments``: a ValueError naming ``min_size_m`` is raised if the
    expected number of fragments exceeds it. ``n_fines_classes`` /
    ``fines_class_ratio``: the classes of the fines record below ``min_size_m``.

    Returns a :class:`FragmentSample`; fsum(volumes) + fines equals the parent
    volume to a relative error below 1e-12. See the module docstring.
    """
    mat = rock_material(material)
    v_parent = float(check_positive("parent_volume_m3", parent_volume_m3))
    t = float(check_fraction("t10", t10))
    min_size = float(check_positive("min_size_m", min_size_m))
    rng = check_rng("rng", rng)
    if not (math.isfinite(class_ratio) and class_ratio > 1.0):
        raise ValueError(f"class_ratio must be a finite number > 1, got {class_ratio!r}")
    if not (math.isfinite(fines_class_ratio) and fines_class_ratio > 1.0):
        raise ValueError(f"fines_class_ratio must be a finite number > 1, got {fines_class_ratio!r}")
    max_fragments = check_int_at_least("max_fragments", max_fragments, 1)
    n_fines_classes = check_int_at_least("n_fines_classes", n_fines_classes, 1)

    d_parent = float(equivalent_diameter(v_parent))
    upper = min_size / fines_class_ratio ** np.arange(n_fines_classes)
    x_fines = np.append(upper, 0.0) / d_parent
    f_fines = None
    pieces: list = []
    if t == 0.0 and d_parent >= min_size:
        pieces.append(np.array([v_parent]))
    elif d_parent > min_size:
        edges = _class_edges(min_size, d_parent, class_ratio)
        n_cls = edges.size - 1
        f = progeny_passing(np.concatenate((edges / d_parent, x_fines)), t, mat)
        f, f_fines = f[: n_cls + 1], f[n_cls + 1:]
        f[-1] = 1.0
        mass = v_parent * np.clip(np.diff(f), 0.0, None)
        vol_edges = sphere_volume(edges)
        vol_edges[-1] = v_parent
        while float(equivalent_diameter(vol_edges[0])) < min_size:  # d >= min_size_m exactly, not to rounding
            vol_edges[0] = np.nextafter(vol_edges[0], np.inf)
        vmin, vmax = vol_edges[:-1], vol_edges[1:]
        mean_v = np.log(vmax / vmin) / (1.0 / vmin - 1.0 / vmax)
        expected = float(np.sum(mass / mean_v))
        if expected > max_fragments:
            raise ValueError(
                f"min_size_m = {min_size!r} would give about {expected:.0f} fragments for a parent of "
                f"d = {d_parent:.4g} m at t10 = {t:g} (max_fragments = {max_fragments}); raise min_size_m"
            )
        # budgets[0] is the fines, budgets[k + 1] class k; filled from the coarsest class down
        budgets = np.concatenate(([v_parent * float(f[0])], mass))
        unassigned = v_parent
        for k in range(n_cls - 1, -1, -1):
            budget, decision = float(budgets[k + 1]), None
            if budget > 0.0:
                budget, unassigned, decision = _fill_class(
                    budget, unassigned, float(vmin[k]), float(vmax[k]), rng, pieces)
            _redistribute(budgets[: k + 1], budget, decision, vmin[:k])
    # else: the parent is not larger than min_size_m: all fines

    volumes = np.sort(np.concatenate(pieces))[::-1] if pieces else np.zeros(0)
    fines = v_parent - math.fsum(volumes.tolist())
    if fines < 0.0:  # only from rounding: take it from the largest fragment
        volumes[0] += fines
        fines = 0.0
    if f_fines is None:
        f_fines = progeny_passing(x_fines, t, mat)
    upper, fines_vols = _fines_classes(fines, upper, f_fines)
    return FragmentSample(
        volumes_m3=_frozen(volumes),
        fines_volume_m3=float(fines),
        fines_class_upper_m=_frozen(upper),
        fines_class_volume_m3=_frozen(fines_vols),
        parent_volume_m3=v_parent,
        min_size_m=min_size,
        t10=t,
    )


def fines_class_masses(class_volume_m3, class_upper_m, fines_mass_kg: float, min_size_m: float):
    """The fines of one replacement per size class (fines.csv): the sampled fines classes' volumes
    rescaled to the fines mass actually removed (geometry and crushing add to it); with no sampled
    fines, one class just below the minimum size holds it all. Returns (uppers_m, masses_kg), empty
    when there are no fines.

    >>> u, m = fines_class_masses([1.0, 3.0], [0.01, 0.005], 2.0, 0.01)
    >>> [float(x) for x in u], [float(x) for x in m]
    ([0.01, 0.005], [0.5, 1.5])
    >>> fines_class_masses([], [], 2.0, 0.01)[1].tolist()
    [2.0]
    """
    if fines_mass_kg <= 0:
        return np.array([]), np.array([])
    vols = np.asarray(class_volume_m3, dtype=float)
    uppers = np.asarray(class_upper_m, dtype=float)
    tot = float(vols.sum())
    if tot > 0:
        return uppers, fines_mass_kg * vols / tot
    return np.array([min_size_m]), np.array([fines_mass_kg])
