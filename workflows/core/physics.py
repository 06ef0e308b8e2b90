"""Constants and size measures shared by every host layer (SI units)."""
from __future__ import annotations

import math

import numpy as np

#: gravitational acceleration (m/s^2) of every scene and of the specific impact energy g h
G_M_PER_S2 = 9.81


def d_eq_from_volume(volume_m3):
    """Equivalent-sphere diameter d_eq = (6 V / pi)^(1/3) in metres (array or scalar).

    The size measure of every body and fragment in this project (docs/analysis.md).

    >>> float(d_eq_from_volume(math.pi / 6.0))      # the unit sphere's volume
    1.0
    """
    return np.cbrt(6.0 * np.asarray(volume_m3, dtype=float) / math.pi)
