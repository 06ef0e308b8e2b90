"""Rendering's share of a quick sweep: the same sweep with and without the run pictures, side by side.

Each round runs the same small sweep (real YADE, two local workers) twice into fresh
directories, once with ``after_run=RunFigureWriter()`` (figures/initial.png and
final.png of every run, 640 px in a 256-colour palette, drawn on one rendering thread
beside the sweep, as ``rockfrag sweep`` does) and once without, alternating which goes
first. It prints per round:

* the wall times and their ratio with / without (the target: <= 1.05);
* the CPU of rendering: this process's CPU time (rendering is the only real work done
  in it; YADE runs in child processes) with pictures minus without, against the YADE
  CPU time (children) of the sweep with pictures: the share of the machine's work that
  the pictures cost, which the load of other jobs does not blur;
* the rendering thread's busy time and the part of it left after the last run (the
  pictures of the last runs, which nothing overlaps).

Default sweep: the quick study's points for one lithology and one seed (its fidelity: bed
D/4, 4 D wide, 0.5 D deep, 0.03 s, breakage on, fragments >= 0.2 D; limestone, D in
{0.5, 1} m, h in {2, 6, 16.5, 60, 200} m, seed 1): ten runs, the quick study's mix of
cheap runs that do not break and dearer ones that do (``--heights 2 6`` gives the four
cheapest, which never break). The first round with pictures also pays the process's
first picture (VTK's start and shaders, about 1 s of CPU, once per sweep), so the median
over rounds is quoted. The wall ratio depends on the machine's load; the CPU share less.

    .venv/bin/python bench/bench_rendering_share.py [--repeats 3] [--heights 2 6 16.5 60 200] [--sizes 0.5 1.0]
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from workflows.present.run_figures import RunFigureWriter
from workflows.sweep.driver import run_sweep
from workflows.sweep.executors import LocalExecutor
from workflows.sweep.sweepfile import sweep_from_dict


def quick_sweep(sizes, heights, name) -> object:
    return sweep_from_dict({
        "sweep": {"name": name, "scene": "rockfall", "lithologies": ["limestone"], "timeout_s": 900},
        "grid": {"block_size_m": list(sizes), "height_m": list(heights)},
        "replicates": {"seeds": [1]},
        "fidelity": {"breakage_enabled": True, "bed_size_ratio": 4.0, "bed_extent_factor": 4.0,
                     "bed_depth_factor": 0.5, "max_time_s": 0.03},
        # the quick preset: no fragment below 0.2 D is made a body (0.1 m for 0.5 m, 0.2 m for 1 m)
        "override": [{"match": {"block_size_m": D}, "fidelity": {"min_fragment_size_m": 0.2 * D}} for D in sizes],
    })


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def one_sweep(sweep, out: Path, pictures: bool) -> dict:
    writer = RunFigureWriter() if pictures else None
    t0, cpu0, kids0 = time.perf_counter(), time.process_time(), _children_cpu()
    res = run_sweep(sweep, out, executor=LocalExecutor(2), progress=False, stream=open(os.devnull, "w"),
                    after_run=writer)
    wall = time.perf_counter() - t0
    out_info = dict(wall_s=wall, host_cpu_s=time.process_time() - cpu0, yade_cpu_s=_children_cpu() - kids0,
                    completed=len(res.completed_now), failed=len(res.failed_now))
    if writer is not None:
        out_info.update(render_busy_s=writer.total_s, n_pictured=writer.n_runs)
        writer.close()
        missing = [d for d in res.run_dirs() if not (d / "figures" / "final.png").is_file()]
        if missing:
            raise SystemExit(f"pictures missing in {missing}")
    return out_info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.5, 1.0])
    ap.add_argument("--heights", type=float, nargs="+", default=[2.0, 6.0, 16.5, 60.0, 200.0])
    ap.add_argument("--keep", action="store_true", help="keep the sweep directories")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_rendering_"))
    print(f"load average before: {os.getloadavg()[0]:.1f}; sweep directories under {tmp}")
    # settle the beds (and warm the caches) before anything is timed
    run_sweep(quick_sweep(args.sizes[:1], args.heights[:1], "warm"), tmp / "warm", executor=LocalExecutor(1),
              progress=False, stream=open(os.devnull, "w"))
    ratios, cpu_shares = [], []
    for k in range(args.repeats):
        order = (True, False) if k % 2 == 0 else (False, True)
        got = {}
        for pictures in order:
            sweep = quick_sweep(args.sizes, args.heights, f"r{k}{'p' if pictures else 'n'}")
            got[pictures] = one_sweep(sweep, tmp / f"round{k}-{'pictures' if pictures else 'none'}", pictures)
        on, off = got[True], got[False]
        ratio = on["wall_s"] / off["wall_s"]
        cpu_share = (on["host_cpu_s"] - off["host_cpu_s"]) / on["yade_cpu_s"]
        ratios.append(ratio)
        cpu_shares.append(cpu_share)
        print(f"round {k + 1}: with pictures {on['wall_s']:.1f} s, without {off['wall_s']:.1f} s, ratio {ratio:.3f}; "
              f"rendering CPU {on['host_cpu_s'] - off['host_cpu_s']:.2f} s = {cpu_share:.1%} of YADE's "
              f"{on['yade_cpu_s']:.1f} s; rendering thread busy {on['render_busy_s']:.1f} s for "
              f"{on['n_pictured']} runs ({on['completed']}+{off['completed']} completed, "
              f"{on['failed']}+{off['failed']} failed)")
    print(f"median wall ratio with/without pictures: {statistics.median(ratios):.3f} (target <= 1.05)")
    print(f"median rendering CPU share: {statistics.median(cpu_shares):.1%}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
