"""Progeny size distribution from the t_n family (paper Eq. 10).

t_n, the mass fraction of a broken parent of size d passing d/n, is
t_n = I_{t10}(alpha_n, beta_n), the regularised incomplete beta function
(``scipy.special.betainc``) with t10 as a fraction in [0, 1] and (alpha_n,
beta_n) from Table 3 for n in 1.2, 1.5, 2, 4, 25, 50, 75; t_10 is t10 itself.

:func:`progeny_passing` turns these points into the cumulative mass fraction
passing any size. Its ``size_ratio`` argument is always x = d / d_parent
(sizes are equivalent-sphere diameters):

* knots at x = 1/n for n = 75, 50, 25, 10, 4, 2, 1.5, 1.2 and x = 1 (F = 1);
  F is linear in ln x between neighbouring knots;
* above d/1.2 the same rule runs up to F(1) = 1; F = 1 for x >= 1;
* below d/75 a Gaudin-Schuhmann power law F = t75 * (75 x)^m, continuous at
  d/75 and going to 0 as x -> 0. The exponent m is fixed per material
  (:func:`tail_exponent`): the log-log slope of the t50-t75 segment of the
  fully broken curve (t10 = A), m = ln(t50/t75) / ln(75/50). A fixed m keeps F
  monotone in t10 (the local slope at each t10 would not guarantee it);
* monotonicity in size is enforced on the knots by a running minimum from the
  coarse end (F(1/n) := min over n' <= n of F(1/n')): a t_n that exceeds the
  coarser t_n' is lowered to it. With Table 3 this only bites for
  ls_sandstone above t10 ~ 0.598, where t_1.2 < t_1.5 by < 1e-6;
* t10 = 0 means no breakage: F = 0 for every x < 1.

Pure numpy + scipy (numpy 1.24 / scipy 1.10 inside YADE, current releases on the host).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import betainc

from .criterion import rock_material
from .materials import TN_SIZES, Material
from .validation import check_finite_nonneg, check_fraction

__all__ = ["TN_KEYS", "KNOT_N", "tn", "tail_exponent", "progeny_table", "progeny_passing", "ultimate_passing"]

#: keys of the dict returned by :func:`tn`: the Table 3 sizes plus n = 10 (t10 itself), ascending
TN_KEYS = tuple(sorted(TN_SIZES + (10.0,)))
#: the n of the interpolation knots of :func:`progeny_passing`, finest first (x = 1/n ascending)
KNOT_N = tuple(sorted(TN_KEYS, reverse=True)) + (1.0,)
_LOG_X_KNOTS = np.log(1.0 / np.asarray(KNOT_N))


def _tn_arrays(t, mat: Material) -> dict:
    out = {}
    for n in TN_KEYS:
        if n == 10.0:
            out[n] = np.array(t, dtype=float, copy=True)
        else:
            a, b = mat.tn_alpha_beta[n]
            out[n] = betainc(a, b, t)
    return out


def tn(t10, material) -> dict:
    """The t_n family of paper Eq. 10: {n: mass fraction passing d_parent / n}.

    ``t10``: fineness index as a fraction in [0, 1] (scalar or array).
    Keys: :data:`TN_KEYS` = 1.2, 1.5, 2, 4, 10, 25, 50, 75 (n = 10 maps to t10
    itself); values t_n = betainc(alpha_n, beta_n, t10), float for a scalar
    t10, else arrays of t10's shape. Raw Eq. 10 values: no monotonicity
    enforcement here (see :func:`progeny_table`).

    >>> {n: round(v, 3) for n, v in tn(0.2, "limestone").items()}
    {1.2: 0.975, 1.5: 0.904, 2.0: 0.789, 4.0: 0.452, 10.0: 0.2, 25.0: 0.083, 50.0: 0.034, 75.0: 0.017}
    """
    mat = rock_material(material)
    t = np.asarray(check_fraction("t10", t10), dtype=float)
    vals = _tn_arrays(t, mat)
    if np.ndim(t10) == 0 and not isinstance(t10, np.ndarray):
        return {n: float(v) for n, v in vals.items()}
    return vals


def tail_exponent(material) -> float:
    """Exponent m of the tail F = t75 * (75 x)^m below d/75 (see the module docstring).

    m = ln(t50(A) / t75(A)) / ln(75/50) with A = t10_max, after the running-minimum
    enforcement. Table 3 gives:

    >>> [round(tail_exponent(m), 3) for m in ("hs_sandstone", "limestone", "ls_sandstone")]
    [0.966, 0.963, 0.442]
    """
    mat = rock_material(material)
    knots = _knot_values(np.asarray(mat.t10_max, dtype=float), mat)
    t75, t50 = float(knots[0]), float(knots[1])
    if not (t75 > 0.0 and t50 > t75):
        raise ValueError(
            f"material {mat.name!r}: t50 = {t50!r} and t75 = {t75!r} at t10 = A give no positive tail exponent"
        )
    return math.log(t50 / t75) / math.log(75.0 / 50.0)


def _knot_values(t: np.ndarray, mat: Material) -> np.ndarray:
    """F at the knots x = 1/n of KNOT_N (finest first), shape t.shape + (9,), monotone in x."""
    vals = _tn_arrays(t, mat)
    knots = np.stack([vals[n] for n in KNOT_N[:-1]] + [np.ones_like(t)], axis=-1)
    # running minimum from the coarse end (x = 1) down to the fine end
    knots = np.minimum.accumulate(knots[..., ::-1], axis=-1)[..., ::-1]
    return np.clip(knots, 0.0, 1.0)


def progeny_table(t10, material):
    """The interpolation knots of :func:`progeny_passing`.

    Returns ``(size_ratio, passing)``: size_ratio = 1/n for n in :data:`KNOT_N`
    (1/75 ... 1/1.2, 1; ascending) and passing of shape t10.shape + (9,),
    the t_n after the running-minimum enforcement, last column 1.
    """
    mat = rock_material(material)
    t = np.asarray(check_fraction("t10", t10), dtype=float)
    return 1.0 / np.asarray(KNOT_N), _knot_values(t, mat)


def progeny_passing(size_ratio, t10, material):
    """Cumulative mass fraction of the progeny passing size d = size_ratio * d_parent.

    ``size_ratio``: x = d / d_parent (>= 0; x >= 1 gives 1, x = 0 gives 0).
    ``t10``: fineness index as a fraction in [0, 1] (paper Eqs. 9-10); t10 = 0
    means no breakage (F = 0 for x < 1). Interpolates the t_n family linearly
    in ln x between the knots x = 1/n, with a Gaudin-Schuhmann tail
    t75 * (75 x)^m below x = 1/75 (m = :func:`tail_exponent`); see the module
    docstring. Monotone non-decreasing in x and in t10, within [0, 1].
    Broadcasts size_ratio against t10; scalars give a float.
    """
    mat = rock_material(material)
    x = np.asarray(check_finite_nonneg("size_ratio", size_ratio), dtype=float)
    t = np.asarray(check_fraction("t10", t10), dtype=float)
    m_tail = tail_exponent(mat)
    x, t = np.broadcast_arrays(x, t)
    knots = _knot_values(t, mat)  # shape x.shape + (9,)

    with np.errstate(divide="ignore"):
        lx = np.log(x)
    lk = _LOG_X_KNOTS
    idx = np.clip(np.searchsorted(lk, lx, side="right") - 1, 0, len(lk) - 2)
    lo = np.take_along_axis(knots, idx[..., None], axis=-1)[..., 0]
    hi = np.take_along_axis(knots, (idx + 1)[..., None], axis=-1)[..., 0]
    w = (lx - lk[idx]) / (lk[idx + 1] - lk[idx])
    f = lo + np.clip(w, 0.0, 1.0) * (hi - lo)

    fine = x < 1.0 / KNOT_N[0]
    if np.any(fine):
        f = np.where(fine, knots[..., 0] * np.power(np.where(fine, x * KNOT_N[0], 1.0), m_tail), f)
    f = np.where(x >= 1.0, 1.0, f)
    f = np.where((t == 0.0) & (x < 1.0), 0.0, f)
    f = np.clip(f, 0.0, 1.0)
    if np.ndim(size_ratio) == 0 and np.ndim(t10) == 0 and not isinstance(size_ratio, np.ndarray) \
            and not isinstance(t10, np.ndarray):
        return float(f)
    return f


def ultimate_passing(sizes_m, parent_sizes_m, parent_masses_kg, material):
    """The model's ultimate distribution Fu(d): every parent broken once at t10 = A (mass fraction passing d).

    Fu(d) = sum_i m_i F(d / D_i; t10 = A) / sum_i m_i over the initial bodies i (sizes D_i,
    masses m_i), F from :func:`progeny_passing`. It is the finest progeny the breakage model
    gives a parent in one breakage; used as Fu in the relative breakage Br (Einav 2007) it
    bounds the progeny of a single breakage (Br <= 1 for it), unlike a fractal Fu, which the
    model's progeny at t10 = A exceeds near the top sizes: at D/2, 0.99 of a limestone block
    passes, against (1/2)^0.5 = 0.71 for the fractal Fu of dimension 2.5.

    >>> round(float(ultimate_passing([0.5], [1.0], [1.0], "limestone")[0]), 2)
    0.99
    """
    mat = rock_material(material)
    d = np.asarray(check_finite_nonneg("sizes_m", sizes_m), dtype=float)
    dp = np.atleast_1d(np.asarray(parent_sizes_m, dtype=float))
    mp = np.atleast_1d(np.asarray(parent_masses_kg, dtype=float))
    if dp.shape != mp.shape or dp.ndim != 1 or dp.size == 0:
        raise ValueError(f"parent_sizes_m and parent_masses_kg must be 1-D of one length >= 1, got {dp.shape}, {mp.shape}")
    if not (np.all(np.isfinite(dp)) and np.all(dp > 0) and np.all(np.isfinite(mp)) and np.all(mp >= 0) and mp.sum() > 0):
        raise ValueError("parent sizes must be > 0 and parent masses >= 0 with a positive total")
    out = np.zeros(d.shape)
    for di, mi in zip(dp, mp):
        out = out + mi * progeny_passing(d / di, mat.t10_max, mat)
    return out / mp.sum()
