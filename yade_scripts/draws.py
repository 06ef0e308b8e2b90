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

Inside the breakage stream, ``params["draws"]["breakage"]`` (:data:`BREAKAGE_DRAWS`, written only
when it is not the first) says which numbers a body gets (:class:`BreakageDraws`):

* ``"stream"`` (default): every strength, progeny and Laguerre seed in turn from the one stream,
  so once a run makes a different number of fragments (another cut-off, another t10) every later
  draw differs: two runs of a fidelity ladder are paired only up to their first breakage.
* ``"lineage"``: each body carries a key, the rank of its mass among its siblings appended to its
  parent's (the initial bodies: their rank by id), and its strength and its own breakage's draws
  come from generators seeded by that key. The k-th largest piece of a parent gets the same
  strength, and breaks with the same draws, whatever the run did elsewhere: common random
  numbers per piece, for comparing runs beyond the first breakage (docs/convergence.md).
"""
from __future__ import annotations

import numpy as np

DRAW_MODES = ("independent", "paired")
#: where a body's breakage draws come from (module doc; the first is the default)
BREAKAGE_DRAWS = ("stream", "lineage")
#: the words that tell a strength's generator from a replacement's under "lineage"
STRENGTH_WORD, REPLACEMENT_WORD = 0, 1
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


def keyed_generator(base: list, word: int, key) -> np.random.Generator:
    """Generator of ``base`` + [word, len(key), *key]: the length is a word of its own because
    numpy's SeedSequence does not tell [a, b] from [a, b, 0].

    >>> float(keyed_generator([1, 1], 0, (0,)).random()) == float(keyed_generator([1, 1], 0, (0, 0)).random())
    False
    """
    return np.random.default_rng(list(base) + [int(word), len(key)] + [int(k) for k in key])


def sibling_ranks(masses_kg) -> list:
    """Each sibling's rank by mass, largest first (ties: the earlier one first).

    >>> sibling_ranks([2.0, 5.0, 2.0, 9.0])
    [2, 1, 3, 0]
    """
    order = sorted(range(len(masses_kg)), key=lambda k: (-float(masses_kg[k]), k))
    ranks = [0] * len(order)
    for r, k in enumerate(order):
        ranks[k] = r
    return ranks


class BreakageDraws:
    """The numbers of the breakage stream as bodies ask for them (module doc: "stream" or "lineage").

    ``rng``: the run's breakage generator (:func:`run_generator` stream 1), used as it is under
    "stream", so those runs draw exactly what they drew before the option. A body's key lives in
    its registry entry's ``extra["draw_key"]`` (a tuple of ints).

    >>> p = {"seed": 3, "draws": {"mode": "paired", "breakage": "lineage"}}
    >>> d = BreakageDraws(p, run_generator(p, BREAKAGE_STREAM))
    >>> d.strength((0, 1)) == BreakageDraws(p, run_generator(p, BREAKAGE_STREAM)).strength((0, 1))
    True
    >>> d.child_keys((0,), [1.0, 3.0])
    [(0, 1), (0, 0)]
    """

    def __init__(self, params: dict, rng: np.random.Generator):
        mode = (params.get("draws") or {}).get("breakage", BREAKAGE_DRAWS[0])
        if mode not in BREAKAGE_DRAWS:
            raise ValueError(f"params['draws']['breakage'] must be one of {BREAKAGE_DRAWS}, got {mode!r}")
        self.rng = rng
        self.lineage = mode == "lineage"
        self._base = seed_sequence(params, BREAKAGE_STREAM) if self.lineage else None

    def strength(self, key) -> float:
        """The strength u in [0, 1) of the body of ``key``."""
        if not self.lineage:
            return float(self.rng.random())
        return float(keyed_generator(self._base, STRENGTH_WORD, key).random())

    def for_replacement(self, key) -> np.random.Generator:
        """The generator of the breakage of the body of ``key`` (its progeny and Laguerre seeds)."""
        if not self.lineage:
            return self.rng
        return keyed_generator(self._base, REPLACEMENT_WORD, key)

    @staticmethod
    def child_keys(parent_key, masses_kg) -> list:
        """The keys of a parent's fragments, in the order of ``masses_kg``."""
        return [tuple(parent_key) + (r,) for r in sibling_ranks(masses_kg)]

    @staticmethod
    def initial_keys(ids) -> dict:
        """id -> key of the bodies a scene starts with: their rank by id."""
        return {i: (r,) for r, i in enumerate(sorted(ids))}

    def name_initial(self, registry) -> None:
        """Key and strength of every body the scene starts with (in id order)."""
        for i, key in self.initial_keys(registry.ids()).items():
            registry[i].extra["draw_key"] = key
            registry[i].strength = self.strength(key)

    def name_fragments(self, registry, parent_key, ids) -> None:
        """Key and strength of a parent's fragments ``ids`` (drawn in the order given)."""
        keys = self.child_keys(parent_key, [registry[i].mass_kg for i in ids])
        for i, key in zip(ids, keys):
            registry[i].extra["draw_key"] = key
            registry[i].strength = self.strength(key)


def draw_key_of(info) -> tuple:
    """The key of a registry entry (:class:`BreakageDraws`; () for a body made without one)."""
    return tuple(info.extra.get("draw_key", ()))
