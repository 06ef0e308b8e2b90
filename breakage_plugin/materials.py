"""Lithology parameters from ``data/materials.toml`` (the paper's Tables 2 and 3).

Standard library (and numpy through the size laws): runs on Debian's Python inside YADE and on the host.
The table is found at ``$ROCKFRAG_DATA/materials.toml`` if that variable is set,
else at ``<repository>/data/materials.toml`` (the package is installed editable).
"""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import asdict, dataclass, field, make_dataclass
from pathlib import Path

from .size_law import MATERIAL_FIELDS

#: the n of the t_n family tabulated in Table 3 (fraction passing d_parent / n)
TN_SIZES = (1.2, 1.5, 2.0, 4.0, 25.0, 50.0, 75.0)


def data_dir() -> Path:
    """Directory holding the project's data tables."""
    env = os.environ.get("ROCKFRAG_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1] / "data"


@dataclass(frozen=True)
class _MaterialTable:
    """The fields of a lithology before the size laws' (see :class:`Material`)."""

    name: str
    kind: str
    label: str
    young_pa: float
    poisson: float
    density_kg_per_m3: float
    friction_static: float
    restitution: float
    d_ref_m: float | None = None
    e_min_ref_j_per_kg: float | None = None
    selection_s_kg_per_j: float | None = None
    t10_max: float | None = None
    tn_alpha_beta: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready dict (tn keys as strings), inverse of :meth:`from_dict`."""
        d = asdict(self)
        d["tn_alpha_beta"] = {repr(float(n)): list(ab) for n, ab in self.tn_alpha_beta.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Material":
        d = dict(d)
        d["tn_alpha_beta"] = {float(n): (float(a), float(b)) for n, (a, b) in d.get("tn_alpha_beta", {}).items()}
        return cls(**d)


_MATERIAL_DOC = """One lithology (or the steel impactor). SI units throughout.

    Breakage fields (d_ref_m ... tn_alpha_beta) are None for the impactor; ``tn_alpha_beta``
    maps n -> (alpha_n, beta_n) of paper Eq. 10. Then one field ``size_law_<p>`` per parameter p
    of the size laws (the registry of ``size_law.py`` declares them: gamma of "power", d0_m and
    phi of "tavares"), None when the lithology has no value; ``provenance`` maps a field name to
    where its value comes from (command, date, interval), as written in ``data/materials.toml``.
    """
Material = make_dataclass(
    "Material", [(f, float | None, field(default=None)) for f in MATERIAL_FIELDS.values()]
    + [("provenance", dict, field(default_factory=dict))],
    bases=(_MaterialTable,), frozen=True,
    namespace={"__module__": __name__, "__doc__": _MATERIAL_DOC})


_TABLES: dict = {}  # (path, mtime_ns, size) -> parsed table: a sweep loads materials per point


def _read_table(path: Path | None = None) -> dict:
    path = Path(path) if path is not None else data_dir() / "materials.toml"
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _TABLES:
        with open(path, "rb") as fh:
            _TABLES[key] = tomllib.load(fh)
    return _TABLES[key]


def known_materials(kind: str | None = "rock", path: Path | None = None) -> list[str]:
    """Names in the table, of the given kind ("rock", "impactor", or None for all)."""
    table = _read_table(path)
    return sorted(k for k, v in table.items() if kind is None or v.get("kind") == kind)


def load_material(name: str, path: Path | None = None) -> Material:
    """The parameters of lithology ``name`` from ``data/materials.toml``.

    Raises ValueError listing the known names for an unknown one.
    """
    table = _read_table(path)
    if name not in table:
        raise ValueError(
            f"unknown material {name!r}; known: {', '.join(sorted(table))}"
        )
    entry = dict(table[name])
    entry["tn_alpha_beta"] = {
        float(n): (float(ab[0]), float(ab[1])) for n, ab in entry.get("tn_alpha_beta", {}).items()
    }
    mat = Material(name=name, **entry)
    _validate(mat)
    return mat


def as_material(material) -> Material:
    """Accept a Material, a name, or a dict (e.g. from params.json)."""
    if isinstance(material, Material):
        return material
    if isinstance(material, str):
        return load_material(material)
    if isinstance(material, dict):
        return Material.from_dict(material)
    raise ValueError(f"material must be a Material, a name or a dict, got {type(material).__name__}")


def _validate(m: Material) -> None:
    for key in ("young_pa", "density_kg_per_m3"):
        v = getattr(m, key)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"material {m.name!r}: {key} must be a positive number, got {v!r}")
    if m.kind == "rock":
        for key in ("d_ref_m", "e_min_ref_j_per_kg", "selection_s_kg_per_j", "t10_max"):
            v = getattr(m, key)
            if v is None or not math.isfinite(v) or v <= 0:
                raise ValueError(f"material {m.name!r}: {key} must be a positive number, got {v!r}")
        missing = [n for n in TN_SIZES if n not in m.tn_alpha_beta]
        if missing:
            raise ValueError(f"material {m.name!r}: tn_alpha_beta lacks n = {missing}")
        for key in MATERIAL_FIELDS.values():
            v = getattr(m, key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                                  or not math.isfinite(v) or v < 0):
                raise ValueError(f"material {m.name!r}: {key} must be a number >= 0, got {v!r}")
