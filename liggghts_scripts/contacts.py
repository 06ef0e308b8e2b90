"""The contacts of the rock bodies at one step, from LIGGGHTS' atom data (docs/engines.md).

Every step the rock bodies may touch something, each process reads its atoms and their ghosts
(positions, velocities, radii, types, ``molecule``: the multisphere body of each atom) and finds
the overlaps of the rock balls it owns with the other atoms (bed spheres, the drop-weight ball,
the balls of other rock bodies) and with the flat walls; the contacts of all processes are then
gathered, so every process holds the same list (``mpi``). A contact's elastic normal force is
the Hertz force of its overlap delta (the law LIGGGHTS applies, ``contact_model.hertz_force_n``:
LIGGGHTS' own elastic term, without its dashpot, which dissipates and stores nothing), its
approach the growth of the overlap since the previous sample over the time since it,
(delta_n - delta_prev) / interval (a contact new since then: delta_n / interval), so that the
event tracker's trapezoid rule integrates the force over the exact overlap increments
(``velocity_leads=False``: the velocity that brought the bodies there; every step is sampled
while a rock body touches something, so the interval is one step then). A rock ball touching
two spheres of one body, or a sphere touching two balls of a rock, gives one contact per pair of
atoms: the tracker keys its contacts by ``other_id``, here the pair.

The pairs are taken from a Verlet list of candidates (closer than their radii plus a skin), made
again once an atom has moved half the skin or atoms came or went: the rock bodies of a breaking
run have hundreds of balls, and a cKDTree query of all of them every step cost as much as
LIGGGHTS' step itself (1.5 ms a step for a 425-ball block in a bed of 8,787 spheres, measured).
Why not ``compute pair/gran/local``: it re-evaluates every pair of the scene (the whole bed's
contacts) at each call, and it leaves out primitive walls.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from breakage_plugin.events import ContactSample, stiffness_share

from .contact_model import BED_TYPE, ROCK_TYPE, hertz_energy_j, hertz_force_n
from .mpi import world

#: other_id of a wall contact: WALL_KEY_BASE * (wall index + 1) + atom tag (atom tags stay below it)
WALL_KEY_BASE = 1 << 40
#: other_id of an atom pair: PAIR_KEY_BASE * rock atom tag + other atom tag
PAIR_KEY_BASE = 1 << 24


@dataclass
class Plane:
    """A flat wall: the points x with normal . x >= offset are on the free side (normal inward, unit)."""

    normal: np.ndarray
    offset: float


class Atoms:
    """This process's atoms at one step: the ``n_owned`` it owns first, then its ghosts. Tags, types,
    bodies, positions and radii are copies; velocities, angular velocities and masses are views of
    LIGGGHTS' arrays, read on first use and refused once LIGGGHTS has had another command (a copy of
    everything every step cost 10 ms in a bed of 140,000 spheres)."""

    def __init__(self, lmp, tag, type_, x, r, body, n_owned: int):
        self.lmp, self.tag, self.type, self.x, self.r, self.body, self.n_owned = lmp, tag, type_, x, r, body, n_owned
        self._n = len(tag)
        self._gen = lmp.n_commands if lmp is not None else None
        self._views = {}

    @classmethod
    def read(cls, lmp) -> "Atoms":
        n = lmp.nlocal + lmp.nghost
        return cls(lmp, lmp.atom("id", dtype=ctypes.c_int, n=n), lmp.atom("type", dtype=ctypes.c_int, n=n),
                   lmp.atom("x", 3, n=n), lmp.atom("radius", n=n), lmp.atom("molecule", dtype=ctypes.c_int, n=n),
                   lmp.nlocal)

    def _view(self, name: str, ncol):
        got = self._views.get(name)
        if got is None:
            if self.lmp is None or self.lmp.n_commands != self._gen:
                raise RuntimeError(f"atoms read before LIGGGHTS' last command: read them again for {name!r}")
            got = self._views[name] = self.lmp.atom_view(name, ncol, self._n)
        return got

    @property
    def v(self) -> np.ndarray:
        return self._view("v", 3)

    @property
    def omega(self) -> np.ndarray:
        return self._view("omega", 3)

    @property
    def mass(self) -> np.ndarray:
        return self._view("rmass", None)

    def rock(self) -> np.ndarray:
        """Mask of the rock balls (atom type 2; ``molecule`` is not set before the first run)."""
        return self.type == ROCK_TYPE

    def single(self) -> np.ndarray:
        """Mask of the single spheres (bed, drop-weight ball)."""
        return self.type != ROCK_TYPE

    def owned(self) -> np.ndarray:
        """Mask of the atoms this process owns."""
        m = np.zeros(len(self.tag), dtype=bool)
        m[:self.n_owned] = True
        return m

    def gather(self, mask, *fields) -> np.ndarray:
        """The rows (tag, then ``fields``) of the owned atoms in ``mask``, of every process, sorted by tag."""
        sel = np.nonzero(mask & self.owned())[0]
        cols = [self.tag[sel].astype(float)[:, None]]
        for f in fields:
            a = getattr(self, f)[sel].astype(float)
            cols.append(a if a.ndim == 2 else a[:, None])
        rows = world().allgather_rows(np.hstack(cols) if sel.size else np.zeros((0, sum(c.shape[1] for c in cols))))
        return rows[np.argsort(rows[:, 0], kind="stable")]


#: columns of a gathered contact set
_COLS = ("body", "key", "ti", "tj", "wall", "delta_m", "px", "py", "pz", "force_n", "energy_j", "share", "other")


@dataclass
class ContactSet:
    """The rock bodies' contacts at one step (every process's), one entry per contact and rock body,
    sorted by body and key."""

    body: np.ndarray        # registry id of the rock body
    key: np.ndarray         # the contact's key (module doc)
    ti: np.ndarray          # tag of the rock ball
    tj: np.ndarray          # tag of the other atom (-1: a wall)
    wall: np.ndarray        # index of the wall (-1: an atom)
    delta_m: np.ndarray
    point: np.ndarray       # (k, 3) contact points
    force_n: np.ndarray     # elastic (Hertz) normal force
    energy_j: np.ndarray    # elastic energy
    share: np.ndarray       # the rock body's share of the work
    other: np.ndarray       # registry id of the rock body of the other atom (-1: a bed sphere, a ball, a wall)

    @classmethod
    def from_rows(cls, rows: np.ndarray) -> "ContactSet":
        rows = rows[np.lexsort((rows[:, 1], rows[:, 0]))] if len(rows) else rows
        c = {name: rows[:, k] for k, name in enumerate(_COLS)}
        ints = {k: c[k].astype(np.int64) for k in ("body", "key", "ti", "tj", "wall", "other")}
        return cls(point=rows[:, 6:9].copy(), delta_m=c["delta_m"], force_n=c["force_n"], energy_j=c["energy_j"],
                   share=c["share"], **ints)


def _empty_rows() -> np.ndarray:
    return np.zeros((0, len(_COLS)))


class ContactFinder:
    """Contacts of the rock balls with everything else (module doc)."""

    def __init__(self, contact_map, planes: list, young_rock_pa: float, frozen_tags=(), skin_m: float = 0.0):
        self.cmap = contact_map
        self.planes = list(planes)
        self.young_rock = float(young_rock_pa)
        self.frozen = np.array(sorted(int(t) for t in frozen_tags), dtype=np.int64)
        self.skin_m = float(skin_m)
        ntypes = max(contact_map.materials) + 1
        self._y = np.zeros((ntypes, ntypes))
        self._share = np.zeros(ntypes)
        for a in contact_map.materials:
            self._share[a] = stiffness_share(self.young_rock, contact_map.young(a))
            for b in contact_map.materials:
                self._y[a, b] = contact_map.y_eff(a, b)
        self._prev: dict = {}       # contact key -> overlap at the previous sample (m)
        self._pairs = None          # candidate pairs (rock atom index, other atom index) within the skin
        self._built_at = None       # (tags, watched positions, watched indices) when the candidates were listed
        self.n_builds = 0

    def _candidates(self, atoms: Atoms, rock: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rock atom indices, other atom indices) of the pairs closer than their radii plus the skin.

        A Verlet list: kept while no atom has moved half the skin since it was made and no atom came
        or went (ghosts included); else made again with a cKDTree of the atoms near the rocks.
        """
        tags = atoms.tag
        ok = self._pairs is not None and self.skin_m > 0 and np.array_equal(self._built_at[0], tags)
        if ok:    # the atoms that can come into range: the rocks' and those near them when the list was made
            watch = self._built_at[2]
            moved = float(((atoms.x[watch] - self._built_at[1]) ** 2).sum(axis=1).max()) if watch.size else 0.0
            ok = moved < (0.5 * self.skin_m) ** 2
        if not ok:
            xr, rr = atoms.x[rock], atoms.r[rock]
            tree = cKDTree(xr)
            pa, pj, watched = [], [], [rock]
            # rock balls against the other rock balls, then against the spheres (bed, drop-weight ball):
            # each with its own reach (one reach from the largest sphere made every ball of a crowd of
            # fragments a candidate of every other: 7.8 million pairs after a drop-weight breakage)
            for group in (atoms.rock(), atoms.single()):
                if not group.any():
                    continue
                reach = float(rr.max()) + float(atoms.r[group].max()) + self.skin_m
                lo, hi = xr.min(axis=0) - reach, xr.max(axis=0) + reach
                near = np.nonzero(group & np.all((atoms.x >= lo) & (atoms.x <= hi), axis=1))[0]
                if not near.size:
                    continue
                watched.append(near)
                pairs = tree.sparse_distance_matrix(cKDTree(atoms.x[near]), reach, output_type="ndarray")
                a, j = rock[pairs["i"]], near[pairs["j"]]
                keep = (atoms.body[j] != atoms.body[a]) & (pairs["v"] < atoms.r[a] + atoms.r[j] + self.skin_m)
                pa.append(a[keep])
                pj.append(j[keep])
            a = np.concatenate(pa) if pa else np.zeros(0, dtype=np.int64)
            j = np.concatenate(pj) if pj else np.zeros(0, dtype=np.int64)
            self._pairs = (a, j)
            watch = np.unique(np.concatenate(watched))
            self._built_at = (tags.copy(), atoms.x[watch].copy(), watch)
            self.n_builds += 1
        return self._pairs

    def _local_rows(self, atoms: Atoms, ms_ids: np.ndarray, reg_ids: np.ndarray) -> np.ndarray:
        """This process's contact rows (columns :data:`_COLS`) of the rock balls it owns."""
        own = atoms.owned()
        rock = np.nonzero(own & np.isin(atoms.body, ms_ids))[0]
        if rock.size == 0:
            self._pairs = None
            return _empty_rows()
        a, j = self._candidates(atoms, rock)
        d = atoms.x[j] - atoms.x[a]
        dist = np.sqrt((d * d).sum(axis=1))
        delta = atoms.r[a] + atoms.r[j] - dist
        ok = (delta > 0.0) & (dist > 0.0)
        a, j, dist, delta, d = a[ok], j[ok], dist[ok], delta[ok], d[ok]
        n = d / dist[:, None]
        r_eff = atoms.r[a] * atoms.r[j] / (atoms.r[a] + atoms.r[j])
        y = self._y[atoms.type[a], atoms.type[j]]
        share = self._share[atoms.type[j]]
        if self.frozen.size:
            share = np.where(np.isin(atoms.tag[j], self.frozen), 1.0, share)
        ta = atoms.tag[a].astype(np.int64)
        k_other = np.searchsorted(ms_ids, atoms.body[j]).clip(max=len(ms_ids) - 1)
        other = np.where(ms_ids[k_other] == atoms.body[j], reg_ids[k_other], -1)
        parts = [(a, atoms.tag[j].astype(np.int64), np.full(len(a), -1), delta,
                  atoms.x[a] + (atoms.r[a] - 0.5 * delta)[:, None] * n, r_eff, y, share, PAIR_KEY_BASE * ta + atoms.tag[j],
                  other)]
        xr, rr = atoms.x[rock], atoms.r[rock]
        for w, pl in enumerate(self.planes):
            h = xr @ pl.normal - pl.offset
            dw = rr - h
            hit = dw > 0.0
            if hit.any():
                aw = rock[hit]
                parts.append((aw, np.full(len(aw), -1), np.full(len(aw), w), dw[hit],
                              atoms.x[aw] - h[hit][:, None] * pl.normal, atoms.r[aw],
                              self._y[atoms.type[aw], BED_TYPE], np.ones(len(aw)),
                              WALL_KEY_BASE * (w + 1) + atoms.tag[aw].astype(np.int64), np.full(len(aw), -1)))
        a, tj, wall, delta, point, r_eff, y, share, key, other = (np.concatenate([p[k] for p in parts]) for k in range(10))
        body = reg_ids[np.searchsorted(ms_ids, atoms.body[a])]
        return np.column_stack([body, key, atoms.tag[a], tj, wall, delta, point, hertz_force_n(delta, r_eff, y),
                                hertz_energy_j(delta, r_eff, y), share, other]).astype(float)

    def find(self, atoms: Atoms, body_of_ms: dict) -> ContactSet:
        """Every contact of a rock ball now, of every process (a rock-rock contact once for each body)."""
        ms_ids = np.array(sorted(body_of_ms), dtype=np.int64)
        reg_ids = np.array([body_of_ms[m] for m in ms_ids], dtype=np.int64)
        rows = self._local_rows(atoms, ms_ids, reg_ids) if ms_ids.size else _empty_rows()
        return ContactSet.from_rows(world().allgather_rows(rows))

    def samples(self, cs: ContactSet, interval_s: float) -> dict:
        """{body id: [ContactSample]} with approach = the overlap's growth since the previous sample
        over the time since it, ``interval_s`` (module doc; a contact new since then grew from 0)."""
        prev = self._prev
        d0 = np.array([prev.get(int(k), 0.0) for k in cs.key]) if len(cs.key) else np.zeros(0)
        approach = (cs.delta_m - d0) / interval_s
        self._prev = dict(zip((int(k) for k in cs.key), (float(d) for d in cs.delta_m)))
        out: dict = {}
        for k in range(len(cs.key)):
            out.setdefault(int(cs.body[k]), []).append(ContactSample(
                other_id=int(cs.key[k]), force_n=float(cs.force_n[k]), approach_m_per_s=float(approach[k]),
                share=float(cs.share[k]), point=(float(cs.point[k, 0]), float(cs.point[k, 1]), float(cs.point[k, 2])),
                other_body_id=int(cs.other[k])))
        return out

    @staticmethod
    def elastic_energy_j(cs: ContactSet) -> float:
        """Elastic energy (J) in the rock bodies' contacts (Hertz, 2/5 F delta); a rock-rock contact
        appears once per body, and counts once."""
        if not len(cs.key):
            return 0.0
        atom_pair = cs.tj >= 0
        lo = np.where(atom_pair, np.minimum(cs.ti, cs.tj), cs.ti)
        hi = np.where(atom_pair, np.maximum(cs.ti, cs.tj), -1 - cs.wall)
        _, first = np.unique(np.stack([lo, hi], axis=1), axis=0, return_index=True)
        return float(cs.energy_j[first].sum())
