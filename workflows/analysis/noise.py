"""The seed-noise band of a fidelity ladder: when is a knob's error within the noise of the model?

The model is stochastic (block shape and breakage draws follow the seed); a difference
of two means is judged against the spread over the reference seeds (docs/accuracy.md).
"""
from __future__ import annotations

import math

#: smallest noise floor used in the decision (a Br spread of exactly 0 would accept nothing)
MIN_NOISE_BR = 0.005
#: a value is within the noise when |mean Br - mean Br(finest)| <= NOISE_Z x sigma x sqrt(1/n + 1/n_finest):
#: the two-sided 95% band of a difference of two means of n and n_finest seeds, sigma the std of Br over
#: the reference seeds (at least MIN_NOISE_BR). With one seed at each value the band is 2.8 sigma.
NOISE_Z = 1.96


def noise_band(sigma: float, n: int, n_finest: int, min_sigma: float = MIN_NOISE_BR) -> float:
    """Half-width of the 95% band of mean(value) - mean(finest) under seed noise alone (sigma: the
    std over the reference seeds, at least ``min_sigma``)."""
    sigma = max(sigma if sigma == sigma else 0.0, min_sigma)
    if n < 1 or n_finest < 1:
        return float("nan")
    return NOISE_Z * sigma * math.sqrt(1.0 / n + 1.0 / n_finest)
