"""YADE against LIGGGHTS, one core each, side by side in one run: the cost of a body-step.

    .venv/bin/python bench/bench_engines.py [--lithology limestone] [--bed-steps 500] [--max-time 0.02] [--out DIR]

1. A settled-bed step: the default bed (D/10 spheres, 3 D x 3 D x 1 D on its 2 D base of D/5
   spheres, 11,732 spheres for limestone, shipped in data/beds, scaled to D = 0.5 m) at rest under gravity with its walls, each
   engine with its scene's law (YADE: ViscElMat, linear; LIGGGHTS: Hertz-Mindlin), the same time
   step; CPU time per step and per sphere-step, ``--bed-steps`` steps after 50 of warm-up.
2. A breaking run: the rockfall of a 0.5 m limestone block from 60 m on that bed
   (``rockfrag run rockfall ... --engine yade|liggghts``, breakage on, ``end_criterion`` max_time,
   ``--max-time`` s simulated): the run's step-loop CPU time over steps x bodies (completed.json),
   breakages included (YADE's callback and its replacements, LIGGGHTS' Python driver and its).

Prints each number and the ratio YADE / LIGGGHTS; writes DIR/bench_engines.json. The machine's
load average is printed too: the machine is shared, CPU times are what to compare.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.run import liggghts_engine  # noqa: E402
from workflows.run.bedcache import install_bed  # noqa: E402
from workflows.run.launcher import launch, log_tail, yade_command, yade_env  # noqa: E402
from workflows.run.runner import run_scene  # noqa: E402
from workflows.scene.specs import RockfallSpec  # noqa: E402

YADE_BED = r'''
import json, sys, time
sys.path.insert(0, {repo!r})
from yade import O
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, InteractionLoop,
                          Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom, Ip2_ViscElMat_ViscElMat_ViscElPhys,
                          Law2_ScGeom_ViscElPhys_Basic, NewtonIntegrator)
from yade_scripts import bed
params = json.load(open("params.json"))
ids = bed.add_bed(params, bed.load("bed.npz"))
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=-0.1),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                             [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
             NewtonIntegrator(gravity=(0, 0, -params["gravity_m_per_s2"]), damping=0.0)]
O.dt = {dt!r}
O.run(50, True)
c0 = time.process_time()
O.run({steps}, True)
json.dump({{"cpu_s": time.process_time() - c0, "steps": {steps}, "spheres": len(ids["spheres"])}}, open("bench.json", "w"))
'''

LIGGGHTS_BED = r'''
import json, sys, time
sys.path.insert(0, {repo!r})
import numpy as np
from liggghts_scripts.rockfall import build
params = json.load(open("params.json"))
xyzr = np.load("bed.npz")["xyzr"]
sc = build(params, xyzr)
sc.lmp.command("timestep {dt!r}")
sc.lmp.run(50, setup=True)
c0 = time.process_time()
sc.lmp.run({steps}, setup=False)
json.dump({{"cpu_s": time.process_time() - c0, "steps": {steps}, "spheres": len(xyzr)}}, open("bench.json", "w"))
'''


def bed_step(engine: str, spec: RockfallSpec, steps: int, work: Path) -> dict:
    params = spec.to_params()
    d = work / f"bed_{engine}"
    d.mkdir()
    install_bed(params["bed"], params["material"], d)
    (d / "params.json").write_text(json.dumps(params))
    r_min = 0.45 * params["bed"]["d_m"]
    dt = 0.3 * r_min * (params["material"]["density_kg_per_m3"] / params["material"]["young_pa"]) ** 0.5
    script = (YADE_BED if engine == "yade" else LIGGGHTS_BED).format(repo=str(REPO), dt=dt, steps=steps)
    (d / "bench.py").write_text(script)
    cmd, env = ((yade_command("bench.py", 1), yade_env(1)) if engine == "yade"
                else (liggghts_engine.command("bench.py", 1), liggghts_engine.env(1)))
    res = launch(cmd, d, d / "log.txt", env=env)
    if res.exit_code != 0 or not (d / "bench.json").is_file():
        raise RuntimeError(f"{engine} bed step failed:\n{log_tail(d / 'log.txt')}")
    b = json.loads((d / "bench.json").read_text())
    b["ms_per_step"] = b["cpu_s"] / b["steps"] * 1e3
    b["us_per_body_step"] = b["cpu_s"] / (b["steps"] * b["spheres"]) * 1e6
    return b


def breaking_run(engine: str, spec: RockfallSpec, work: Path) -> dict:
    res = run_scene(spec.replace(engine=engine), work / f"run_{engine}", timeout_s=7200)
    if res.status != "completed":
        raise RuntimeError(f"{engine} breaking run failed: {res.message}")
    done = json.loads((res.run_dir / "completed.json").read_text())
    loop = done["loop"]
    n_brk = max(sum(1 for _ in open(res.run_dir / "ledger.csv")) - 1, 0)
    return {"steps": loop["loop_steps"], "bodies": loop["n_bodies"], "cpu_s": loop["loop_cpu_s"],
            "us_per_body_step": loop["loop_cpu_s"] / (loop["loop_steps"] * loop["n_bodies"]) * 1e6,
            "ms_per_step": loop["loop_cpu_s"] / loop["loop_steps"] * 1e3, "breakages": n_brk,
            "run_dir": str(res.run_dir)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lithology", default="limestone")
    ap.add_argument("--bed-steps", type=int, default=500)
    ap.add_argument("--max-time", type=float, default=0.02)
    ap.add_argument("--out", default=None, help="keep the runs and bench_engines.json here (default: a temporary dir)")
    a = ap.parse_args(argv)
    spec = RockfallSpec(a.lithology, 0.5, 60.0, 1, breakage_enabled=True, max_time_s=a.max_time,
                        end_criterion="max_time")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(a.out) if a.out else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        out = {"load_average": os.getloadavg(), "bed": {}, "breaking_run": {}}
        for engine in ("yade", "liggghts"):
            out["bed"][engine] = bed_step(engine, spec, a.bed_steps, work)
        for engine in ("yade", "liggghts"):
            out["breaking_run"][engine] = breaking_run(engine, spec, work)
        out["load_average_after"] = os.getloadavg()
        for part in ("bed", "breaking_run"):
            y, g = out[part]["yade"], out[part]["liggghts"]
            out[part]["ratio_yade_over_liggghts"] = y["us_per_body_step"] / g["us_per_body_step"]
            print(f"{part}: YADE {y['ms_per_step']:.2f} ms a step ({y['us_per_body_step']:.3f} us a body-step), "
                  f"LIGGGHTS {g['ms_per_step']:.2f} ms ({g['us_per_body_step']:.3f} us): "
                  f"YADE / LIGGGHTS = {out[part]['ratio_yade_over_liggghts']:.2f}"
                  + (f"; breakages {y['breakages']} / {g['breakages']}" if part == "breaking_run" else ""))
        print(f"load average before / after: {out['load_average']} / {out['load_average_after']}")
        (work / "bench_engines.json").write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
