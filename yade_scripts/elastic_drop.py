"""A sphere dropped on a sphere bed, no breakage: YADE's side of the engine check (runs inside YADE).

Run in a directory holding ``case.json`` (written by workflows/studies/engine_check.py)::

    yade -j1 -x -n /path/to/yade_scripts/elastic_drop.py

``case.json``: ``repo``, ``material`` (a lithology row), ``law`` ("hertz": Hertz-Mindlin,
``Ip2_FrictMat_FrictMat_MindlinPhys(en=e, es=e)`` with ``Law2_ScGeom_MindlinPhys_Mindlin``, the
law of the LIGGGHTS scenes; "scene": the YADE rockfall bed's linear law, ViscElMat with
``Law2_ScGeom_ViscElPhys_Basic``), ``bed_file`` (x, y, z, r), ``bed_fixed`` (the bed spheres do not
move), ``walls`` (the bed's bottom wall, and its four lateral walls at ``extent_m`` when the bed
moves), ``frozen_below_m`` (bed spheres whose centre lies below it do not move: a rough floor the
same in both engines, whose flat walls differ: YADE's wall-sphere contact takes the wall as a
sphere of the other's radius, R* = r / 2, LIGGGHTS' as a plane, R* = r), ``sphere_diameter_m``, ``speed_m_per_s`` (downwards, at a gap ``gap_m`` above the highest
bed sphere under it), ``dt_s``, ``max_time_s``, ``gravity_m_per_s2``.

Writes ``drop.csv`` (one row per step: step, time_s, z_m, vz_m_per_s, contact_force_n = |sum of
the contact forces on the sphere|) and ``done.json``; the host reduces them to rebound height and
peak force the same way for both engines. Stops one step after the sphere, having left the bed,
passes its apex.
"""
from __future__ import annotations

import json
import math
import os
import sys

with open("case.json") as _fh:
    CASE = json.load(_fh)
sys.path.insert(0, CASE["repo"])

import numpy as np  # noqa: E402
from yade import O, utils  # noqa: E402
from yade.wrapper import (Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, FrictMat, Ig2_Sphere_Sphere_ScGeom,  # noqa: E402
                          Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop,
                          Ip2_FrictMat_FrictMat_MindlinPhys, Ip2_ViscElMat_ViscElMat_ViscElPhys,
                          Law2_ScGeom_MindlinPhys_Mindlin, Law2_ScGeom_ViscElPhys_Basic, NewtonIntegrator,
                          PyRunner, ViscElMat)


def drop_point(xyzr, r_s):
    """(x, y, z top) of the highest bed sphere within r_s of the axis: the drop falls on its top."""
    sel = np.nonzero(np.hypot(xyzr[:, 0], xyzr[:, 1]) < r_s)[0]
    k = sel[np.argmax(xyzr[sel, 2] + xyzr[sel, 3])]
    return float(xyzr[k, 0]), float(xyzr[k, 1]), float(xyzr[k, 2] + xyzr[k, 3])


def material(case):
    m = case["material"]
    common = dict(young=m["young_pa"], poisson=m["poisson"], density=m["density_kg_per_m3"],
                  frictionAngle=math.atan(m["friction_static"]))
    mat = ViscElMat(en=m["restitution"], **common) if case["law"] == "scene" else FrictMat(**common)
    O.materials.append(mat)
    return mat


def functors(case):
    e = case["material"]["restitution"]
    if case["law"] == "scene":
        return Ip2_ViscElMat_ViscElMat_ViscElPhys(), Law2_ScGeom_ViscElPhys_Basic()
    return Ip2_FrictMat_FrictMat_MindlinPhys(en=e, es=e), Law2_ScGeom_MindlinPhys_Mindlin()


class Recorder:
    def __init__(self, sid, case):
        self.sid = sid
        self.rows = []
        self.left = False
        self.touched = False
        self.max_time = case["max_time_s"]

    def __call__(self):
        b = O.bodies[self.sid]
        f = O.forces.f(self.sid)
        fn = float(f.norm())
        self.rows.append((O.iter, O.time, b.state.pos[2], b.state.vel[2], fn))
        if fn > 0:
            self.touched = True
        elif self.touched and b.state.vel[2] > 0:
            self.left = True
        if (self.left and b.state.vel[2] <= 0) or O.time >= self.max_time:
            O.pause()


def main():
    case = CASE
    mat = material(case)
    with np.load(case["bed_file"]) as z:
        xyzr = np.array(z["xyzr"])
    half = case["extent_m"] / 2.0
    if case["walls"]:
        O.bodies.append(utils.wall(0.0, axis=2, sense=1, material=mat))
        if not case["bed_fixed"]:
            for ax in (0, 1):
                O.bodies.append(utils.wall(-half, axis=ax, sense=1, material=mat))
                O.bodies.append(utils.wall(half, axis=ax, sense=-1, material=mat))
    below = float(case.get("frozen_below_m", 0.0))
    for x, y, zz, r in xyzr:
        b = utils.sphere((float(x), float(y), float(zz)), float(r), material=mat)
        b.dynamic = not (case["bed_fixed"] or zz < below)
        O.bodies.append(b)
    r_s = 0.5 * case["sphere_diameter_m"]
    x0, y0, top = drop_point(xyzr, r_s)
    sphere = utils.sphere((x0, y0, top + case["gap_m"] + r_s), r_s, material=mat)
    sphere.state.vel = (0.0, 0.0, -case["speed_m_per_s"])
    sid = O.bodies.append(sphere)
    ip2, law2 = functors(case)
    rec = Recorder(sid, case)
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()], [ip2], [law2]),
                 PyRunner(command="rec()", iterPeriod=1),
                 NewtonIntegrator(gravity=(0.0, 0.0, -case["gravity_m_per_s2"]), damping=0.0)]
    globals()["rec"] = rec
    O.dt = case["dt_s"]
    O.run()
    O.wait()
    with open("drop.csv.tmp", "w") as fh:
        fh.write("step,time_s,z_m,vz_m_per_s,contact_force_n\n")
        for row in rec.rows:
            fh.write(",".join(repr(float(v)) if k else str(int(v)) for k, v in enumerate(row)) + "\n")
    os.replace("drop.csv.tmp", "drop.csv")
    with open("done.json", "w") as fh:
        json.dump({"engine": "yade", "steps": O.iter, "law": case["law"]}, fh)


main()
