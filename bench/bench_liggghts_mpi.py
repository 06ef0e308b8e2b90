"""LIGGGHTS on a large bed, one process against N (mpirun) from the same command, side by side.

    .venv/bin/python bench/bench_liggghts_mpi.py [--tiles 4] [--procs 2] [--max-time 0.004] [--out DIR]

The rockfall of a 0.5 m limestone block from 10 m, breakage on, on a bed of D/10 spheres ``--tiles``
x ``--tiles`` copies of the default 3 D x 3 D x 1 D bed wide (bed_tiles; 4: 12 D, 140,592 spheres),
run twice by ``rockfrag run rockfall --engine liggghts --threads P --set bed_tiles=...``: P = 1 and
P = ``--procs``. Prints, for each, the step loop's wall time and CPU time of process 0 per step and
per body-step (completed.json, whose CPU time is process 0's), and the speed-up in wall time and
in process 0's CPU time. The machine is shared: the load average is printed beside them, and on a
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

from workflows.run.runner import run_scene  # noqa: E402
from workflows.scene.specs import RockfallSpec  # noqa: E402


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
        out["load_average_after"] = os.getloadavg()
        s, p = out["serial"], out["parallel"]
        out["speedup_wall"] = s["wall_s"] / p["wall_s"]
        out["speedup_cpu_rank0"] = s["cpu_s_rank0"] / p["cpu_s_rank0"]
        for r in (s, p):
            print(f"{r['procs']} process(es), {r['bodies']:,} bodies, {r['steps']} steps: wall {r['wall_ms_per_step']:.1f} ms a "
                  f"step ({r['wall_us_per_body_step']:.3f} us a body-step), process 0 CPU {r['cpu_ms_per_step_rank0']:.1f} ms "
                  f"({r['cpu_us_per_body_step_rank0']:.3f} us)")
        print(f"speed-up with {a.procs} processes: wall {out['speedup_wall']:.2f}, process 0 CPU {out['speedup_cpu_rank0']:.2f}; "
              f"load average before / after {out['load_average']} / {out['load_average_after']}")
        (work / "bench_liggghts_mpi.json").write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
