"""Throughput of the generated rockfall scene against a hand-written minimal YADE script,
and the peak memory of the default rockfall scene.

    .venv/bin/python bench/bench_rockfall_throughput.py [--quick] [--repeats 3] [--time 0.004]

1. Runs the generated scene (``rockfrag run rockfall`` defaults: limestone, D = 1 m,
   h = 10 m; ``--quick``: D = 0.2 m on a small bed) for ``--time`` simulated seconds, and
   reads its stepping-loop wall time from completed.json (setup and output writing
   excluded). Then runs, in the same run directory, a hand-written minimal script with
   the same bodies (same builders, same bed file, same seed) and the same laws (same
   functors, the same rock-contact PyRunner), stepping the same number of steps with a
   single ``O.run(n, True)``: no recorders, guards, VTK or progress. Alternates the two
   ``--repeats`` times and prints the median body-steps/s of each, their ratio, and the
   median of the back-to-back pair ratios (robust to a load that drifts between pairs;
   target >= 0.95).
2. Peak memory: max RSS of ``yade`` running the generated default scene (measured with
   /usr/bin/time -v on its first repeat; target < 2 GiB).
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.run.launcher import launch, log_tail, yade_command, yade_env  # noqa: E402
from workflows.run.runner import run_scene  # noqa: E402
from workflows.scene.specs import RockfallSpec  # noqa: E402

MINIMAL = r'''
import sys, time, json
sys.path.insert(0, {repo!r})
import numpy
from yade import O, log
from yade.wrapper import *
from yade_scripts import bed, contact, rockfall, timestep
from yade_scripts.registry import RockRegistry
log.setLevel("Polyhedra_support.cpp", log.ERROR)
params = json.load(open("params.json"))
rng = numpy.random.default_rng([params["seed"], 0])
registry = RockRegistry()
xyzr = bed.load("bed.npz")
bed.add_bed(params, xyzr)
rockfall.add_block(params, registry, rng, xyzr)
rock_contacts = contact.RockContactLaw(params, registry)
O.engines = [ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Polyhedra_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom(), Ig2_Sphere_Polyhedra_ScGeom()],
                    [Ip2_ViscElMat_ViscElMat_ViscElPhys(), Ip2_FrictMat_PolyhedraMat_FrictPhys()],
                    [Law2_ScGeom_ViscElPhys_Basic(), Law2_ScGeom_FrictPhys_CundallStrack(sphericalBodies=False)]),
    PyRunner(command="rock_contacts()", iterPeriod=1),
    NewtonIntegrator(gravity=(0, 0, -params["gravity_m_per_s2"]), damping=0.0)]
O.trackEnergy = True
timestep.set_timestep(O, params, registry)
n = {steps}
t0 = time.time()
O.run(n, True)
json.dump({{"loop_wall_s": time.time() - t0, "loop_steps": n, "n_bodies": len(O.bodies)}}, open("minimal.json", "w"))
'''


def body_steps_per_s(d: dict) -> float:
    return d["n_bodies"] * d["loop_steps"] / d["loop_wall_s"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a small scene (seconds) instead of the default one")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--time", type=float, default=0.004, help="simulated seconds per run")
    ap.add_argument("--out", default="/tmp/rockfrag-bench-rockfall")
    args = ap.parse_args(argv)
    if args.quick:
        spec = RockfallSpec("limestone", 0.2, 2.0, 1, bed_size_ratio=5.0, bed_extent_factor=2.5,
                            bed_depth_factor=0.6, max_time_s=args.time, vtk_frames=0)
    else:
        spec = RockfallSpec("limestone", 1.0, 10.0, 1, max_time_s=args.time, vtk_frames=0)
    out = Path(args.out)
    gen, mini, rss = [], [], None
    for rep in range(args.repeats):
        res = run_scene(spec, out / f"gen{rep}", force=True)
        if res.status != "completed":
            print("generated scene failed:", res.message)
            return 1
        gen.append(body_steps_per_s(res.info["loop"]))
        d = res.run_dir
        (d / "minimal.py").write_text(MINIMAL.format(repo=str(REPO), steps=res.info["loop"]["loop_steps"]))
        r = launch(yade_command("minimal.py", 1), d, d / "minimal_log.txt", env=yade_env(1))
        if r.exit_code != 0:
            print(log_tail(d / "minimal_log.txt", 4000))
            return 1
        mini.append(body_steps_per_s(json.loads((d / "minimal.json").read_text())))
        if rep == 0 and shutil.which("/usr/bin/time"):
            launch(["/usr/bin/time", "-v", *yade_command("scene.py", 1)], d, d / "time_log.txt", env=yade_env(1))
            m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", log_tail(d / "time_log.txt"))
            rss = int(m.group(1)) / 2 ** 20 if m else None
        print(f"repeat {rep}: generated {gen[-1]:.4g} body-steps/s, minimal {mini[-1]:.4g} body-steps/s", flush=True)
    g, m = statistics.median(gen), statistics.median(mini)
    n_bodies = res.info["loop"]["n_bodies"]
    print(f"scene: {'quick' if args.quick else 'default'} rockfall, {n_bodies} bodies, "
          f"{res.info['loop']['loop_steps']} steps per run, {args.repeats} repeats (medians)")
    paired = statistics.median(a / b for a, b in zip(gen, mini))
    print(f"throughput generated/minimal = {g:.4g} / {m:.4g} body-steps/s: ratio of medians {g / m:.3f}, "
          f"median of back-to-back pair ratios {paired:.3f} (target >= 0.95)")
    if rss is not None:
        print(f"peak memory (max RSS of yade running the generated scene) = {rss:.3f} GiB (target < 2 GiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
