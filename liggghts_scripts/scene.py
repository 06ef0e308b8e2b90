"""What every LIGGGHTS scene shares: the set-up, the bed import, the step loop with the breakage model,
the energy rows and the VTK frames (docs/engines.md).

:class:`Scene` holds one LIGGGHTS instance with the rock bodies (``bodies.RockBodies``), the
spheres that are not rock (bed, ball: atoms with ``molecule`` -1), the walls, the contact finder
and the breakage model. :meth:`Scene.advance` runs the next stretch: one step while a rock body
touches something or has an open stressing event (every step is sampled, as the YADE callback
with period 1), otherwise as many steps as the gap between the rock balls and everything else
allows at the current speeds (half of it, at most up to the next record), then reads the atoms and
the bodies and hands the contacts to the breakage model.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from yade_scripts.registry import RockRegistry

from . import contact_model
from .bodies import BALL_FIELDS, RockBodies
from .contact_model import BED_TYPE, ContactMap
from .contacts import Atoms, ContactFinder, Plane
from .engine import Liggghts
from .mpi import world


HEADER = """atom_style granular
atom_modify map array sort 0 0
boundary f f f
newton off
communicate single vel yes
units si"""


def write_data_file(path: str, spheres: list, box) -> None:
    """A LIGGGHTS data file (atom line: id type diameter density x y z) of ``spheres``, a list of
    (type, radius, density, x, y, z); ``box``: (lo (3,), hi (3,))."""
    lo, hi = box
    lines = ["LIGGGHTS data file (rockfrag liggghts_scripts)", "", f"{len(spheres)} atoms",
             f"{contact_model.N_TYPES} atom types", "",
             f"{lo[0]!r} {hi[0]!r} xlo xhi", f"{lo[1]!r} {hi[1]!r} ylo yhi", f"{lo[2]!r} {hi[2]!r} zlo zhi", "",
             "Atoms", ""]
    lines += [f"{k} {int(t)} {2.0 * r!r} {rho!r} {x!r} {y!r} {z!r}" for k, (t, r, rho, x, y, z) in enumerate(spheres, 1)]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


class Scene:
    """One LIGGGHTS scene (module doc). ``ball_cap_m``: largest ball of a rock body; ``skin_m``: the
    neighbour skin."""

    def __init__(self, params: dict, data_file: str, box, planes: list, ball_cap_m: float, skin_m: float,
                 frozen_tags=(), id_offset: int = 0, max_balls_fragment: int | None = 40, ground: str = "rock"):
        self.params = params
        self.lmp = Liggghts()
        self.cmap = ContactMap(params, ground)
        self.planes = [Plane(np.asarray(n, dtype=float), float(o)) for n, o in planes]
        g = float(params.get("gravity_m_per_s2", 9.81))
        self.g = g
        lmp = self.lmp
        lmp.commands(HEADER)
        if data_file is None:     # no sphere to start with (read_data of no atom leaves them without ids)
            lo, hi = box
            lmp.command("region box block " + " ".join(f"{a!r} {b!r}" for a, b in zip(lo, hi)) + " units box")
            lmp.command(f"create_box {contact_model.N_TYPES} box")
        else:
            lmp.command(f"read_data {data_file}")
        lmp.command(f"neighbor {skin_m!r} bin")
        lmp.command("neigh_modify delay 0")
        lmp.commands(self.cmap.commands())
        lmp.command(f"fix gravi all gravity {g!r} vector 0.0 0.0 -1.0")
        names = {(0, 0, 1): "zplane", (1, 0, 0): "xplane", (-1, 0, 0): "xplane", (0, 1, 0): "yplane",
                 (0, -1, 0): "yplane", (0, 0, -1): "zplane"}
        for k, p in enumerate(self.planes):
            axis = names[tuple(int(round(c)) for c in p.normal)]
            pos = p.offset * float(p.normal @ np.abs(p.normal))     # normal . x >= offset: the plane at +-offset
            lmp.command(self.cmap.wall_command(f"wall{k}", axis, pos))
        lmp.command(f"group spheres type {BED_TYPE} {contact_model.STEEL_TYPE}")
        frozen = sorted(int(t) for t in frozen_tags)
        if frozen:
            lmp.command("group frozen id " + " ".join(map(str, frozen)))
            lmp.command("group moving subtract spheres frozen")
            lmp.command("fix frz frozen freeze")
            lmp.command("fix integr moving nve/sphere")
        else:
            lmp.command("fix integr spheres nve/sphere")
        lmp.command("fix ms all multisphere allow_group_and_set yes")
        lmp.command("thermo 1000000000")
        lmp.command("thermo_modify lost error")
        self.registry = RockRegistry()
        self.comm = world()
        self._stale = True
        self.bodies = RockBodies(lmp, params, self.registry, ball_cap_m, id_offset=id_offset,
                                 max_balls_fragment=max_balls_fragment, gather=self.gather_balls)
        self.finder = ContactFinder(self.cmap, self.planes, params["material"]["young_pa"], frozen,
                                    skin_m=skin_m)
        self.frozen = np.array(frozen, dtype=np.int64)
        self.breakage = None
        self.time_s = 0.0
        self.step = 0
        self.dt_s = None
        self.atoms = None
        self.state = None
        self.contacts = None
        self.touched = False
        self.first_contact_time_s = None
        self.first_contact_xyz_m = None     # the mean of the contact points at the first sample that finds any
        self._last_sample_time = 0.0

    # ------------------------------------------------------------------ time step
    def sphere_terms(self) -> tuple[float, float]:
        """(min r / c, min d) over the moving single spheres (bed, ball) of every process."""
        atoms = self.atoms if self.atoms is not None else Atoms.read(self.lmp)
        single = atoms.single() & atoms.owned()
        if self.frozen.size:
            single &= ~np.isin(atoms.tag, self.frozen)
        c_of = np.zeros(max(self.cmap.materials) + 1)
        for t, m in self.cmap.materials.items():
            c_of[t] = contact_model.wave_speed_m_per_s(m)
        r = atoms.r[single]
        pw = float((r / c_of[atoms.type[single]]).min()) if r.size else math.inf
        d = float(2.0 * r.min()) if r.size else math.inf
        return tuple(self.comm.allreduce([pw, d], "min"))

    def set_timestep(self, v_ref_m_per_s: float, extra_sizes_m=()) -> dict:
        """The time step rule of yade_scripts/timestep.py over the spheres and the rock bodies (and
        ``extra_sizes_m``: rock bodies about to be inserted)."""
        pw, d_min = self.sphere_terms()
        d_rock = [self.registry[i].d_eq_m for i in self.registry.ids()] + list(extra_sizes_m)
        if d_rock:
            c = contact_model.wave_speed_m_per_s(self.params["material"])
            pw, d_min = min(pw, 0.5 * min(d_rock) / c), min(d_min, min(d_rock))
        terms = contact_model.timestep_s(self.params, pw, d_min, v_ref_m_per_s)
        if self.dt_s is None or terms["dt_s"] != self.dt_s:
            self.lmp.command(f"timestep {terms['dt_s']!r}")
            # the integrators keep the step they were set up with (fix multisphere, nve/sphere: dtv, dtf
            # at init): without a set-up the bodies went on with the old one (measured: 11 x too far a step)
            self.lmp.command("run 0")
            self.dt_s = terms["dt_s"]
            if self.atoms is not None:     # the same atoms, read again after the set-up
                self.atoms = Atoms.read(self.lmp)
        return terms

    # ------------------------------------------------------------------ reading
    def gather_balls(self) -> np.ndarray:
        """The rock balls of every process: rows (tag, multisphere id, x, v, omega, r), sorted by tag."""
        a = Atoms.read(self.lmp) if self.atoms is None or self._stale else self.atoms
        return a.gather(a.rock(), *BALL_FIELDS)

    def read(self) -> None:
        """Read the atoms, the bodies and the contacts; the step count and the time follow LIGGGHTS'
        own step counter (the breakage model's insertions make a step of their own)."""
        n = self.lmp.time_step - self.step
        self.step += n
        self.time_s += n * self.dt_s
        self.atoms = Atoms.read(self.lmp)
        self._stale = False
        self.state = self.bodies.state(self.gather_balls())
        self.contacts = self.finder.find(self.atoms, self.bodies.body_of_ms)
        self._stale = True     # until the next read: LIGGGHTS may have moved on

    def _safe_steps(self, limit: int) -> int:
        """Steps the rock balls surely make without touching anything (module doc), 1 to ``limit``;
        each process looks at the balls it owns, the smallest answer counts."""
        a = self.atoms
        if not len(self.registry) or limit <= 1:
            return max(1, min(limit, 1 if len(self.registry) else limit))
        own = a.owned()
        rock = np.nonzero(own & a.rock())[0]
        others = own & a.single()
        w_max = float(np.sqrt((self.state["w"] ** 2).sum(axis=1)).max())
        v_rock = float(np.sqrt((self.state["v"] ** 2).sum(axis=1)).max()) + w_max * max(
            0.5 * self.registry[b].d_eq_m for b in self.registry.ids())
        v_other = float(np.sqrt((a.v[others] ** 2).sum(axis=1)).max()) if others.any() else 0.0
        v_rel = v_rock + float(self.comm.allreduce([v_other], "max")[0])
        if not v_rel > 0:
            return limit
        reach = 2.0 * v_rel * self.dt_s * limit
        gap = reach
        if rock.size:
            xr, rr = a.x[rock], a.r[rock]
            for pl in self.planes:
                gap = min(gap, float((xr @ pl.normal - pl.offset - rr).min()))
            r_max = float(a.r.max())
            lo, hi = xr.min(axis=0) - reach - 2.0 * r_max, xr.max(axis=0) + reach + 2.0 * r_max
            near = np.nonzero(np.all((a.x >= lo) & (a.x <= hi), axis=1))[0]
            pairs = cKDTree(xr).sparse_distance_matrix(cKDTree(a.x[near]), float(rr.max()) + r_max + reach,
                                                       output_type="ndarray")
            i, j = rock[pairs["i"]], near[pairs["j"]]
            other = a.body[j] != a.body[i]
            if other.any():
                gap = min(gap, float((pairs["v"][other] - a.r[i][other] - a.r[j][other]).min()))
        gap = float(self.comm.allreduce([gap], "min")[0])
        if gap <= 0:
            return 1
        return int(max(1, min(limit, math.floor(0.5 * gap / (v_rel * self.dt_s)))))

    def busy(self) -> bool:
        """A rock body touches something or has an open event: sample every step."""
        if len(self.contacts.key):
            return True
        b = self.breakage
        return b is not None and (bool(b.tracker.open_ids()) or bool(b.compare_tracker.open_ids()))

    def advance(self, limit: int) -> int:
        """Run the next stretch of at most ``limit`` steps (module doc); returns the steps made."""
        n = 1 if self.busy() else self._safe_steps(limit)
        self.lmp.run(n)
        self.read()
        if len(self.contacts.key) and not self.touched:
            self.touched = True
            self.first_contact_time_s = self.time_s
            self.first_contact_xyz_m = [float(c) for c in np.asarray(self.contacts.point, dtype=float).mean(axis=0)]
        if self.breakage is not None:
            interval = self.time_s - self._last_sample_time
            self._last_sample_time = self.time_s
            samples = self.finder.samples(self.contacts, interval)
            self.breakage.last_contacts = self.contacts
            if self.breakage.sample(self.time_s, self.step, self.dt_s, interval, samples, self.state, self.atoms):
                self.read()              # after the insertion step (the next sample spans it)
                self.after_replacement()
        return n

    def after_replacement(self) -> None:
        """Hook: the scene sets its time step again (smaller bodies)."""

    # ------------------------------------------------------------------ energies
    def sphere_energy(self, mask) -> tuple[float, float]:
        """(kinetic, potential) energy (J) of the single spheres selected by ``mask`` (those each
        process owns, summed over the processes)."""
        a = self.atoms
        mask = mask & a.owned()
        m = a.mass[mask]
        ke = 0.5 * float((m * (a.v[mask] ** 2).sum(axis=1)).sum())
        ke += 0.5 * float((0.4 * m * a.r[mask] ** 2 * (a.omega[mask] ** 2).sum(axis=1)).sum())
        pe = float((m * self.g * a.x[mask, 2]).sum())
        ke, pe = self.comm.allreduce([ke, pe], "sum")
        return float(ke), float(pe)

    def rock_energy(self) -> tuple[float, float, float]:
        """(kinetic, potential, fastest speed) of the rock bodies."""
        st = self.state
        ke = math.fsum(self.bodies.kinetic_energy_j(b, st) for b in self.registry.ids())
        pe = math.fsum(self.registry[b].mass_kg * self.g * float(st["x"][st.row(b)][2]) for b in self.registry.ids())
        vmax = max((float(np.linalg.norm(st["v"][st.row(b)])) for b in self.registry.ids()), default=0.0)
        return ke, pe, vmax

    def scene_energies(self) -> tuple[float, float]:
        """(kinetic energy of everything that moves, elastic energy in the rock contacts) (J): the
        ledger's before / after values."""
        a = self.atoms
        single = a.single()
        ke = self.sphere_energy(single)[0] + self.rock_energy()[0]
        return ke, self.finder.elastic_energy_j(self.contacts)

    def vtk_rocks(self) -> list:
        st = self.state
        return [(self.registry[b], self.bodies.world_vertices(b, st), st["v"][st.row(b)]) for b in self.registry.ids()]

    def vtk_spheres(self, mask) -> dict:
        """The single spheres selected by ``mask`` of every process (tag order), for the VTK frames."""
        rows = self.atoms.gather(mask, "x", "r", "mass", "v")
        return {"id": rows[:, 0].astype(np.int64), "x": rows[:, 1:4], "r": rows[:, 4], "mass": rows[:, 5],
                "v": rows[:, 6:9]}
