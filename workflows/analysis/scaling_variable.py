"""Does Br follow l = h/D (the paper) or h alone? The exponent kappa of x = h D^kappa.

The paper scales relative breakage with l = h/D, Br = a (1 - exp(-b l)). With the block size D
left free in the scaling variable, x = h D^kappa,

    Br = a (1 - exp(-b h D^kappa))

kappa = -1 is the paper's l, kappa = 0 says D does not matter (Br follows h, the specific impact
energy g h), kappa > 0 says larger blocks break more at the same h. a, b and kappa are fitted
by least squares per lithology (runs with at least two block sizes); the 95 % interval of kappa
is the percentile bootstrap over runs (the resample's fit, as every fit of fits.json). The
verdict says which of -1 and 0 the interval holds. Beside it, the same law with kappa fixed at
-1 and at 0 and their R^2, so the reader sees how much better one scaling explains the runs.

What the model itself predicts (:func:`size_law_kappa`): Pb depends on the specific energy only
through g(d) E (breakage_plugin/size_law.py: S g(d) (E - Emin,ref / g(d)) for ``tavares``), and a
block's loading work per unit mass at a given h does not depend on D on a bed scaled with D
(geometric similarity; measured on the quick study's unbroken pairs). Then Br follows h g(D), and
kappa is the log-slope of g over the study's block sizes: about 0 where the law's d0 is far below
D, up to phi where it is far above.

>>> import numpy as np
>>> h = np.repeat([2.0, 6.0, 20.0, 60.0, 200.0], 4); D = np.tile([0.5, 1.0, 2.0, 4.0], 5)
>>> r = fit_scaling_exponent(h, D, 0.5 * (1 - np.exp(-0.05 * h / D)), n_boot=50)
>>> round(r["kappa"]["value"], 3), r["verdict"]
(-1.0, 'l')
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.optimize import curve_fit

from .fits import _bootstrap, _percentile_ci, _r2

__all__ = ["fit_scaling_exponent", "saturation_hd", "size_law_kappa", "KAPPA_BOUNDS"]

#: range kappa is searched in (a larger |kappa| makes D dominate h by decades)
KAPPA_BOUNDS = (-4.0, 4.0)


def saturation_hd(hd, a, b, kappa):
    """Br = a (1 - exp(-b h D^kappa)) with hd = (h, D)."""
    h, D = hd
    return a * -np.expm1(-b * np.asarray(h, dtype=float) * np.asarray(D, dtype=float) ** kappa)


def _fit(h, D, y, p0, kappa=None):
    """(a, b, kappa) of the least-squares fit (kappa held at ``kappa`` when given)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if kappa is None:
            p, _ = curve_fit(saturation_hd, (h, D), y, p0=p0, maxfev=20000,
                             bounds=([0.0, 0.0, KAPPA_BOUNDS[0]], [np.inf, np.inf, KAPPA_BOUNDS[1]]))
            return p
        f = lambda hd, a, b: saturation_hd(hd, a, b, kappa)   # noqa: E731
        p, _ = curve_fit(f, (h, D), y, p0=p0[:2], maxfev=20000, bounds=([0.0, 0.0], [np.inf, np.inf]))
        return np.append(p, kappa)


def _start(h, D, y, kappa):
    """Starting values: a the largest Br, b the inverse median of x."""
    x = h * D ** kappa
    return [max(float(y.max()), 1e-6), 1.0 / float(np.median(x[x > 0])), kappa]


def fit_scaling_exponent(h_m, D_m, br, n_boot: int = 500, seed: int = 0) -> dict:
    """kappa with its 95 % interval, R^2 of the free fit and of kappa = -1 (l) and 0 (h), the verdict
    (module docstring). Raises ValueError when the runs cannot determine kappa."""
    h, D, y = (np.asarray(v, dtype=float).ravel() for v in (h_m, D_m, br))
    if not (h.shape == D.shape == y.shape):
        raise ValueError(f"h, D and Br differ in length ({h.size}, {D.size}, {y.size})")
    if not np.all(np.isfinite(np.concatenate([h, D, y]))) or np.any(h <= 0) or np.any(D <= 0):
        raise ValueError("h and D must be positive and every value finite")
    if np.unique(D).size < 2:
        raise ValueError(f"one block size only ({float(D[0])!r} m): kappa is not determined")
    if np.unique(h).size < 2 or np.all(y == 0) or y.size < 4:
        raise ValueError("too few distinct heights, or no breakage: nothing to fit")
    fixed = {}
    for name, k in (("l", -1.0), ("h", 0.0)):
        p = _fit(h, D, y, _start(h, D, y, k), kappa=k)
        fixed[name] = {"kappa": k, "a": float(p[0]), "b": float(p[1]), "r2": _r2(y, saturation_hd((h, D), *p))}
    # the free fit from the better of the two fixed ones (least squares in kappa can have two basins)
    starts = [[fixed[n]["a"], fixed[n]["b"], fixed[n]["kappa"]] for n in ("l", "h")]
    fits = [_fit(h, D, y, s) for s in starts]
    best = min(fits, key=lambda p: float(np.sum((y - saturation_hd((h, D), *p)) ** 2)))

    def refit(idx):
        hi, Di, yi = h[idx], D[idx], y[idx]
        if np.unique(Di).size < 2 or np.unique(hi).size < 2 or np.all(yi == 0):
            return None
        return _fit(hi, Di, yi, best)

    boot, n_ok = _bootstrap(h.size, refit, n_boot, seed) if n_boot else (np.zeros((0, 3)), 0)
    ci = _percentile_ci(boot, n_boot) if n_boot else None
    lo, hi_ = (float(ci[0][2]), float(ci[1][2])) if ci is not None else (math.nan, math.nan)
    tol = 1e-6                                      # an exact law gives an interval of zero width
    holds = {name: bool(lo - tol <= k <= hi_ + tol) for name, k in (("l", -1.0), ("h", 0.0))}
    verdict = ("undetermined" if ci is None else "l" if holds["l"] and not holds["h"]
               else "h" if holds["h"] and not holds["l"] else "both" if all(holds.values()) else "neither")
    return {"ok": True, "model": "Br = a (1 - exp(-b h D^kappa))", "n": int(h.size),
            "kappa": {"value": float(best[2]), "ci95": [lo, hi_]}, "a": float(best[0]), "b": float(best[1]),
            "r2": _r2(y, saturation_hd((h, D), *best)), "fixed": fixed, "interval_holds": holds,
            "verdict": verdict,
            "interval_method": f"bootstrap over runs: {n_boot} resamples, percentile; {n_ok} refits succeeded"}


def size_law_kappa(D_m, size_factor) -> float:
    """The kappa the size law predicts: the least-squares slope of ln g(D) against ln D over the runs'
    block sizes (module docstring); NaN with fewer than two sizes or no finite g.

    >>> round(size_law_kappa([0.5, 1.0], [1 / (1 + 0.475 / 0.5), 1 / (1 + 0.475 / 1.0)]), 3)   # tavares, d0 0.475 m
    0.403
    """
    D, g = (np.asarray(v, dtype=float).ravel() for v in (D_m, size_factor))
    ok = np.isfinite(D) & np.isfinite(g) & (D > 0) & (g > 0)
    if np.unique(D[ok]).size < 2:
        return math.nan
    return float(np.polyfit(np.log(D[ok]), np.log(g[ok]), 1)[0])
