"""Shared argument checks for the breakage model.

Every check raises ``ValueError`` whose message names the argument and the
offending value (for an array: the first bad element and its index), e.g.
``d_m must be finite and > 0, got -0.1 (at index 3)``.

Each helper returns the input as a float (scalar in) or a float ndarray
(array-like in), so callers can write ``d = check_positive("d_m", d_m)``.
Pure numpy: runs on Debian's numpy 1.24 and on current releases.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = [
    "as_float_array",
    "check_finite",
    "check_finite_nonneg",
    "check_positive",
    "check_fraction",
    "check_in_range",
    "check_int_at_least",
    "check_rng",
]


def as_float_array(name: str, value) -> np.ndarray:
    """``value`` as a float ndarray; ValueError naming ``name`` if it is not numeric."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number or an array of numbers, got {value!r}") from exc
    return arr


def _fail(name: str, arr: np.ndarray, bad: np.ndarray, what: str):
    if arr.ndim == 0:
        raise ValueError(f"{name} must be {what}, got {arr.item()!r}")
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    where = idx[0] if len(idx) == 1 else idx
    raise ValueError(f"{name} must be {what}, got {arr[idx].item()!r} (at index {where})")


def _ret(value, arr: np.ndarray):
    """A float for scalar input, the float array otherwise."""
    if arr.ndim == 0 and not isinstance(value, np.ndarray):
        return float(arr)
    return arr


def check_finite(name: str, value):
    """Finite (not NaN, not +-inf)."""
    arr = as_float_array(name, value)
    bad = ~np.isfinite(arr)
    if bad.any():
        _fail(name, arr, bad, "finite")
    return _ret(value, arr)


def check_finite_nonneg(name: str, value):
    """Finite and >= 0 (energies, damage, sizes that may be zero)."""
    arr = as_float_array(name, value)
    bad = ~(np.isfinite(arr) & (arr >= 0.0))
    if bad.any():
        _fail(name, arr, bad, "finite and >= 0")
    return _ret(value, arr)


def check_positive(name: str, value):
    """Finite and > 0 (sizes, volumes)."""
    arr = as_float_array(name, value)
    bad = ~(np.isfinite(arr) & (arr > 0.0))
    if bad.any():
        _fail(name, arr, bad, "finite and > 0")
    return _ret(value, arr)


def check_in_range(name: str, value, lo: float, hi: float):
    """Finite and lo <= value <= hi."""
    arr = as_float_array(name, value)
    bad = ~(np.isfinite(arr) & (arr >= lo) & (arr <= hi))
    if bad.any():
        _fail(name, arr, bad, f"finite and in [{lo:g}, {hi:g}]")
    return _ret(value, arr)


def check_fraction(name: str, value):
    """A fraction in [0, 1] (t10, mass fractions)."""
    return check_in_range(name, value, 0.0, 1.0)


def check_int_at_least(name: str, value, minimum: int) -> int:
    """An integer (not bool) >= minimum, e.g. a number of fragments."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if not (isinstance(value, numbers.Real) and math.isfinite(value) and float(value).is_integer()):
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_rng(name: str, value) -> np.random.Generator:
    """A ``numpy.random.Generator`` (no global state, so runs are reproducible)."""
    if not isinstance(value, np.random.Generator):
        raise ValueError(
            f"{name} must be a numpy.random.Generator (e.g. numpy.random.default_rng(seed)), got {value!r}"
        )
    return value
