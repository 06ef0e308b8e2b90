"""Relative breakage Br, potential breakage Bp, normalised index eta, length ratio l.

Paper Eq. 12 (Einav 2007):

    Br = Int_{dm}^{dM} (Fc - F0) d ln d  /  Int_{dm}^{dM} (Fu - F0) d ln d

with F0, Fc, Fu cumulative mass fractions passing on one size grid; the denominator is the
potential breakage Bp. Integrals are trapezoids in ln d (``scipy.integrate.trapezoid``).
Bp depends on the size range: for a single-size F0 at dM and a fractal
Fu = (d/dM)^(3 - D_f), Bp = [1 - (dm/dM)^(3 - D_f)] / (3 - D_f), so the choice of dm must be
stated with any Bp or eta.

Normalised breakage index (paper, text before Eq. 13): eta = Br / [1 - exp(-Bp)].
Length ratio: l = h / D.

>>> d = np.geomspace(1e-3, 1.0, 2001)         # dm = 1 mm to dM = 1 m
>>> F0 = (d >= 1.0).astype(float)              # one block of 1 m
>>> Fu = np.ones_like(d)                       # Hardin's Fu: everything finer than dm
>>> relative_breakage(d, F0, F0, Fu), relative_breakage(d, F0, Fu, Fu)   # unbroken, ground to Fu
(0.0, 1.0)
>>> round(normalised_breakage_index(0.25, 6.9078), 4)   # Bp = ln(dM/dm) = 6.9078: eta = Br / (1 - 1e-3)
0.2503
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import trapezoid

from ..core.physics import G_M_PER_S2

__all__ = ["relative_breakage", "potential_breakage", "normalised_breakage_index", "eta", "length_ratio",
           "specific_impact_energy_j_per_kg"]


def _check(sizes_m, **curves):
    d = np.asarray(sizes_m, dtype=float)
    if d.ndim != 1 or d.size < 2:
        raise ValueError(f"sizes_m must be a 1-D array of at least 2 sizes (shape {d.shape})")
    if not (np.all(np.isfinite(d)) and np.all(d > 0)):
        raise ValueError("sizes_m must be finite and > 0")
    if not np.all(np.diff(d) > 0):
        raise ValueError("sizes_m must be strictly increasing")
    out = []
    for name, c in curves.items():
        a = np.asarray(c, dtype=float)
        if a.shape != d.shape:
            raise ValueError(f"{name} has shape {a.shape}, sizes_m has {d.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} holds NaN or infinite values")
        if a.min() < -1e-12 or a.max() > 1 + 1e-12:
            raise ValueError(f"{name} must be a cumulative fraction in [0, 1] (range {a.min()!r}..{a.max()!r})")
        out.append(a)
    return np.log(d), out


def potential_breakage(sizes_m, F0, Fu) -> float:
    """Bp = Int (Fu - F0) d ln d over the grid ``sizes_m`` (paper Eq. 12, denominator)."""
    x, (f0, fu) = _check(sizes_m, F0=F0, Fu=Fu)
    return float(trapezoid(fu - f0, x))


def relative_breakage(sizes_m, F0, Fc, Fu) -> float:
    """Einav's relative breakage Br (paper Eq. 12) on a shared size grid, in log size.

    Raises ``ValueError`` when Bp <= 0 (Fu not finer than F0: Br undefined).
    """
    x, (f0, fc, fu) = _check(sizes_m, F0=F0, Fc=Fc, Fu=Fu)
    bp = float(trapezoid(fu - f0, x))
    if not bp > 0:
        raise ValueError(f"potential breakage Bp={bp!r} <= 0: Fu is not finer than F0, Br is undefined")
    return float(trapezoid(fc - f0, x)) / bp


def normalised_breakage_index(br, bp):
    """eta = Br / [1 - exp(-Bp)] (the paper's normalised breakage index, Eq. 13's left side)."""
    br = np.asarray(br, dtype=float)
    bp = np.asarray(bp, dtype=float)
    if np.any(~np.isfinite(bp)) or np.any(bp <= 0):
        raise ValueError(f"bp={bp!r} must be finite and > 0")
    out = br / (-np.expm1(-bp))
    return float(out) if out.ndim == 0 else out


eta = normalised_breakage_index


def length_ratio(h_m, d_m):
    """l = h / D (paper: the length ratio), both in metres; D > 0, h >= 0."""
    h = np.asarray(h_m, dtype=float)
    d = np.asarray(d_m, dtype=float)
    if np.any(~np.isfinite(d)) or np.any(d <= 0):
        raise ValueError(f"d_m={d_m!r} must be finite and > 0")
    if np.any(~np.isfinite(h)) or np.any(h < 0):
        raise ValueError(f"h_m={h_m!r} must be finite and >= 0")
    out = h / d
    return float(out) if out.ndim == 0 else out


def specific_impact_energy_j_per_kg(h_m, g_m_per_s2: float = G_M_PER_S2):
    """Specific impact energy of a free fall from ``h_m``: g h (J/kg)."""
    h = np.asarray(h_m, dtype=float)
    if np.any(~np.isfinite(h)) or np.any(h < 0):
        raise ValueError(f"h_m={h_m!r} must be finite and >= 0")
    out = g_m_per_s2 * h
    return float(out) if out.ndim == 0 else out

