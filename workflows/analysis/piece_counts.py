"""Pieces at or above a detection volume, counted like the field: bodies and fines alike.

A simulated block leaves rock bodies (fragments above the minimum simulated size) and
fines: mass below that size, recorded per size class (class j holds sizes in
(upper_j / ratio, upper_j], ratio 2, from the same progeny curve). The field counted every
block it found at or above its smallest measured volume, whatever its origin, so the
simulated count is

    N(>= v_min) = #bodies with V >= v_min + sum over fines classes of their pieces >= v_min.

Within a fines class the mass is taken uniform in ln d (the progeny curve is linear in
ln d between its knots, and the sampler draws fragments with that density), and every
piece of size d has the volume pi/6 d^3. A class of volume V between sizes a and b then
holds (V / ln(b/a)) * (6/pi) * (d_lo^-3 - b^-3) / 3 pieces larger than d_lo (d_lo =
max(a, d_min)): an expectation, not an integer.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.physics import d_eq_from_volume

__all__ = ["fines_pieces_at_least", "pieces_at_least", "largest_piece_m3"]


def fines_pieces_at_least(class_upper_m, class_volume_m3, v_min_m3: float, class_ratio: float = 2.0) -> float:
    """Expected number of fines pieces of volume >= ``v_min_m3`` (module docstring)."""
    up = np.asarray(class_upper_m, dtype=float)
    vol = np.asarray(class_volume_m3, dtype=float)
    if up.shape != vol.shape:
        raise ValueError(f"class_upper_m and class_volume_m3 differ in shape: {up.shape} vs {vol.shape}")
    if not (v_min_m3 > 0 and math.isfinite(v_min_m3)):
        raise ValueError(f"v_min_m3 must be finite and > 0, got {v_min_m3!r}")
    if not class_ratio > 1:
        raise ValueError(f"class_ratio must be > 1, got {class_ratio!r}")
    if up.size == 0:
        return 0.0
    d_min = float(d_eq_from_volume(v_min_m3))
    lo = up / class_ratio
    d_lo = np.maximum(lo, d_min)
    n = vol / math.log(class_ratio) * (6.0 / math.pi) * (d_lo ** -3.0 - up ** -3.0) / 3.0
    return float(np.sum(np.where(up > d_min, n, 0.0)))


def pieces_at_least(body_volumes_m3, class_upper_m, class_volume_m3, v_min_m3: float,
                    class_ratio: float = 2.0) -> float:
    """Bodies of volume >= ``v_min_m3`` plus the fines pieces at or above it."""
    bodies = np.asarray(body_volumes_m3, dtype=float)
    return float(np.count_nonzero(bodies >= v_min_m3)) + fines_pieces_at_least(
        class_upper_m, class_volume_m3, v_min_m3, class_ratio)


def largest_piece_m3(body_volumes_m3, class_upper_m=(), class_volume_m3=()) -> float:
    """The largest body, or, with no body, the volume of the top size of the coarsest non-empty fines class."""
    bodies = np.asarray(body_volumes_m3, dtype=float)
    if bodies.size:
        return float(bodies.max())
    up = np.asarray(class_upper_m, dtype=float)
    vol = np.asarray(class_volume_m3, dtype=float)
    full = up[vol > 0]
    return float(math.pi / 6.0 * full.max() ** 3) if full.size else math.nan
