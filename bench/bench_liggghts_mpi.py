"""LIGGGHTS on a large bed, one process against N (mpirun) from the same command, side by side.

    .venv/bin/python bench/bench_liggghts_mpi.py [--tiles 4] [--procs 2] [--max-time 0.004] [--out DIR]

The rockfall of a 0.5 m limestone block from 10 m, breakage on, on a bed of D/10 spheres ``--tiles``
x ``--tiles`` copies of the default 3 D x 3 D x 1 D bed wide (bed_tiles; 4: 12 D, 140,592 spheres),
run twice by ``rockfrag run rockfall --engine liggghts --threads P --set bed_tiles=...``: P = 1 and
P = ``--procs``. Prints, for each, the step loop's wall time and CPU time of process 0 per step and
per body-step (completed.json, whose CPU time is process 0's), and the speed-up in wall time and
in process 0's CPU time; then the same bed alone in LIGGGHTS (``--bed-steps`` steps in one ``run``,
no block, no Python between the steps), which separates LIGGGHTS' own scaling from the
multisphere body's and the Python driver's. The machine is shared: the load average is printed beside them, and on a
loaded machine the wall-time speed-up is what the other users left.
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
from workflows.run.launcher import launch, log_tail  # noqa: E402
from workflows.run.runner import prepare_run_dir, run_scene  # noqa: E402
from workflows.scene.specs import RockfallSpec  # noqa: E402

#: LIGGGHTS alone on the bed (no block, no Python between the steps): its own scaling
BED_ONLY = r'''
import json, os, sys, time
sys.path.insert(0, {repo!r})
import numpy as np
from liggghts_scripts.rockfall import build
from liggghts_scripts.mpi import world
params = json.load(open("params.json"))
sc = build(params, np.load("bed.npz")["xyzr"])
sc.lmp.command("timestep {dt!r}")
sc.lmp.run(20, setup=True)
t0, c0 = time.time(), time.process_time()
sc.lmp.run({steps})
w, c = time.time() - t0, time.process_time() - c0
if sc.lmp.rank == 0:
    json.dump({{"wall_s": w, "cpu_s_rank0": c, "steps": {steps}, "bodies": sc.lmp.natoms()}},
              open("bed_only.json", "w"))
world().finalize()
'''


def bed_only(spec, procs: int, work: Path, steps: int) -> dict:
    d = work / f"bed_np{procs}"
    d.mkdir(parents=True, exist_ok=True)
    params = spec.to_params()
    prepare_run_dir(spec, d, params)
    r_min = 0.45 * params["bed"]["d_m"]
    dt = 0.3 * r_min * (params["material"]["density_kg_per_m3"] / params["material"]["young_pa"]) ** 0.5
    (d / "bed_only.py").write_text(BED_ONLY.format(repo=str(REPO), dt=dt, steps=steps))
    res = launch(liggghts_engine.command("bed_only.py", procs), d, d / "log.txt", env=liggghts_engine.env(procs))
    if res.exit_code != 0 or not (d / "bed_only.json").is_file():
        raise RuntimeError(f"bed alone on {procs} process(es) failed:\n{log_tail(d / 'log.txt')}")
    b = json.loads((d / "bed_only.json").read_text())
    return {"procs": procs, "steps": steps, "bodies": b["bodies"], "wall_s": b["wall_s"], "cpu_s_rank0": b["cpu_s_rank0"],
            "wall_ms_per_step": b["wall_s"] / steps * 1e3, "cpu_ms_per_step_rank0": b["cpu_s_rank0"] / steps * 1e3,
            "wall_us_per_body_step": b["wall_s"] / (steps * b["bodies"]) * 1e6,
            "cpu_us_per_body_step_rank0": b["cpu_s_rank0"] / (steps * b["bodies"]) * 1e6}


def one(spec, procs: int, work: Path) -> dict:
    res = run_scene(spec, work / f"np{procs}", threads=procs, timeout_s=7200)
    if res.status != "completed":
        raise RuntimeError(f"{procs} process(es): {res.message}")
    done = json.loads((res.run_dir / "completed.json").read_text())
    loop = done["loop"]
    n, b = loop["loop_steps"], loop["n_bodies"]
    return {"procs": procs, "steps": n, "bodies": b, "wall_s": loop["loop_wall_s"], "cpu_s_rank0": loop["loop_cpu_s"],
            "wall_ms_per_step": loop["loop_wall_s"] / n * 1e3, "cpu_ms_per_step_rank0": loop["loop_cpu_s"] / n * 1e3,
            "wall_us_per_body_step": loop["loop_wall_s"] / (n * b) * 1e6,
            "cpu_us_per_body_step_rank0": loop["loop_cpu_s"] / (n * b) * 1e6,
            "mpi_processes": done["versions"].get("mpi_processes"), "run_dir": str(res.run_dir)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiles", type=int, default=4)
    ap.add_argument("--procs", type=int, default=2)
    ap.add_argument("--max-time", type=float, default=0.004)
    ap.add_argument("--bed-steps", type=int, default=400)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    spec = RockfallSpec("limestone", 0.5, 10.0, 1, breakage_enabled=True, bed_tiles=a.tiles, max_time_s=a.max_time,
                        end_criterion="max_time", engine="liggghts")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(a.out) if a.out else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        out = {"bed_width_D": 3 * a.tiles, "load_average": os.getloadavg()}
        out["serial"] = one(spec, 1, work)
        out["parallel"] = one(spec, a.procs, work)
        out["bed_only_serial"] = bed_only(spec, 1, work, a.bed_steps)
        out["bed_only_parallel"] = bed_only(spec, a.procs, work, a.bed_steps)
        out["load_average_after"] = os.getloadavg()
        for what, (s, p) in (("the rockfall (rockfrag run)", (out["serial"], out["parallel"])),
                             ("the bed alone (LIGGGHTS only)", (out["bed_only_serial"], out["bed_only_parallel"]))):
            for r in (s, p):
                print(f"{what}, {r['procs']} process(es), {r['bodies']:,} bodies, {r['steps']} steps: wall "
                      f"{r['wall_ms_per_step']:.1f} ms a step ({r['wall_us_per_body_step']:.3f} us a body-step), process 0 "
                      f"CPU {r['cpu_ms_per_step_rank0']:.1f} ms ({r['cpu_us_per_body_step_rank0']:.3f} us)")
            print(f"  speed-up with {a.procs} processes: wall {s['wall_s'] / p['wall_s']:.2f}, process 0 CPU "
                  f"{s['cpu_s_rank0'] / p['cpu_s_rank0']:.2f}")
        out["speedup_wall"] = out["serial"]["wall_s"] / out["parallel"]["wall_s"]
        out["speedup_cpu_rank0"] = out["serial"]["cpu_s_rank0"] / out["parallel"]["cpu_s_rank0"]
        print(f"load average before / after {out['load_average']} / {out['load_average_after']}")
        (work / "bench_liggghts_mpi.json").write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
