"""The granular bed of the rockfall scene (runs inside YADE).

The bed is a square box of side ``extent_m`` and depth ``depth_m`` filled with spheres of
mean diameter ``d_m`` (uniform radius spread of +-``polydispersity``), of the lithology's
material (ViscElMat: E, rho, friction, restitution), on a fixed bottom wall.

On a coarser base (``base_d_m``, ``base_depth_m``): the base's cloud settles and is trimmed at
``base_depth_m``, then the bed's cloud settles on it and the top is trimmed at ``base_depth_m +
depth_m``; the base's grains are at least the bed's (``base_d_m`` >= ``d_m``; the soft settling lets a
few of the bed's grains into a coarser base: on the D/10 ground 5 % of them sit in the top half of a
base of grains twice their size).

Settling (:func:`settle`, run once per set of bed parameters by ``bed_settle.py``, then
cached by the host): a random loose cloud (``SpherePack.makeCloud``, seeded) twice the
target depth high falls under gravity in a walled box with Cundall's local damping 0.3;
to keep that cheap the spheres first have E/1000 (critical step 32 times longer; the
gravity overlaps stay below 0.2% of d), then are stiffened by factors of 10 up to E,
relaxing after each (interactions are rebuilt so they take the new stiffness). Spheres
reaching above ``depth_m`` are removed (flat top), and the bed relaxes once more. The
result holds the positions and radii only, at rest under the real stiffness, so a scene
built from it starts in equilibrium.

In a scene (:func:`add_bed`) the bed keeps its bottom wall (collision masks of
yade_scripts/ground.py: the lateral walls hold the bed spheres only, rock bodies meet the
apron's slabs there instead); ``far_field`` says what
surrounds the impact zone: ``"omitted"`` (default): nothing beyond the bed's extent, the
lateral walls of the settling box stay as rigid frictional walls; ``"absorbing"``: the same walls
and the bottom as viscous dashpots (``yade_scripts/far_field.py``); ``"fixed"``: spheres
farther than ``free_zone_m / 2`` from the impact axis (in x or y) are fixed
(``dynamic=False``: not integrated, a rigid rough boundary), and no lateral walls.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np
import yade
from yade import pack, utils
from yade.wrapper import (Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, Ig2_Sphere_Sphere_ScGeom,
                          Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop,
                          Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic, NewtonIntegrator)

from . import ground
from .contact import bed_material

BED_ALGORITHM_VERSION = 2   # part of the cache key (workflows/run/bedcache.py): bump when settling changes
#: part of the cache key of a bed on a coarser base only (a one-layer bed keeps its key): 2 = the base
#: settles and is trimmed at its depth before the bed's cloud falls on it (1 = both clouds at once,
#: which left the base 14 % too thick at D/10 and 2 D of D/2 grains where 1 D was asked at D/4)
BASE_SETTLE_VERSION = 2


def _walls(O, mat, extent_m: float, lateral: bool, bottom_mask: int = 1, lateral_mask: int = 1) -> list[int]:
    ids = [O.bodies.append(utils.wall(0.0, axis=2, sense=1, material=mat, mask=bottom_mask))]
    if lateral:
        h = extent_m / 2.0
        ids += [O.bodies.append(utils.wall(-h, axis=0, sense=1, material=mat, mask=lateral_mask)),
                O.bodies.append(utils.wall(h, axis=0, sense=-1, material=mat, mask=lateral_mask)),
                O.bodies.append(utils.wall(-h, axis=1, sense=1, material=mat, mask=lateral_mask)),
                O.bodies.append(utils.wall(h, axis=1, sense=-1, material=mat, mask=lateral_mask))]
    return ids


def _relax(O, max_steps: int, check_every: int = 200, tol: float = 0.05) -> int:
    """Run until YADE's unbalanced-force ratio is below ``tol`` (or ``max_steps``)."""
    done = 0
    while done < max_steps:
        O.run(check_every, True)
        done += check_every
        if utils.unbalancedForce() < tol:
            break
    return done


def _soft_dt(r_min_m: float, material: dict, young_pa: float) -> float:
    """0.3 of the P-wave step of the smallest grain at the softened modulus of this stage."""
    return 0.3 * r_min_m * math.sqrt(material["density_kg_per_m3"] / young_pa)


def _progress(factor: float, steps: int, O) -> None:
    print(f"rockfrag-progress: bed settle at E x {factor:g}: {steps} steps, {len(O.bodies)} bodies", flush=True)


def settle(bed: dict, material: dict, out_path: str, O=None) -> dict:
    """Settle the bed described by ``bed`` (keys of params["bed"]) and save it to ``out_path`` (.npz).

    Returns the metadata dict also stored next to it (``out_path`` + ".json").
    """
    O = O or yade.O
    d, L, H = bed["d_m"], bed["extent_m"], bed["depth_m"]
    g = bed.get("gravity_m_per_s2", 9.81)
    params = {"material": dict(material)}
    E = material["young_pa"]
    layers = [(d, H)]   # (grain, depth) from the top down
    if bed.get("base_depth_m"):   # a coarser base under the bed: it settles first, the bed's grains on it
        layers.append((bed["base_d_m"], bed["base_depth_m"]))
        H = H + bed["base_depth_m"]
    factor = 1e-3
    params["material"]["young_pa"] = E * factor
    mat = bed_material(params, O)
    _walls(O, mat, L, lateral=True)
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                        [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
        NewtonIntegrator(gravity=(0, 0, -g), damping=0.3),
    ]
    steps, r_min, z_top, top_k = 0, math.inf, 0.0, 0.0
    for k, (dk, hk) in enumerate(reversed(layers)):   # bottom up: each layer settles and is trimmed on the one below
        # a layer above a base also fills the base's rough top (valleys about half a base grain deep)
        h_fill = top_k + hk - z_top + (0.5 * layers[-k][0] if k > 0 else 0.0)
        top_k += hk
        cloud = pack.SpherePack()
        n_target = int(math.ceil(1.05 * 0.62 * L * L * h_fill / (math.pi / 6.0 * dk ** 3)))
        cloud.makeCloud(minCorner=(-L / 2, -L / 2, z_top), maxCorner=(L / 2, L / 2, z_top + 2.4 * h_fill),
                        rMean=dk / 2.0, rRelFuzz=bed["polydispersity"], num=n_target, periodic=False,
                        seed=int(bed["seed"]) + k)
        for c, r in cloud:
            O.bodies.append(utils.sphere(c, r, material=mat))
            r_min = min(r_min, r)
        O.dt = _soft_dt(r_min, material, E * factor)
        # YADE's unbalanced force leaves gravity out, so a cloud still falling looks balanced: a layered
        # bed's cloud first lands (1.5 x its fall time). A one-layer bed's settling is unchanged.
        if len(layers) > 1 and g > 0:
            n_land = int(math.ceil(1.5 * math.sqrt(2.0 * (2.4 * h_fill + dk) / g) / O.dt))
            O.run(n_land, True)
            steps += n_land
        steps += _relax(O, 400000)
        _progress(factor, steps, O)
        # trim the layer once settled soft: the top flat (no sphere above the bed's depth); a base by its
        # grains' centres, so that its surface lies about its depth, not a grain lower (a base of D/2 grains
        # 1 D deep, trimmed flat, kept 50 of its grains and let the bed's grains through to the floor)
        base = k < len(layers) - 1
        for b in list(O.bodies):
            if b is not None and b.dynamic and b.state.pos[2] + (0.0 if base else b.shape.radius) > top_k:
                O.bodies.erase(b.id)
        z_top = max(b.state.pos[2] + b.shape.radius for b in O.bodies if b is not None and b.dynamic)
    while factor < 1.0:   # then stiffen by factors of 10 up to E, relaxing after each
        factor *= 10.0
        mat.young = E * factor
        O.interactions.clear()
        O.dt = _soft_dt(r_min, material, E * factor)
        steps += _relax(O, 5000)
        _progress(factor, steps, O)
    xyzr = np.array([[b.state.pos[0], b.state.pos[1], b.state.pos[2], b.shape.radius]
                     for b in O.bodies if b is not None and b.dynamic], dtype=float)
    top = float((xyzr[:, 2] + xyzr[:, 3]).max())
    solid = float((4.0 / 3.0 * math.pi * xyzr[:, 3] ** 3).sum())
    meta = {"n_spheres": int(len(xyzr)), "top_z_m": top, "solid_fraction": solid / (L * L * top),
            "settle_steps": steps, "algorithm_version": BED_ALGORITHM_VERSION, "bed": bed}
    tmp = out_path + f".tmp{os.getpid()}.npz"
    np.savez(tmp, xyzr=xyzr)
    os.replace(tmp, out_path)
    with open(out_path + ".json.tmp", "w") as fh:
        json.dump(meta, fh, indent=2)
    os.replace(out_path + ".json.tmp", out_path + ".json")
    return meta


def load(path: str) -> np.ndarray:
    """(n, 4) array x, y, z, r (m) of a settled bed."""
    with np.load(path) as z:
        return np.array(z["xyzr"])


def add_bed(params: dict, xyzr: np.ndarray, O=None) -> dict:
    """Add the bed spheres and walls to the scene; returns ids: {"spheres", "free", "fixed", "walls"}."""
    O = O or yade.O
    bed = params["bed"]
    mat = bed_material(params, O)
    far = bed["far_field"]
    walls = _walls(O, mat, bed["extent_m"], lateral=(far in ("omitted", "absorbing")), bottom_mask=ground.BOTTOM_WALL_MASK,
                   lateral_mask=ground.LATERAL_WALL_MASK)
    half = bed["free_zone_m"] / 2.0
    spheres, free, fixed = [], [], []
    for x, y, z, r in xyzr:
        b = utils.sphere((float(x), float(y), float(z)), float(r), material=mat, mask=ground.BED_SPHERE_MASK)
        if far == "fixed" and (abs(x) > half or abs(y) > half):
            b.dynamic = False
            bid = O.bodies.append(b)
            fixed.append(bid)
        else:
            bid = O.bodies.append(b)
            free.append(bid)
        spheres.append(bid)
    return {"spheres": spheres, "free": free, "fixed": fixed, "walls": walls}


def top_below(xyzr: np.ndarray, x: float, y: float, radius_m: float) -> float:
    """Highest sphere top (m) within ``radius_m`` of (x, y) (whole bed if none)."""
    dx = np.hypot(xyzr[:, 0] - x, xyzr[:, 1] - y)
    sel = dx < radius_m
    z = xyzr[sel] if sel.any() else xyzr
    return float((z[:, 2] + z[:, 3]).max())
