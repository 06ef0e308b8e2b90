"""Cost of a step of the default bed for the collider's verletDist, side by side in one YADE process.

    .venv/bin/python bench/bench_bed_step.py [--lithology hs_sandstone] [--steps 300] [--repeats 3]

The settled default bed (D/10 spheres, 3 D x 3 D x 1 D, shipped in data/beds, scaled to
D = 0.5 m) with its walls and the scene's bed contact law (ViscElMat), at rest under
gravity, at the rockfall scene's time step for that bed; for each
``InsertionSortCollider.verletDist`` (-0.5 is YADE's default: half the smallest radius)
it prints the CPU time per step (median over ``--repeats``, the values alternated), the
number of potential interactions and of real contacts. verletDist only sets how far a
body's bounding box reaches beyond it: the contacts are the same, the potential
interactions (bounding boxes that overlap, each checked by the Ig2 functor every step) are not.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.run.bedcache import ensure_bed, install_bed, reference_bed  # noqa: E402
from workflows.run.launcher import launch, log_tail, yade_command, yade_env  # noqa: E402
from workflows.scene.specs import RockfallSpec  # noqa: E402

VALUES = (-0.5, -0.2, -0.1, -0.05)

YADE_SCRIPT = r'''
import sys, time, json, statistics
sys.path.insert(0, {repo!r})
from yade import O
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, InteractionLoop,
                          Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom, Ip2_ViscElMat_ViscElMat_ViscElPhys,
                          Law2_ScGeom_ViscElPhys_Basic, NewtonIntegrator)
from yade_scripts import bed
params = json.load(open("params.json"))
xyzr = bed.load("bed.npz")
res = {{}}
for rep in range({repeats}):
    for vd in ({values!r} if rep % 2 == 0 else tuple(reversed({values!r}))):
        O.reset()
        bed.add_bed(params, xyzr)
        O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=vd),
                     InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                                     [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
                     NewtonIntegrator(gravity=(0, 0, -params["gravity_m_per_s2"]), damping=0.0)]
        O.dt = {dt!r}
        O.run(20, True)
        c0 = time.process_time()
        O.run({steps}, True)
        r = res.setdefault(str(vd), {{"cpu_ms": []}})
        r["cpu_ms"].append((time.process_time() - c0) / {steps} * 1e3)
        r["interactions"] = len(O.interactions)
        r["real"] = sum(1 for i in O.interactions if i.isReal)
json.dump(res, open("bench.json", "w"))
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lithology", default="hs_sandstone")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    spec = RockfallSpec(a.lithology, 0.5, 100.0, 1)
    params = spec.to_params()
    ensure_bed(reference_bed(params["bed"]), params["material"])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        install_bed(params["bed"], params["material"], tmp)
        (tmp / "params.json").write_text(json.dumps(params))
        dt = 0.3 * 0.5 * params["bed"]["d_m"] * 0.9 * (params["material"]["density_kg_per_m3"]
                                                        / params["material"]["young_pa"]) ** 0.5
        (tmp / "bench.py").write_text(YADE_SCRIPT.format(repo=str(REPO), repeats=a.repeats, values=VALUES,
                                                         steps=a.steps, dt=dt))
        run = launch(yade_command(tmp / "bench.py", 1), tmp, tmp / "log.txt", env=yade_env(1))
        if run.exit_code != 0 or not (tmp / "bench.json").is_file():
            print(log_tail(tmp / "log.txt", 6000), file=sys.stderr)
            return 1
        res = json.loads((tmp / "bench.json").read_text())
    base = None
    for vd in VALUES:
        r = res[str(vd)]
        med = sorted(r["cpu_ms"])[len(r["cpu_ms"]) // 2]
        base = base or med
        print(f"verletDist {vd:+.2f}: {med:6.2f} ms of CPU per step (median of {len(r['cpu_ms'])}; "
              f"x{med / base:.2f} of -0.5), {r['interactions']} potential interactions, {r['real']} real contacts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
