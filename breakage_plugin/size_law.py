"""The size law of the breakage criterion: Emin(d) and the size factor g(d) of S in Eqs. 6 and 9.

The paper writes Pb = 1 - exp[-S Ecum g(d)] (Eq. 6) and t10 = A (1 - exp[-S Ecum g(d)])
(Eq. 9) with g(d) = d/dref, and Emin(d) of Eq. 8. How a laboratory particle's strength
carries over to a metre-size block is decided by g(d) and Emin(d) together, so they are one
named choice here (:data:`SIZE_LAWS`), each with its source:

* ``"paper"``: g = d/dref, Emin = Emin,ref d/dref (Eq. 8 as printed).
* ``"vogel_peukert"``: g = d/dref, Emin = Emin,ref dref/d: x Wm,min is a material
  constant (Vogel & Peukert 2003; Shi & Kojovic 2007; LIGGGHTS-PFM ``fix break/particle``).
* ``"power"``: g = (d/dref)^gamma, Emin = Emin,ref (dref/d)^gamma. gamma = 1 is
  Vogel-Peukert, gamma = 0 applies the laboratory values at every size. A power size
  effect of the specific fracture energy follows from Weibull's weakest link
  (sigma_f ~ d^(-3/m), E_m ~ sigma_f^2 / (rho E) ~ d^(-6/m): gamma = 6/m).
* ``"tavares"``: g = (1 + (d0/dref)^phi) / (1 + (d0/d)^phi), Emin = Emin,ref / g. This is
  Tavares & King's size effect of the median specific fracture energy,
  E50(d) = E_inf (1 + (d0/d)^phi) (Tavares & King 1998; Tavares 2007; Ansys Rocky's and
  Altair EDEM's Tavares breakage models), with g = E50(dref) / E50(d): below d0 it follows
  (d/dref)^phi (Vogel-Peukert for phi = 1), above d0 the strength stops falling.

Every law has g(dref) = 1 and Emin(dref) = Emin,ref, so the laboratory values of Table 3
hold at the reference size whatever the law; for the last three, g(d) Emin(d) = Emin,ref,
so a fresh particle's Pb = 1 - exp[-S (g(d) E - Emin,ref)] depends on the size only
through g(d) E. The parameters (gamma, d0, phi) are per lithology in
``data/materials.toml`` (with their provenance) and can be overridden per run.

The laws are one registry (:data:`LAWS`): each is declared once, below, as a :class:`LawKind`
with its parameters (their ranges; each parameter ``p`` is the material field and the spec
field ``size_law_<p>``), its g(d) and Emin(d), and the family the field calibration fits
(``workflows/analysis/field_fit.py``), if any. A new law is one :func:`register` call here
plus its values in ``data/materials.toml``.

>>> law = SizeLaw("tavares", d0_m=0.1, phi=1.0)
>>> round(float(law.size_factor(0.003, 0.003)), 12)        # g(dref) = 1 for every law
1.0
>>> round(float(law.size_factor(1.0, 0.003)), 3)          # (1 + d0/dref) / (1 + d0/d) = 34.33 / 1.1
31.212
>>> round(float(law.size_factor(100.0, 0.003)), 3)        # far above d0: towards 1 + d0/dref = 34.33
34.299
>>> law.to_dict()
{'name': 'tavares', 'd0_m': 0.1, 'phi': 1.0}
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Parameter:
    """One parameter of a size law: its name in params.json, its closed range (``lo_open``: lo excluded)."""

    name: str
    lo: float
    hi: float
    why: str
    lo_open: bool = False

    @property
    def material_field(self) -> str:
        """The field of the lithology (data/materials.toml) and of a spec that holds its value."""
        return "size_law_" + self.name

    def check(self, law: str, value) -> None:
        if value is None or isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"size law {law!r} needs a finite {self.name}, got {value!r}")
        if value < self.lo or (self.lo_open and value == self.lo) or value > self.hi:
            lo = f"({self.lo:g}" if self.lo_open else f"[{self.lo:g}"
            raise ValueError(f"size law {law!r}: {self.name} must lie in {lo}, {self.hi:g}], got {value!r}")


@dataclass(frozen=True)
class FitFamily:
    """The field-scale parameter a law's family is fitted by (rockfrag calibrate-field) and its grid."""

    parameter: str
    grid: tuple
    log_scale: bool
    fixed: dict = field(default_factory=dict)   # the law's other parameters, held at these values


@dataclass(frozen=True)
class LawKind:
    """One size law: g(d) = ``size_factor(law, d, dref)`` and Emin(d) (default Emin,ref / g)."""

    name: str
    parameters: tuple
    size_factor: Callable
    min_energy: Callable | None = None     # (law, d, dref, Emin,ref) -> Emin(d); None: Emin,ref / g(d)
    fit: FitFamily | None = None


LAWS: dict = {}


def register(kind: LawKind) -> LawKind:
    if kind.name in LAWS:
        raise ValueError(f"size law {kind.name!r} is registered twice")
    LAWS[kind.name] = kind
    return kind


def _tavares_factor(law, d, d_ref):
    if law.d0_m == 0.0:
        return np.ones_like(d / d_ref)
    return (1.0 + (law.d0_m / d_ref) ** law.phi) / (1.0 + (law.d0_m / d) ** law.phi)


register(LawKind("vogel_peukert", (), lambda law, d, d_ref: d / d_ref))
register(LawKind("paper", (), lambda law, d, d_ref: d / d_ref,
                 min_energy=lambda law, d, d_ref, e_ref: e_ref * (d / d_ref)))
register(LawKind("power", (Parameter("gamma", 0.0, 3.0, "exponent of d/dref"),),
                 lambda law, d, d_ref: (d / d_ref) ** law.gamma,
                 fit=FitFamily("gamma", tuple(float(x) for x in np.linspace(0.0, 1.2, 61)), False)))
register(LawKind("tavares", (Parameter("d0_m", 0.0, math.inf, "size above which the strength stops falling (m)"),
                             Parameter("phi", 0.0, 3.0, "exponent below d0", lo_open=True)),
                 _tavares_factor,
                 fit=FitFamily("d0_m", tuple(float(x) for x in np.geomspace(3e-3, 3.0, 61)), True, {"phi": 1.0})))

SIZE_LAWS = tuple(LAWS)
#: parameters each law needs (all others must be None)
LAW_PARAMETERS = {k.name: tuple(p.name for p in k.parameters) for k in LAWS.values()}
#: every parameter of every law, in declaration order
PARAMETERS = {p.name: p for k in LAWS.values() for p in k.parameters}
#: the material (and spec) field that holds each parameter's per-lithology value
MATERIAL_FIELDS = {name: p.material_field for name, p in PARAMETERS.items()}


class SizeLaw:
    """One size law with its parameters (see the module docstring), e.g. ``SizeLaw("power", gamma=0.5)``.

    A parameter another law needs may be given as None (ignored); sizes in m.
    """

    __slots__ = ("name", "_values")

    def __init__(self, name: str = "vogel_peukert", **values):
        if name not in LAWS:
            raise ValueError(f"size law must be one of {SIZE_LAWS}, got {name!r}")
        unknown = sorted(k for k, v in values.items() if k not in PARAMETERS or (v is not None and k not in
                                                                                  LAW_PARAMETERS[name]))
        if unknown:
            raise ValueError(f"unknown size law parameter(s) {unknown} for {name!r}")
        for p in LAWS[name].parameters:
            p.check(name, values.get(p.name))
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "_values", tuple((p.name, values[p.name]) for p in LAWS[name].parameters))

    def __getattr__(self, key):
        if key in PARAMETERS:
            return dict(object.__getattribute__(self, "_values")).get(key)
        raise AttributeError(key)

    def __setattr__(self, key, value):
        raise AttributeError("a SizeLaw is frozen")

    def __eq__(self, other):
        return isinstance(other, SizeLaw) and (self.name, self._values) == (other.name, other._values)

    def __hash__(self):
        return hash((self.name, self._values))

    def __repr__(self):
        return f"SizeLaw({self.name!r}" + "".join(f", {k}={v!r}" for k, v in self._values) + ")"

    def size_factor(self, d_m, d_ref_m: float):
        """g(d): the factor of S in Eqs. 6 and 9 (1 at d = dref). Broadcasts over d_m."""
        d = np.asarray(d_m, dtype=float)
        return LAWS[self.name].size_factor(self, d, d_ref_m)

    def min_energy(self, d_m, d_ref_m: float, e_min_ref_j_per_kg: float):
        """Emin(d) in J/kg (Emin,ref at d = dref). Broadcasts over d_m."""
        own = LAWS[self.name].min_energy
        if own is not None:
            return own(self, np.asarray(d_m, dtype=float), d_ref_m, e_min_ref_j_per_kg)
        return e_min_ref_j_per_kg / self.size_factor(d_m, d_ref_m)

    def to_dict(self) -> dict:
        """JSON-ready dict with only the law's own parameters (inverse of :func:`as_size_law`)."""
        return {"name": self.name, **dict(self._values)}


def as_size_law(law, material=None) -> SizeLaw:
    """A :class:`SizeLaw` from a SizeLaw, a law name or a dict (e.g. params.json).

    Parameters the law needs and ``law`` does not give come from ``material`` (its
    ``size_law_<parameter>`` fields); a missing one raises a ValueError naming the law, the
    parameter and the material.
    """
    if isinstance(law, SizeLaw):
        return law
    if isinstance(law, str):
        d = {"name": law}
    elif isinstance(law, dict):
        d = dict(law)
        if "name" not in d:
            raise ValueError(f"a size law dict needs a 'name', got {law!r}")
    else:
        raise ValueError(f"size law must be a name, a dict or a SizeLaw, got {type(law).__name__}")
    name = d.pop("name")
    if name not in LAWS:
        raise ValueError(f"size law must be one of {SIZE_LAWS}, got {name!r}")
    unknown = sorted(set(d) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"unknown size law parameter(s) {unknown} for {name!r}")
    for p in LAW_PARAMETERS[name]:
        if d.get(p) is None:
            v = getattr(material, MATERIAL_FIELDS[p], None) if material is not None else None
            if v is None:
                who = f"material {material.name!r}" if material is not None else "no material given"
                raise ValueError(f"size law {name!r} needs {p} ({MATERIAL_FIELDS[p]}): not given and {who} has none")
            d[p] = float(v)
    return SizeLaw(name, **{p: d[p] for p in LAW_PARAMETERS[name]})
