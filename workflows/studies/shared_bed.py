"""The shared bed of a validation event, bit for bit: the factors that give every block the same bed.

``RockfallSpec`` derives its bed from the block's size D, and settled beds are cached by their
exact parameters, so the blocks of one event share one bed only if D / ratio, D * extent and
D * depth come out bit-identical for every block (:func:`shared_bed_fidelity`); run names are
made from the sizes, so equal sizes are made distinct by an ulp (:func:`distinct_sizes`).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["shared_bed_fidelity", "distinct_sizes"]


def _exact_divisor(d: float, target: float):
    """r with d / r == target exactly in floating point (r ~ d / target), or None."""
    r = d / target
    for _ in range(8):
        q = d / r
        if q == target:
            return r
        r = float(np.nextafter(r, math.inf if q > target else -math.inf))
    return None


def _exact_factor(d: float, target: float):
    """f with d * f == target exactly in floating point (f ~ target / d), or None."""
    f = target / d
    for _ in range(8):
        p = d * f
        if p == target:
            return f
        f = float(np.nextafter(f, math.inf if p < target else -math.inf))
    return None


def shared_bed_fidelity(d: float, bed_d_m: float, extent_m: float, depth_m: float, base_depth_m: float = 0.0) -> tuple:
    """(block size, bed_size_ratio, bed_extent_factor, bed_depth_factor, bed_base_depth_factor) giving
    exactly the shared bed (its coarser base ``base_depth_m`` deep; 0: none).

    RockfallSpec derives its bed from D (d_bed = D / ratio, side = D * factor, ...),
    and beds are cached by the exact values: the factors are chosen so the
    products are bit-identical for every block, nudging D by a few ulps
    (relative 1e-14) where no factor gives an exact product.
    """
    cand = d
    for k in range(400):
        r = _exact_divisor(cand, bed_d_m)
        fe = _exact_factor(cand, extent_m)
        fd = _exact_factor(cand, depth_m)
        fb = _exact_factor(cand, base_depth_m) if base_depth_m else 0.0
        if r is not None and fe is not None and fd is not None and fb is not None:
            return cand, r, fe, fd, fb
        cand = float(np.nextafter(cand, math.inf))
    raise ValueError(f"no exact shared-bed factors for block_size_m={d!r}")


def distinct_sizes(d: np.ndarray) -> np.ndarray:
    """Block sizes made distinct (equal ones nudged by one ulp each): run names must differ."""
    out = np.array(d, dtype=float)
    seen = set()
    start = {}   # value -> where its search for a free size resumes (every size below is taken): linear, not O(n^2)
    for i, v0 in enumerate(out):
        v = start.get(v0, v0)
        while v in seen:
            v = float(np.nextafter(v, math.inf))
        out[i] = v
        seen.add(v)
        start[v0] = v
    return out
