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
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

SIZE_LAWS = ("vogel_peukert", "paper", "power", "tavares")
#: parameters each law needs (all others must be None)
LAW_PARAMETERS = {"vogel_peukert": (), "paper": (), "power": ("gamma",), "tavares": ("d0_m", "phi")}
#: the material field that holds each parameter's per-lithology value
MATERIAL_FIELDS = {"gamma": "size_law_gamma", "d0_m": "size_law_d0_m", "phi": "size_law_phi"}


@dataclass(frozen=True)
class SizeLaw:
    """One size law with its parameters (see the module docstring). Sizes in m."""

    name: str = "vogel_peukert"
    gamma: float | None = None     # "power": exponent of d/dref
    d0_m: float | None = None      # "tavares": size above which the strength stops falling (m)
    phi: float | None = None       # "tavares": exponent below d0

    def __post_init__(self):
        if self.name not in SIZE_LAWS:
            raise ValueError(f"size law must be one of {SIZE_LAWS}, got {self.name!r}")
        for p in LAW_PARAMETERS[self.name]:
            v = getattr(self, p)
            if v is None or isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"size law {self.name!r} needs a finite {p}, got {v!r}")
        if self.name == "power" and not 0.0 <= self.gamma <= 3.0:
            raise ValueError(f"size law 'power': gamma must lie in [0, 3], got {self.gamma!r}")
        if self.name == "tavares":
            if not self.d0_m >= 0.0:
                raise ValueError(f"size law 'tavares': d0_m must be >= 0, got {self.d0_m!r}")
            if not 0.0 < self.phi <= 3.0:
                raise ValueError(f"size law 'tavares': phi must lie in (0, 3], got {self.phi!r}")

    def size_factor(self, d_m, d_ref_m: float):
        """g(d): the factor of S in Eqs. 6 and 9 (1 at d = dref). Broadcasts over d_m."""
        d = np.asarray(d_m, dtype=float)
        r = d / d_ref_m
        if self.name in ("vogel_peukert", "paper"):
            return r
        if self.name == "power":
            return r ** self.gamma
        if self.d0_m == 0.0:
            return np.ones_like(r)
        return (1.0 + (self.d0_m / d_ref_m) ** self.phi) / (1.0 + (self.d0_m / d) ** self.phi)

    def min_energy(self, d_m, d_ref_m: float, e_min_ref_j_per_kg: float):
        """Emin(d) in J/kg (Emin,ref at d = dref). Broadcasts over d_m."""
        if self.name == "paper":
            return e_min_ref_j_per_kg * (np.asarray(d_m, dtype=float) / d_ref_m)
        return e_min_ref_j_per_kg / self.size_factor(d_m, d_ref_m)

    def to_dict(self) -> dict:
        """JSON-ready dict with only the law's own parameters (inverse of :func:`as_size_law`)."""
        return {k: v for k, v in asdict(self).items() if k == "name" or k in LAW_PARAMETERS[self.name]}


def as_size_law(law, material=None) -> SizeLaw:
    """A :class:`SizeLaw` from a SizeLaw, a law name or a dict (e.g. params.json).

    Parameters the law needs and ``law`` does not give come from ``material``
    (``size_law_gamma``, ``size_law_d0_m``, ``size_law_phi``); a missing one raises a
    ValueError naming the law, the parameter and the material.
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
    name = d["name"]
    if name not in SIZE_LAWS:
        raise ValueError(f"size law must be one of {SIZE_LAWS}, got {name!r}")
    unknown = sorted(set(d) - {"name", "gamma", "d0_m", "phi"})
    if unknown:
        raise ValueError(f"unknown size law parameter(s) {unknown} for {name!r}")
    for p in LAW_PARAMETERS[name]:
        if d.get(p) is None:
            v = getattr(material, MATERIAL_FIELDS[p], None) if material is not None else None
            if v is None:
                who = f"material {material.name!r}" if material is not None else "no material given"
                raise ValueError(f"size law {name!r} needs {p} ({MATERIAL_FIELDS[p]}): not given and {who} has none")
            d[p] = float(v)
    return SizeLaw(**{k: (d.get(k) if k == "name" or k in LAW_PARAMETERS[name] else None)
                      for k in ("name", "gamma", "d0_m", "phi")})
