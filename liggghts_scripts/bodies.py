"""Rock bodies as LIGGGHTS multisphere clumps: insertion, deletion, state (docs/engines.md).

A rock body (the block, a fragment) is a convex cell with a mass. In LIGGGHTS it is one body of
``fix multisphere``: its balls (``sphere_layout``) carry the contacts, and its mass, centroid and
inertia tensor are the cell's exactly (the template's ``mass`` and ``inertia_tensor`` with
``use_density``: the template's origin is the centroid, no Monte Carlo). Insertion: per body one
``fix particletemplate/multisphere`` (its balls in a file under ``liggghts_templates/``, world
axes, relative to the centroid), one ``fix particledistribution/discrete`` and one ``fix
insert/pack`` into a box of 1e-12 m at the centroid (``orientation template`` keeps the world
axes; ``vel`` and ``omega constant`` give the body its motion), then one step with set-up, then
the fixes are removed (the bodies keep their data; template types restart at 1 with every batch,
as LIGGGHTS wants them consecutive) and ``run 0`` sets the run up again (without it the next
``run N pre no`` crashes in Neighbor::decide on the removed insertion fixes: measured). Deletion: ``delete_atoms`` of the body's atoms; fix
multisphere drops a body that lost its atoms at the next neighbour build (the set-up of the
next run).

State: ``compute multisphere property xcm|vcm|omega|ex_space|ey_space|ez_space|inertia|
id_multisphere`` (one row per body), the per-atom ``molecule`` array (fix multisphere keeps the
body id of each atom there, -1 for a bed sphere). A body's cell in the world at any time is
xcm + R local, R = [ex ey ez], ``local`` = R0^T (v - c0) stored at insertion.
"""
from __future__ import annotations

import ctypes
import math
import os
from dataclasses import dataclass

import numpy as np

from yade_scripts.registry import RockInfo

from .contact_model import ROCK_TYPE
from .sphere_layout import body_template

#: primes above 10,000 (LIGGGHTS wants them): template, distribution and insertion seeds
SEEDS = (15485863, 15485867, 32452843)
_PROPS = (("xcm", 3), ("vcm", 3), ("omega", 3), ("ex_space", 3), ("ey_space", 3), ("ez_space", 3),
          ("inertia", 3), ("masstotal", 1), ("id_multisphere", 1))


@dataclass
class NewBody:
    """A rock body to insert: its cell (world vertices, m), mass (kg) and motion (m/s, rad/s)."""

    vertices_m: np.ndarray
    mass_kg: float
    velocity: tuple
    omega: tuple
    parent_id: int = -1
    generation: int = 0
    volume_m3: float | None = None     # the registry volume (default: the cell's)


class BodyState:
    """The rock bodies' state at one step: per registry id, its row in the arrays below."""

    def __init__(self, rows: dict, data: dict):
        self.rows = rows
        self.data = data

    def __getitem__(self, key):
        return self.data[key]

    def row(self, body_id: int) -> int:
        return self.rows[body_id]


class RockBodies:
    """The multisphere bodies of a scene and their registry entries (module doc)."""

    def __init__(self, lmp, params: dict, registry, ball_cap_m: float, template_dir: str = "liggghts_templates",
                 id_offset: int = 0, max_balls_fragment: int | None = 40):
        self.lmp = lmp
        self.params = params
        self.registry = registry
        self.ball_cap_m = float(ball_cap_m)
        self.max_balls_fragment = max_balls_fragment   # balls of a fragment at most (the block: no limit)
        self.template_dir = template_dir
        os.makedirs(template_dir, exist_ok=True)
        self.id_offset = int(id_offset)     # registry ids start above every bed atom id (ids stay unique in VTK)
        self.ms_of: dict = {}               # registry id -> multisphere id
        self.body_of_ms: dict = {}          # multisphere id -> registry id
        self.n_inserted = 0
        self.n_templates = 0
        self._computes = False
        self._settled = False       # False until the body count after an insertion has been read

    def _define_computes(self):
        if not self._computes:
            for name, _ in _PROPS:
                self.lmp.command(f"compute ms_{name} all multisphere property {name}")
            self._computes = True

    # ------------------------------------------------------------------ insertion
    def _template_lines(self, k: int, tpl: dict, body: NewBody, dt_s: float) -> list[str]:
        rho = self.params["material"]["density_kg_per_m3"]
        path = os.path.join(self.template_dir, f"body{self.n_templates + 1:06d}.txt")
        self.n_templates += 1
        np.savetxt(path, np.column_stack([tpl["rel_centres"], tpl["radii"]]), fmt="%.17g")
        inr = tpl["inertia_tensor_kg_m2"]
        # inserted during the next step, after its position update: place it where that step takes it
        c = tpl["centroid"] + np.asarray(body.velocity, dtype=float) * dt_s
        lo = " ".join(f"{x!r} {x + 1e-12!r}" for x in c)
        v = " ".join(repr(float(x)) for x in body.velocity)
        w = " ".join(repr(float(x)) for x in body.omega)
        return [
            f"fix tpl{k} all particletemplate/multisphere {SEEDS[0]} atom_type {ROCK_TYPE} density constant {rho!r} "
            f"nspheres {len(tpl['radii'])} ntry 1000 spheres file {path} scale 1.0 type {k} mass {body.mass_kg!r} "
            f"inertia_tensor {inr[0, 0]!r} {inr[0, 1]!r} {inr[0, 2]!r} {inr[1, 1]!r} {inr[1, 2]!r} {inr[2, 2]!r} use_density",
            f"fix pdd{k} all particledistribution/discrete {SEEDS[1]} 1 tpl{k} 1.0",
            f"region ins{k} block {lo} units box volume_limit 1e-40",
            f"fix ins{k} all insert/pack seed {SEEDS[2]} distributiontemplate pdd{k} vel constant {v} omega constant {w} "
            f"orientation template insert_every once overlapcheck no all_in no region ins{k} particles_in_region 1 "
            f"ntry_mc 1001",
        ]

    def insert(self, bodies: list, delete_ids=(), lithology: str = "") -> list[int]:
        """Delete the registry bodies ``delete_ids`` and insert ``bodies`` (NewBody) in one step with
        set-up; register the new ones and return their registry ids (in the order given)."""
        lmp = self.lmp
        self._define_computes()
        dt = lmp.dt_s
        tpls = [body_template(b.vertices_m, b.mass_kg, self.ball_cap_m,
                              None if b.generation == 0 else self.max_balls_fragment) for b in bodies]
        for bid in delete_ids:
            self._delete_atoms(bid)
        lines = []
        for k, (tpl, b) in enumerate(zip(tpls, bodies), start=1):
            lines += self._template_lines(k, tpl, b, dt)
        for line in lines:
            lmp.command(line)
        known = set(self.body_of_ms)
        lmp.run(1, setup=True)
        self._settled = False
        for k in range(1, len(bodies) + 1):
            for cmd in (f"unfix ins{k}", f"unfix pdd{k}", f"unfix tpl{k}", f"region ins{k} delete"):
                lmp.command(cmd)
        lmp.command("run 0")   # set-up without a step: the neighbour lists forget the removed fixes
        state = self._raw_state()
        new_ms = [int(m) for m in state["id_multisphere"] if int(m) not in known]
        return self._register(bodies, tpls, new_ms, state, lithology, dt)

    def _register(self, bodies, tpls, new_ms, state, lithology, dt_s) -> list[int]:
        """Match the new multisphere bodies to the requested ones by where they were placed (the
        centroid moved by one step) and check the match: within 1e-6 of the body's size."""
        if len(new_ms) != len(bodies):
            raise RuntimeError(f"LIGGGHTS inserted {len(new_ms)} multisphere bodies, {len(bodies)} were asked for")
        ids_ms = state["id_multisphere"].astype(int)
        out = []
        free = list(new_ms)
        for b, tpl in zip(bodies, tpls):
            rows = [int(np.nonzero(ids_ms == m)[0][0]) for m in free]
            where = tpl["centroid"] + np.asarray(b.velocity, dtype=float) * dt_s
            d = [float(np.linalg.norm(state["xcm"][r] - where)) for r in rows]
            j = int(np.argmin(d))
            size = float(np.ptp(np.asarray(b.vertices_m), axis=0).max())
            if d[j] > 1e-6 * size or abs(state["masstotal"][rows[j]] - b.mass_kg) > 1e-9 * b.mass_kg:
                raise RuntimeError(f"a new multisphere body is {d[j]:.3g} m from where it was placed, mass "
                                   f"{state['masstotal'][rows[j]]!r} kg for {b.mass_kg!r} kg")
            m, r = free.pop(j), rows[j]
            rot0 = np.column_stack([state["ex_space"][r], state["ey_space"][r], state["ez_space"][r]])
            # the cell moved with the body by its one step of velocity (``_template_lines``)
            local = (np.asarray(b.vertices_m, dtype=float) + (where - tpl["centroid"]) - state["xcm"][r]) @ rot0
            bid = self.id_offset + self.n_inserted + 1
            self.n_inserted += 1
            vol = b.volume_m3 if b.volume_m3 is not None else tpl["volume_m3"]
            rho = b.mass_kg / vol
            self.registry.add(RockInfo(body_id=bid, lithology=lithology, volume_m3=float(vol), density_kg_per_m3=rho,
                                       parent_id=b.parent_id, generation=b.generation, representation="multisphere",
                                       extra={"local_vertices": local, "n_balls": int(len(tpl["radii"])),
                                              "ball_radius_max_m": float(tpl["radii"].max()),
                                              "shape_volume_m3": float(tpl["volume_m3"]),
                                              "principal_inertia_kg_m2": state["inertia"][r].copy()}))
            self.ms_of[bid] = m
            self.body_of_ms[m] = bid
            out.append(bid)
        return out

    def _delete_atoms(self, bid: int) -> None:
        ms = self.ms_of.pop(bid)
        self.body_of_ms.pop(ms, None)
        mol = self.lmp.atom("molecule", dtype=ctypes.c_int)
        tags = self.lmp.atom("id", dtype=ctypes.c_int)
        mine = tags[mol == ms]
        if len(mine) == 0:
            raise RuntimeError(f"rock body {bid} (multisphere {ms}) has no atoms to delete")
        self.lmp.command(f"group gone id {' '.join(str(int(t)) for t in sorted(mine))}")
        self.lmp.command("delete_atoms group gone compress no")
        self.lmp.command("group gone delete")
        self.registry.remove(bid)

    # ------------------------------------------------------------------ state
    def _raw_state(self) -> dict:
        n = len(self.body_of_ms) if self._computes else 0
        # the number of bodies LIGGGHTS holds is what the compute gives: read it from id_multisphere's rows
        n = self._n_bodies_guess(n)
        return {name: self.lmp.compute_local(f"ms_{name}", ncol, n) for name, ncol in _PROPS}

    def _n_bodies_guess(self, n_known: int) -> int:
        """Bodies now in LIGGGHTS: the registry's, except right after an insertion (then the distinct
        ``molecule`` values of the atoms)."""
        if self._settled:
            return n_known
        mol = self.lmp.atom("molecule", dtype=ctypes.c_int)
        self._settled = True
        return int(len(np.unique(mol[mol >= 0])))

    def state(self) -> BodyState:
        """Every registry body's xcm, vcm, omega, rotation R (3, 3), principal inertia, mass."""
        raw = self._raw_state()
        ids = raw["id_multisphere"].astype(int)
        rows = {}
        for r, m in enumerate(ids):
            bid = self.body_of_ms.get(int(m))
            if bid is not None:
                rows[bid] = r
        missing = [b for b in self.registry.ids() if b not in rows]
        if missing:
            raise RuntimeError(f"rock bodies {missing} are no longer in LIGGGHTS (lost atoms?)")
        rot = np.stack([raw["ex_space"], raw["ey_space"], raw["ez_space"]], axis=2)   # (n, 3, 3), columns
        return BodyState(rows, {"x": raw["xcm"], "v": raw["vcm"], "w": raw["omega"], "R": rot,
                                "inertia": raw["inertia"], "mass": raw["masstotal"]})

    def world_vertices(self, bid: int, state: BodyState) -> np.ndarray:
        r = state.row(bid)
        return state["x"][r] + self.registry[bid].extra["local_vertices"] @ state["R"][r].T

    def kinetic_energy_j(self, bid: int, state: BodyState) -> float:
        """Translation + rotation (principal frame) kinetic energy (J) of one body."""
        r = state.row(bid)
        m = float(state["mass"][r])
        wl = state["R"][r].T @ state["w"][r]
        return 0.5 * m * float(state["v"][r] @ state["v"][r]) + 0.5 * float((state["inertia"][r] * wl * wl).sum())


def principal_inertia(inertia_tensor) -> np.ndarray:
    """Sorted principal moments (kg m^2) of a symmetric inertia tensor."""
    return np.sort(np.linalg.eigvalsh(0.5 * (np.asarray(inertia_tensor) + np.asarray(inertia_tensor).T)))


def equivalent_diameter_m(volume_m3: float) -> float:
    return (6.0 * volume_m3 / math.pi) ** (1.0 / 3.0)
