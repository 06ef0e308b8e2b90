"""Metadata of the rock bodies of a scene, shared inside YADE by the scene builder,
the breakage callback and the output writers (YADE bodies carry no free-form fields).

Pure Python: no yade import, so it is importable and testable anywhere.
Conventions: sizes are equivalent-sphere diameters d_eq = (6 V / pi)^(1/3) in metres;
``parent_id`` is -1 for an original body; ``generation`` counts breakages (0 = original).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


def d_eq_from_volume(volume_m3: float) -> float:
    """Equivalent-sphere diameter (m) of a body of volume ``volume_m3``."""
    return (6.0 * volume_m3 / math.pi) ** (1.0 / 3.0)


@dataclass
class RockInfo:
    body_id: int
    lithology: str
    volume_m3: float
    density_kg_per_m3: float
    parent_id: int = -1
    generation: int = 0
    representation: str = "polyhedron"  # "sphere" or "clump" (extra["members"]: ids of its contact spheres)
    e_damage_j_per_kg: float = 0.0      # E'cum of paper Eq. 7 (damage carried between events)
    strength: float = float("nan")      # drawn once when the body is created: it breaks when Pb(Ecum) reaches it
    extra: dict = field(default_factory=dict)

    @property
    def mass_kg(self) -> float:
        return self.volume_m3 * self.density_kg_per_m3

    @property
    def d_eq_m(self) -> float:
        return d_eq_from_volume(self.volume_m3)


class RockRegistry:
    """id -> RockInfo for every rock body alive in the scene (bed particles are not rock bodies)."""

    def __init__(self):
        self._bodies: dict[int, RockInfo] = {}
        #: per-scene cache of quantities of the bodies that are not rocks (bed, ball, anvil: they
        #: never change within a run), e.g. their time-step term (yade_scripts/timestep.py)
        self.static: dict = {}

    def add(self, info: RockInfo) -> RockInfo:
        if info.body_id in self._bodies:
            raise ValueError(f"body_id {info.body_id} already registered")
        self._bodies[info.body_id] = info
        return info

    def remove(self, body_id: int) -> RockInfo:
        return self._bodies.pop(body_id)

    def __contains__(self, body_id: int) -> bool:
        return body_id in self._bodies

    def __getitem__(self, body_id: int) -> RockInfo:
        return self._bodies[body_id]

    def __len__(self) -> int:
        return len(self._bodies)

    def ids(self) -> list[int]:
        return sorted(self._bodies)

    def contact_ids(self, body_id: int) -> list[int]:
        """Ids of the bodies that carry the contacts of rock body ``body_id``: the body
        itself, or the member spheres of a clump (a clump body has no interactions)."""
        return self._bodies[body_id].extra.get("members") or [body_id]

    def infos(self) -> list[RockInfo]:
        return [self._bodies[i] for i in self.ids()]

    def total_mass_kg(self) -> float:
        return math.fsum(i.mass_kg for i in self._bodies.values())
