"""A run's identity: the hash of every parameter of its spec, and its human-readable name.

signac's rule: a run is identified by the hash of its sorted parameters (defaults included),
so changed fidelity gives a new run directory. The name reads the scene kind, lithology, grid
axes and seed and ends in that hash (``rockfall_limestone_D0.5_h10_s1_3fa9c2d1``).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json

from . import kind as kinds
from .spec_base import DEFAULT_ENGINE

#: length of the parameter hash in run names (hex digits)
HASH_LEN = 8


def _canonical(obj):
    """JSON-ready, order-independent form for hashing (numbers as floats, tuples as lists)."""
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (int, float)):
        return float(obj)
    if dataclasses.is_dataclass(obj):
        return _canonical(dataclasses.asdict(obj))
    if hasattr(obj, "item"):  # numpy scalar
        return _canonical(obj.item())
    return str(obj)


#: fields added after run names were first made: left out of the identity while at their
#: default, so the names of the runs made before them (and the results that cite them) still hold
LATER_FIELDS = {"engine": DEFAULT_ENGINE, "bed_tiles": 1, "bed_base_depth_factor": 0.0, "bed_base_grain_factor": 2.0,
                "fragment_release": "parent", "end_rest_rule": "contact",
                "breakage_draws": "stream"}


def spec_identity(spec) -> dict:
    """Every input parameter of a spec (defaults included, but :data:`LATER_FIELDS` at theirs), the basis of its hash."""
    params = dataclasses.asdict(spec)
    params.update(getattr(spec, "identity_overrides", dict)())   # a None default stands for what it resolves to
    for name, default in LATER_FIELDS.items():
        if params.get(name) == default:
            del params[name]
    return {"scene": spec.kind, "params": _canonical(params)}


def params_hash(identity: dict) -> str:
    """Short sha256 of the canonical JSON of ``identity``."""
    blob = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:HASH_LEN]


def _num(x: float) -> str:
    return f"{float(x):g}"


def run_name(kind: str, lithology: str, axes: dict, seed: int, phash: str) -> str:
    """``<prefix>_<lithology>_<letter><value>..._s<seed>_<hash>`` with the kind's prefix and axis letters.

    >>> from workflows.scene.kinds import rockfall
    >>> run_name(rockfall.NAME, "limestone", {"block_size_m": 0.5, "height_m": 10.0}, 1, "3fa9c2d1")
    'rockfall_limestone_D0.5_h10_s1_3fa9c2d1'
    """
    k = kinds.get(kind)
    bits = [k.name_prefix, lithology] + [k.axis_letters[a] + _num(axes[a]) for a in k.axes]
    return "_".join(bits + [f"s{int(seed)}", phash])


def name_and_hash(spec) -> tuple[str, str]:
    """(run name, parameter hash) of a spec."""
    phash = params_hash(spec_identity(spec))
    axes = {a: getattr(spec, a) for a in kinds.get(spec.kind).axes}
    return run_name(spec.kind, spec.lithology, axes, spec.seed, phash), phash
