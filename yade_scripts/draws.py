"""The random generators of a run (pure numpy: importable inside YADE and on the host).

A run draws from two streams: 0 for the shapes (block or particle, its orientation) and
1 for breakage (each body's strength, progeny volumes, Laguerre seeds). ``params["draws"]``
(written by ``workflows/scenes.py``) says how the seed sequence is built:

* ``"independent"`` (default): ``[seed, stream, *key]``, ``key`` two 32-bit words hashed
  from the run's case (scene, lithology, size, height or velocity). Two runs that differ in
  D or h draw different numbers even with the same seed, so the points of a grid are
  independent replicates (Weibull and saturation fits assume it). Runs that differ only in
  a fidelity knob or a breakage-model parameter share their draws (common random numbers):
  the accuracy study's paired comparisons and the calibration's parameter scans.
* ``"paired"``: ``[seed, stream]``, every run with one seed draws the same numbers whatever
  its case.

A run given its block's strength (``params["breakage"]["initial_strength"]`` u: the replicates of
a stratified ensemble, ``rockfrag validate``) draws its breakage stream from ``[..., w]`` with
w = floor(u 2^32): the replicates of a block share its shape and its motion up to the first
breakage, but not the progeny, the Laguerre cells or the fragments' strengths, so an ensemble
samples those too. Measured before (commit c886392's ensemble, docs/validation.md): with one
breakage stream per block, a block's replicates broke into the same coarse progeny whatever
their t10 (23 runs of one block at the 7th percentile of the sampler's counts on average).
"""
from __future__ import annotations

import numpy as np

DRAW_MODES = ("independent", "paired")
SHAPE_STREAM = 0
BREAKAGE_STREAM = 1


def seed_sequence(params: dict, stream: int) -> list:
    """The entropy of the run's generator for ``stream`` (list of non-negative ints)."""
    draws = params.get("draws") or {"mode": "paired"}
    mode = draws.get("mode", "paired")
    if mode not in DRAW_MODES:
        raise ValueError(f"params['draws']['mode'] must be one of {DRAW_MODES}, got {mode!r}")
    seq = [int(params["seed"]), int(stream)]
    if mode == "independent":
        key = [int(k) for k in draws.get("key", [])]
        if not key or any(k < 0 for k in key):
            raise ValueError(f"params['draws']['key'] must be non-negative ints for independent draws, got {key!r}")
        seq += key
    if stream == BREAKAGE_STREAM:
        u = (params.get("breakage") or {}).get("initial_strength")
        if u is not None:
            seq.append(int(float(u) * 2.0 ** 32))
    return seq


def run_generator(params: dict, stream: int) -> np.random.Generator:
    """numpy Generator of the run's ``stream`` (0: shapes, 1: breakage)."""
    return np.random.default_rng(seed_sequence(params, stream))
