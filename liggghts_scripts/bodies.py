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
``run N pre no`` crashes in Neighbor::decide on the removed insertion fixes: measured). Deletion:
``delete_atoms`` of the body's atoms; fix multisphere drops a body that lost its atoms at the
next neighbour build (the set-up of the next run).

State (:meth:`RockBodies.state`), the same on every process: from the rock balls (gathered from
all processes, ``contacts.Atoms.gather``). LIGGGHTS places every ball of a body at x_k = x_cm + R
d_k, with d_k its offset in the body frame, which here is the world frame at insertion (d_k =
the ball's position then minus the centroid's). So R is the rotation that best maps the d_k on
the balls' positions about their mean (Kabsch's SVD, exact for a rigid body to rounding), x_cm =
mean(x_k) - R mean(d_k); every ball carries the body's angular velocity w (fix multisphere sets
it), and v_cm = mean(v_k) - w x (mean(x_k) - x_cm). The mass and the inertia tensor (I0 at
insertion, R I0 R^T now) are the cell's, from the registry. A body's cell is x_cm + R (v - c_0).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from yade_scripts.registry import RockInfo

from .contact_model import ROCK_TYPE
from .mpi import world
from .sphere_layout import body_template

#: primes above 10,000 (LIGGGHTS wants them): template, distribution and insertion seeds
SEEDS = (15485863, 15485867, 32452843)
#: columns of the gathered rock balls: tag, then these (contacts.Atoms.gather)
BALL_FIELDS = ("body", "x", "v", "omega", "r")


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
    """The rock bodies' state at one step: per registry id, its row in the arrays x, v, w (n, 3),
    R (n, 3, 3), mass (n,)."""

    def __init__(self, rows: dict, data: dict):
        self.rows = rows
        self.data = data

    def __getitem__(self, key):
        return self.data[key]

    def row(self, body_id: int) -> int:
        return self.rows[body_id]


def balls_by_body(balls: np.ndarray) -> dict:
    """{multisphere id: rows of ``balls``} of gathered ball rows (tag, body, x, v, omega, r)."""
    if not len(balls):
        return {}
    ms = balls[:, 1].astype(np.int64)
    order = np.argsort(ms, kind="stable")
    ids, first = np.unique(ms[order], return_index=True)
    return {int(m): order[a:b] for m, a, b in zip(ids, first, list(first[1:]) + [len(order)])}


def kabsch(d: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The rotation R minimising |x_k - mean(x) - R (d_k - mean(d))| (Kabsch)."""
    p, q = d - d.mean(axis=0), x - x.mean(axis=0)
    u, _, vt = np.linalg.svd(p.T @ q)
    s = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, s]) @ u.T


class RockBodies:
    """The multisphere bodies of a scene and their registry entries (module doc)."""

    def __init__(self, lmp, params: dict, registry, ball_cap_m: float, template_dir: str = "liggghts_templates",
                 id_offset: int = 0, max_balls_fragment: int | None = 40, gather=None):
        self.lmp = lmp
        self.params = params
        self.registry = registry
        self.ball_cap_m = float(ball_cap_m)
        self.max_balls_fragment = max_balls_fragment   # balls of a fragment at most (the block: no limit)
        self.template_dir = template_dir
        if lmp.rank == 0:
            os.makedirs(template_dir, exist_ok=True)
        self.id_offset = int(id_offset)     # registry ids start above every bed atom id (ids stay unique in VTK)
        self.ms_of: dict = {}               # registry id -> multisphere id
        self.body_of_ms: dict = {}          # multisphere id -> registry id
        self.gather = gather or self._gather  # callable () -> gathered ball rows (tag, body, x, v, omega, r)
        self.n_inserted = 0
        self.n_templates = 0

    def _gather(self) -> np.ndarray:
        from .contacts import Atoms
        a = Atoms.read(self.lmp)
        return a.gather(a.rock(), *BALL_FIELDS)

    # ------------------------------------------------------------------ insertion
    def _template_lines(self, k: int, tpl: dict, body: NewBody, dt_s: float) -> list[str]:
        rho = self.params["material"]["density_kg_per_m3"]
        path = os.path.join(self.template_dir, f"body{self.n_templates + 1:06d}.txt")
        self.n_templates += 1
        if self.lmp.rank == 0:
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
        dt = lmp.dt_s
        tpls = [body_template(b.vertices_m, b.mass_kg, self.ball_cap_m,
                              None if b.generation == 0 else self.max_balls_fragment) for b in bodies]
        for bid in delete_ids:
            self._delete_atoms(bid)
        lines = []
        for k, (tpl, b) in enumerate(zip(tpls, bodies), start=1):
            lines += self._template_lines(k, tpl, b, dt)
        world().allreduce([0.0])      # every process waits for the first to have written the template files
        for line in lines:
            lmp.command(line)
        lmp.run(1, setup=True)
        for k in range(1, len(bodies) + 1):
            for cmd in (f"unfix ins{k}", f"unfix pdd{k}", f"unfix tpl{k}", f"region ins{k} delete"):
                lmp.command(cmd)
        lmp.command("run 0")   # set-up without a step: the neighbour lists forget the removed fixes
        return self._register(bodies, tpls, lithology, dt)

    def _register(self, bodies, tpls, lithology, dt_s) -> list[int]:
        """Match the new multisphere bodies to the requested ones by where they were placed (the
        centroid moved by one step) and check the match: within 1e-6 of the body's size."""
        balls = self.read_balls()
        groups = {m: rows for m, rows in balls_by_body(balls).items() if m not in self.body_of_ms}
        if len(groups) != len(bodies):
            raise RuntimeError(f"LIGGGHTS inserted {len(groups)} multisphere bodies, {len(bodies)} were asked for")
        means = {m: balls[rows, 2:5].mean(axis=0) for m, rows in groups.items()}
        out = []
        for b, tpl in zip(bodies, tpls):
            where = tpl["centroid"] + np.asarray(b.velocity, dtype=float) * dt_s
            want = where + tpl["rel_centres"].mean(axis=0)
            m = min(means, key=lambda k: float(np.linalg.norm(means[k] - want)))
            size = float(np.ptp(np.asarray(b.vertices_m), axis=0).max())
            rows = groups[m]
            if float(np.linalg.norm(means[m] - want)) > 1e-6 * size or len(rows) != len(tpl["radii"]):
                raise RuntimeError(f"a new multisphere body ({len(rows)} balls) is not where it was placed")
            means.pop(m)
            bid = self.id_offset + self.n_inserted + 1
            self.n_inserted += 1
            vol = b.volume_m3 if b.volume_m3 is not None else tpl["volume_m3"]
            # the body frame is the world frame at insertion, the cell moved by its one step with the body
            local = np.asarray(b.vertices_m, dtype=float) + (where - tpl["centroid"]) - where
            self.registry.add(RockInfo(
                body_id=bid, lithology=lithology, volume_m3=float(vol), density_kg_per_m3=b.mass_kg / vol,
                parent_id=b.parent_id, generation=b.generation, representation="multisphere",
                extra={"local_vertices": local, "n_balls": int(len(tpl["radii"])),
                       "ball_radius_max_m": float(tpl["radii"].max()), "shape_volume_m3": float(tpl["volume_m3"]),
                       "ball_tags": balls[rows, 0].astype(np.int64), "ball_offsets": balls[rows, 2:5] - where,
                       "inertia0_kg_m2": tpl["inertia_tensor_kg_m2"], "mass_kg": float(b.mass_kg)}))
            self.ms_of[bid] = m
            self.body_of_ms[m] = bid
            out.append(bid)
        return out

    def read_balls(self) -> np.ndarray:
        self._last_balls = self.gather()
        return self._last_balls

    def _delete_atoms(self, bid: int) -> None:
        ms = self.ms_of.pop(bid)
        self.body_of_ms.pop(ms, None)
        tags = self.registry[bid].extra["ball_tags"]
        self.lmp.command(f"group gone id {' '.join(str(int(t)) for t in sorted(tags))}")
        self.lmp.command("delete_atoms group gone compress no")
        self.lmp.command("group gone delete")
        self.registry.remove(bid)

    # ------------------------------------------------------------------ state
    def _layout(self, tags: np.ndarray):
        """(rows of the gathered balls in registry order, segment starts, offsets d, their per-body
        means), made again when the gathered tags change (an insertion or a deletion)."""
        key = (tuple(self.registry.ids()), len(tags), int(tags.sum()) if len(tags) else 0)
        if getattr(self, "_layout_key", None) == key:
            return self._layout_val
        pos = {int(t): k for k, t in enumerate(tags)}
        rows, starts, offs = [], [], []
        for bid in self.registry.ids():
            ex = self.registry[bid].extra
            starts.append(len(rows))
            try:
                rows += [pos[int(t)] for t in ex["ball_tags"]]
            except KeyError:
                raise RuntimeError(f"rock body {bid} has lost balls in LIGGGHTS") from None
            offs.append(ex["ball_offsets"])
        starts = np.array(starts, dtype=np.int64)
        d = np.vstack(offs) if offs else np.zeros((0, 3))
        counts = np.diff(np.append(starts, len(rows)))
        dm = np.add.reduceat(d, starts, axis=0) / counts[:, None] if len(starts) else np.zeros((0, 3))
        self._layout_key = key
        self._layout_val = (np.array(rows, dtype=np.int64), starts, counts, d, dm)
        return self._layout_val

    def state(self, balls: np.ndarray | None = None) -> BodyState:
        """Every registry body's x_cm, v_cm, w, R and mass from the gathered balls (module doc):
        Kabsch's rotation for all bodies at once (batched SVD of their 3 x 3 covariances)."""
        balls = self.read_balls() if balls is None else balls
        ids = self.registry.ids()
        if not ids:
            z = np.zeros((0, 3))
            return BodyState({}, {"x": z, "v": z, "w": z, "R": np.zeros((0, 3, 3)), "mass": np.zeros(0)})
        if len(balls) != sum(len(self.registry[b].extra["ball_tags"]) for b in ids):
            raise RuntimeError(f"LIGGGHTS holds {len(balls)} rock balls, the rock bodies have "
                               f"{sum(len(self.registry[b].extra['ball_tags']) for b in ids)}")
        rows, starts, counts, d, dm = self._layout(balls[:, 0])
        seg = np.repeat(np.arange(len(starts)), counts)
        xb, vb = balls[rows, 2:5], balls[rows, 5:8]
        w = balls[rows[starts], 8:11]
        xm = np.add.reduceat(xb, starts, axis=0) / counts[:, None]
        p, q = d - dm[seg], xb - xm[seg]
        h = np.add.reduceat(p[:, :, None] * q[:, None, :], starts, axis=0)
        u, _, vt = np.linalg.svd(h)
        v_ = np.transpose(vt, (0, 2, 1))
        sgn = np.sign(np.linalg.det(v_ @ np.transpose(u, (0, 2, 1))))
        dia = np.ones((len(starts), 3))
        dia[:, 2] = sgn
        rot = (v_ * dia[:, None, :]) @ np.transpose(u, (0, 2, 1))
        x = xm - np.einsum("nij,nj->ni", rot, dm)
        v = np.add.reduceat(vb, starts, axis=0) / counts[:, None] - np.cross(w, xm - x)
        mass = np.array([self.registry[b].extra["mass_kg"] for b in ids])
        return BodyState({b: k for k, b in enumerate(ids)}, {"x": x, "v": v, "w": w, "R": rot, "mass": mass})

    def world_vertices(self, bid: int, state: BodyState) -> np.ndarray:
        r = state.row(bid)
        return state["x"][r] + self.registry[bid].extra["local_vertices"] @ state["R"][r].T

    def kinetic_energy_j(self, bid: int, state: BodyState) -> float:
        """Translation + rotation kinetic energy (J) of one body: m v^2 / 2 + w . (R I0 R^T) w / 2."""
        r = state.row(bid)
        m = float(state["mass"][r])
        rot = state["R"][r]
        wb = rot.T @ state["w"][r]
        i0 = self.registry[bid].extra["inertia0_kg_m2"]
        return 0.5 * m * float(state["v"][r] @ state["v"][r]) + 0.5 * float(wb @ i0 @ wb)


def equivalent_diameter_m(volume_m3: float) -> float:
    return (6.0 * volume_m3 / math.pi) ** (1.0 / 3.0)
