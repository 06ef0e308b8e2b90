"""A sphere dropped on a sphere bed, no breakage: LIGGGHTS' side of the engine check.

Run in a directory holding ``case.json`` (keys in yade_scripts/elastic_drop.py, the YADE side)::

    /usr/bin/python3.11 /path/to/liggghts_scripts/elastic_drop.py

Always LIGGGHTS' Hertz-Mindlin law of the scenes (``contact_model``); the dropped sphere is a plain
LIGGGHTS sphere of the lithology (atom type 2), the bed spheres type 1 (frozen with ``fix freeze``
and not integrated when ``bed_fixed``). Every step (``run 1``): the sphere's z, vz and the
contact force = |f - m g| (LIGGGHTS' per-atom force holds gravity). Writes ``drop.csv`` and
``done.json`` as the YADE side.
"""
from __future__ import annotations

import json
import os
import sys

with open("case.json") as _fh:
    CASE = json.load(_fh)
sys.path.insert(0, CASE["repo"])

import numpy as np  # noqa: E402

from liggghts_scripts.contact_model import BED_TYPE, ROCK_TYPE, ContactMap  # noqa: E402
from liggghts_scripts.engine import Liggghts, condense_screen  # noqa: E402
from liggghts_scripts.scene import HEADER, write_data_file  # noqa: E402


def drop_point(xyzr, r_s):
    """The YADE side's rule (yade_scripts/elastic_drop.py)."""
    sel = np.nonzero(np.hypot(xyzr[:, 0], xyzr[:, 1]) < r_s)[0]
    k = sel[np.argmax(xyzr[sel, 2] + xyzr[sel, 3])]
    return float(xyzr[k, 0]), float(xyzr[k, 1]), float(xyzr[k, 2] + xyzr[k, 3])


def main():
    case = CASE
    m = case["material"]
    with np.load(case["bed_file"]) as z:
        xyzr = np.array(z["xyzr"])
    half = case["extent_m"] / 2.0
    r_s = 0.5 * case["sphere_diameter_m"]
    x0, y0, top = drop_point(xyzr, r_s)
    z0 = top + case["gap_m"] + r_s
    rho = m["density_kg_per_m3"]
    spheres = [(BED_TYPE, r, rho, x, y, zz) for x, y, zz, r in xyzr] + [(ROCK_TYPE, r_s, rho, x0, y0, z0)]
    box = (np.array([-half - 1.0, -half - 1.0, -0.1]), np.array([half + 1.0, half + 1.0, z0 + 2.0]))
    write_data_file("drop.data", spheres, box)
    lmp = Liggghts()
    cm = ContactMap({"material": m})
    lmp.commands(HEADER)
    lmp.command("read_data drop.data")
    lmp.command(f"neighbor {0.1 * float(xyzr[:, 3].min())!r} bin")
    lmp.command("neigh_modify delay 0")
    lmp.commands(cm.commands())
    g = case["gravity_m_per_s2"]
    lmp.command(f"fix gravi all gravity {g!r} vector 0.0 0.0 -1.0")
    if case["walls"]:
        lmp.command(cm.wall_command("w0", "zplane", 0.0))
        if not case["bed_fixed"]:
            for k, (ax, pos) in enumerate((("xplane", -half), ("xplane", half), ("yplane", -half), ("yplane", half))):
                lmp.command(cm.wall_command(f"w{k + 1}", ax, pos))
    lmp.command(f"group bed type {BED_TYPE}")
    lmp.command(f"group drop type {ROCK_TYPE}")
    below = float(case.get("frozen_below_m", 0.0))
    floor = [k + 1 for k, (_, _, zz, _) in enumerate(xyzr) if zz < below]
    if case["bed_fixed"]:
        lmp.command("fix frz bed freeze")
        lmp.command("fix integr drop nve/sphere")
    elif floor:
        lmp.command("group floor id " + " ".join(map(str, floor)))
        lmp.command("group moving subtract all floor")
        lmp.command("fix frz floor freeze")
        lmp.command("fix integr moving nve/sphere")
    else:
        lmp.command("fix integr all nve/sphere")
    lmp.command(f"velocity drop set 0.0 0.0 {-case['speed_m_per_s']!r} units box")
    lmp.command(f"timestep {case['dt_s']!r}")
    lmp.command("thermo 1000000000")
    lmp.command("run 0")
    k = len(xyzr)                  # the dropped sphere is the last atom
    mass = rho * 4.0 / 3.0 * np.pi * r_s ** 3
    rows, touched, left, step, t = [], False, False, 0, 0.0
    while True:
        lmp.run(1)
        step += 1
        t += case["dt_s"]
        x, v, f = lmp.atom("x", 3), lmp.atom("v", 3), lmp.atom("f", 3)
        fc = f[k] + np.array([0.0, 0.0, mass * g])
        fn = float(np.linalg.norm(fc))
        rows.append((step, t, float(x[k, 2]), float(v[k, 2]), fn))
        if fn > 1e-9 * mass * g:
            touched = True
        elif touched and v[k, 2] > 0:
            left = True
        if (left and v[k, 2] <= 0) or t >= case["max_time_s"]:
            break
    with open("drop.csv.tmp", "w") as fh:
        fh.write("step,time_s,z_m,vz_m_per_s,contact_force_n\n")
        for row in rows:
            fh.write(",".join(repr(float(v)) if j else str(int(v)) for j, v in enumerate(row)) + "\n")
    os.replace("drop.csv.tmp", "drop.csv")
    with open("done.json", "w") as fh:
        json.dump({"engine": "liggghts", "steps": step, "law": "hertz"}, fh)
    condense_screen()


main()
