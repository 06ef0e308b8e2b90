"""A small TOML writer for sweep-shaped dicts (tables of scalars and lists, ``[[override]]``).

``sweepfile.sweep_from_dict`` writes a dict as a sweep file and parses it, so a sweep built
in code is checked like a file.
"""
from __future__ import annotations

import json
import math


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"cannot write {v!r} to TOML")


def dumps_toml(d: dict) -> str:
    """A small TOML writer for sweep-shaped dicts (tables of scalars/lists, [[override]])."""
    lines = []
    for section in ("sweep", "grid", "replicates", "fidelity"):
        if section in d:
            lines.append(f"[{section}]")
            for k, v in d[section].items():
                lines.append(f"{k} = {_toml_value(v)}")
            lines.append("")
    for o in d.get("override", []):
        lines.append("[[override]]")
        for k, v in o.items():
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)
