"""Cumulative mass passing F(d) on a shared log-size grid: initial F0, current Fc, ultimate Fu.

Sizes are equivalent-sphere diameters d_eq = (6 V / pi)^(1/3) (m). The grid runs from the
smallest size ``d_min_m`` (dm) to the largest ``d_max_m`` (dM) of the run, evenly spaced in
log d, as the integrals of the relative breakage (paper Eq. 12, Einav 2007) are taken in
log size.

Conventions (documented in docs/analysis.md):

* F(d) is the mass fraction of material strictly finer than d. A body of exactly dM (the
  unbroken block) therefore carries no area at the right end of the grid, and the integral
  of a single-size F0 at dM is exact on the grid.
* Mass finer than dm (fines, small fragments) counts as passing every size of the grid.
* Fines recorded by size class (``fines.csv``: ``class_upper_m``, ``mass_kg``) are spread
  log-uniformly over their class, from its lower bound to its upper bound (the usual
  interpolation of sieve data). The lower bound of a class is the next smaller class's
  upper bound; the smallest class gets the same size ratio as its neighbour (or a factor 2
  when there is a single class).
* Fu is, by default (``ultimate="hardin"``), the finest distribution the size range holds:
  all mass finer than dm, so Fu = 1 on the whole grid and Bp = Int (1 - F0) d ln d (for a
  single block, ln(dM/dm)). That is Hardin's potential breakage (Hardin 1985, J. Geotech.
  Eng. 111(10): every particle ground below the smallest size of interest), and it is the
  model's true ultimate: repeated breakage at t10 = A, which the model allows (fragments
  break again), drives every size to the fragment cut-off and below. Since no Fc can be
  finer than it, 0 <= Br <= 1 for any run of a single block (any Fc >= F0).
  ``ultimate="model"`` is the breakage model's progeny of one breakage at t10 = A, its
  t_n curve per lithology (``breakage_plugin.ultimate_passing``), mass-weighted over the
  initial bodies: one breakage gives Br <= 1 on average, but a drawn progeny can be finer
  than the curve and re-broken fragments finer still (25 of 100 quick-study runs had
  Br > 1 with it, docs/analysis.md). ``ultimate="fractal"`` gives Fu(d) = (d/dM)^(3 - D_f),
  D_f = 2.5 (Einav 2007; the paper's ultimate distribution), truncated at dm: the mass
  below dm is lumped at dm. The model's progeny at t10 = A is finer than any fractal Fu
  near the top sizes (limestone: F(D/2) = 0.99 against 0.71), so with the fractal Fu a
  single breakage at t10 = A gives Br > 1 (docs/analysis.md, docs/breakage-model.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from breakage_plugin import ultimate_passing

__all__ = ["log_size_grid", "cumulative_passing", "fractal_ultimate", "fines_passing_kg", "fines_class_bounds", "RunDistributions", "run_distributions",
           "DEFAULT_FRACTAL_DIMENSION", "DEFAULT_D_MIN_RATIO", "DEFAULT_N_GRID", "ULTIMATES", "DEFAULT_ULTIMATE"]

#: the ultimate distributions Fu: all finer than dm (Hardin; default), the model's progeny at t10 = A, fractal
ULTIMATES = ("hardin", "model", "fractal")
DEFAULT_ULTIMATE = "hardin"
DEFAULT_FRACTAL_DIMENSION = 2.5
DEFAULT_D_MIN_RATIO = 1e-3
DEFAULT_N_GRID = 2001


def _positive(name, value):
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name}={value!r} must be finite and > 0")
    return v


def log_size_grid(d_min_m: float, d_max_m: float, n: int = DEFAULT_N_GRID) -> np.ndarray:
    """``n`` sizes (m) from ``d_min_m`` to ``d_max_m``, evenly spaced in log d (end points exact)."""
    lo, hi = _positive("d_min_m", d_min_m), _positive("d_max_m", d_max_m)
    if not lo < hi:
        raise ValueError(f"d_min_m={d_min_m!r} must be smaller than d_max_m={d_max_m!r}")
    if int(n) != n or n < 2:
        raise ValueError(f"n={n!r} must be an integer >= 2")
    g = np.geomspace(lo, hi, int(n))
    g[0], g[-1] = lo, hi
    return g


def cumulative_passing(sizes_m, masses_kg, grid_m) -> np.ndarray:
    """F(d) on ``grid_m``: mass fraction of ``masses_kg`` whose size is strictly below d.

    Mass below the grid's first size counts as passing it. Empty input or zero total mass
    raise ``ValueError``.
    """
    s = np.asarray(sizes_m, dtype=float).ravel()
    w = np.asarray(masses_kg, dtype=float).ravel()
    g = np.asarray(grid_m, dtype=float)
    if s.shape != w.shape:
        raise ValueError(f"sizes_m and masses_kg differ in length ({s.size} vs {w.size})")
    if s.size == 0:
        raise ValueError("sizes_m is empty: no mass to distribute")
    if not (np.all(np.isfinite(s)) and np.all(s > 0)):
        raise ValueError(f"sizes_m must be finite and > 0 (got {s[~(np.isfinite(s) & (s > 0))][:3]})")
    if not (np.all(np.isfinite(w)) and np.all(w >= 0)):
        raise ValueError(f"masses_kg must be finite and >= 0 (got {w[~(np.isfinite(w) & (w >= 0))][:3]})")
    total = w.sum()
    if total <= 0:
        raise ValueError("masses_kg sum to zero: no distribution")
    order = np.argsort(s)
    s, cw = s[order], np.cumsum(w[order]) / total
    k = np.searchsorted(s, g, side="left")  # number of sizes strictly below d
    f = np.where(k > 0, cw[np.maximum(k - 1, 0)], 0.0)
    f[0] = cw[np.searchsorted(s, g[0], side="right") - 1] if s[0] <= g[0] else 0.0  # mass <= dm passes dm
    return np.clip(f, 0.0, 1.0)


def fines_class_bounds(class_upper_m) -> np.ndarray:
    """Lower bounds of fines classes given by their upper bounds (see the module docstring)."""
    u = np.asarray(class_upper_m, dtype=float).ravel()
    if u.size == 0:
        return u
    uniq = np.unique(u)
    if uniq.size == 1:
        ratio = 2.0
    else:
        ratio = uniq[1] / uniq[0]
    lower_of = {uniq[0]: uniq[0] / ratio}
    lower_of.update({uniq[k]: uniq[k - 1] for k in range(1, uniq.size)})
    return np.array([lower_of[x] for x in u])


def fines_passing_kg(grid_m, class_upper_m, mass_kg, class_lower_m=None) -> np.ndarray:
    """Mass (kg) of fines finer than each size of ``grid_m``, log-uniform within each class."""
    g = np.asarray(grid_m, dtype=float)
    u = np.asarray(class_upper_m, dtype=float).ravel()
    w = np.asarray(mass_kg, dtype=float).ravel()
    if u.shape != w.shape:
        raise ValueError(f"class_upper_m and mass_kg differ in length ({u.size} vs {w.size})")
    if u.size == 0:
        return np.zeros_like(g)
    if not (np.all(np.isfinite(u)) and np.all(u > 0) and np.all(np.isfinite(w)) and np.all(w >= 0)):
        raise ValueError("fines class_upper_m must be finite and > 0, mass_kg finite and >= 0")
    lo = fines_class_bounds(u) if class_lower_m is None else np.asarray(class_lower_m, dtype=float).ravel()
    if lo.shape != u.shape or not (np.all(lo > 0) and np.all(lo < u)):
        raise ValueError("fines class_lower_m must be > 0 and below class_upper_m")
    frac = np.clip(np.log(g[:, None] / lo[None, :]) / np.log(u / lo)[None, :], 0.0, 1.0)
    return frac @ w


def fractal_ultimate(grid_m, d_max_m: float, fractal_dimension: float = DEFAULT_FRACTAL_DIMENSION) -> np.ndarray:
    """Fractal ultimate distribution Fu(d) = (d / dM)^(3 - D_f) (Einav 2007), clipped to [0, 1]."""
    dM = _positive("d_max_m", d_max_m)
    df = float(fractal_dimension)
    if not (math.isfinite(df) and 0 < df < 3):
        raise ValueError(f"fractal_dimension={fractal_dimension!r} must lie in (0, 3)")
    g = np.asarray(grid_m, dtype=float)
    return np.clip((g / dM) ** (3.0 - df), 0.0, 1.0)


@dataclass(frozen=True)
class RunDistributions:
    """F0, Fc, Fu of one run on the shared grid ``sizes_m`` (all arrays of the same length)."""

    sizes_m: np.ndarray
    F0: np.ndarray
    Fc: np.ndarray
    Fu: np.ndarray
    d_min_m: float
    d_max_m: float
    fractal_dimension: float
    ultimate: str = DEFAULT_ULTIMATE


def run_distributions(fragment_sizes_m, fragment_masses_kg, initial_sizes_m, initial_masses_kg,
                      fines_sizes_m=(), fines_masses_kg=(), d_min_m=None, d_min_ratio=DEFAULT_D_MIN_RATIO,
                      fractal_dimension=DEFAULT_FRACTAL_DIMENSION, n_grid=DEFAULT_N_GRID,
                      fines_lower_m=None, ultimate: str = "fractal", material=None) -> RunDistributions:
    """F0 (initial bodies), Fc (fragments plus fines) and Fu on one log-size grid.

    ``ultimate``: "hardin" (all mass finer than dm: Fu = 1 on the grid), "model" (the
    lithology ``material``'s progeny at t10 = A of every initial body, mass-weighted; needs
    ``material``) or "fractal" (``fractal_dimension``).

    ``fines_sizes_m`` are the upper bounds of the fines classes (``fines_lower_m`` their
    lower bounds, derived from the class list when not given); their mass is spread
    log-uniformly within each class.

    dM is the largest initial (or current) size; dm is ``d_min_m`` if given, otherwise
    ``d_min_ratio * dM`` (default 1e-3, so runs of different block sizes share the same
    relative size range and the same potential breakage for a single-block F0).
    """
    init_s = np.atleast_1d(np.asarray(initial_sizes_m, dtype=float))
    frag_s = np.atleast_1d(np.asarray(fragment_sizes_m, dtype=float))
    fin_s = np.atleast_1d(np.asarray(fines_sizes_m, dtype=float))
    if init_s.size == 0:
        raise ValueError("initial_sizes_m is empty: the initial distribution F0 needs at least one body")
    d_max = float(np.max(np.concatenate([init_s, frag_s]))) if frag_s.size else float(init_s.max())
    if d_min_m is None:
        ratio = _positive("d_min_ratio", d_min_ratio)
        if ratio >= 1:
            raise ValueError(f"d_min_ratio={d_min_ratio!r} must be < 1")
        d_min = ratio * d_max
    else:
        d_min = _positive("d_min_m", d_min_m)
    grid = log_size_grid(d_min, d_max, n_grid)
    # sizes equal to dM up to round-off (d_eq of the same volume computed two ways) are dM
    snap = d_max * (1.0 - 1e-9)
    init_s = np.where(init_s >= snap, d_max, init_s)
    frag_s = np.where(frag_s >= snap, d_max, frag_s)
    F0 = cumulative_passing(init_s, initial_masses_kg, grid)
    frag_w = np.atleast_1d(np.asarray(fragment_masses_kg, dtype=float))
    fin_w = np.atleast_1d(np.asarray(fines_masses_kg, dtype=float))
    if frag_w.shape != frag_s.shape:
        raise ValueError(f"fragment_sizes_m and fragment_masses_kg differ in length ({frag_s.size} vs {frag_w.size})")
    total = float(frag_w.sum() + fin_w.sum())
    if not total > 0:
        raise ValueError("fragments plus fines have no mass: no current distribution Fc")
    frag_pass = cumulative_passing(frag_s, frag_w, grid) * frag_w.sum() if frag_w.sum() > 0 else 0.0
    Fc = np.clip((frag_pass + fines_passing_kg(grid, fin_s, fin_w, fines_lower_m)) / total, 0.0, 1.0)
    if ultimate == "hardin":
        Fu = np.ones_like(grid)          # every mass finer than dm passes every size of the grid
    elif ultimate == "model":
        if material is None:
            raise ValueError("ultimate='model' needs the lithology's material (its t_n curve)")
        Fu = np.clip(ultimate_passing(grid, init_s, initial_masses_kg, material), 0.0, 1.0)
    elif ultimate == "fractal":
        Fu = fractal_ultimate(grid, d_max, fractal_dimension)
    else:
        raise ValueError(f"ultimate must be one of {ULTIMATES}, got {ultimate!r}")
    return RunDistributions(grid, F0, Fc, Fu, d_min, d_max, float(fractal_dimension), ultimate)
