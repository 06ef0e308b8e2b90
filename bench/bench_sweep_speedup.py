"""Speed-up of two local sweep workers against one, on the same small sweep, in one run.

Runs the same small sweep (real YADE) with ``LocalExecutor(1)`` and
``LocalExecutor(2)`` into fresh directories, alternating the order over
``--repeats`` rounds, and prints the wall times and the ratio
t(1 worker) / t(2 workers) of each round and their median. Target: >= 1.7
on a 2-core machine.

Default sweep: ``--points`` seeds of the quick study's cheapest rockfall point
(its first lithology, block size and height, its fidelity, but breakage off so
that every run costs the same: with breakage on, one seed that breaks costs 10x
one that does not, and a sweep of a few points takes as long as its longest run);
the bed is settled before the timed sweeps. ``--scene drop-weight``: 0.02 m limestone particles
at ``--points`` velocities from 1 to 2.5 m/s.

    .venv/bin/python bench/bench_sweep_speedup.py [--repeats 3] [--points 8] [--scene rockfall|drop-weight] [--breakage]

The "cores busy" figure (CPU time of the YADE processes / wall time) tells
whether the runs are CPU-bound: a run that waits rather than computes speeds
up with more workers than cores too (YADE 2023.02's ``O.run(n, True)`` waits
about 40 ms per call; ``--record-period-steps`` makes the scene call it
less often). The load average printed before and after says how much other
work shared the two cores.
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from workflows.sweep.executors import LocalExecutor
from workflows.sweep.sweepfile import sweep_from_dict
from workflows.sweep.driver import run_sweep


def small_sweep(points: int, scene: str, record_period_steps: int | None = None, breakage: bool = False):
    if scene == "drop-weight":
        velocities = [round(1.0 + 1.5 * i / max(1, points - 1), 3) for i in range(points)]
        return sweep_from_dict({
            "sweep": {"name": "bench", "scene": "drop-weight", "lithologies": ["limestone"], "timeout_s": 600},
            "grid": {"particle_size_m": [0.02], "velocity_m_per_s": velocities},
            "replicates": {"seeds": [1]},
        })
    # rockfall: the quick study's fidelity, one block size, `points` seeds at one height
    from workflows.studies.study import load_preset

    q = load_preset("quick")
    return sweep_from_dict({
        "sweep": {"name": "bench", "scene": "rockfall", "lithologies": [q.lithologies[0]], "timeout_s": 1800},
        "grid": {"block_size_m": [q.grid["block_size_m"][0]], "height_m": [q.grid["height_m"][0]]},
        "replicates": {"seeds": list(range(1, points + 1))},
        "fidelity": dict(q.fidelity, breakage_enabled=breakage,
                         **({"record_period_steps": record_period_steps} if record_period_steps else {})),
        "override": [dict(o) for o in q.overrides if o["match"].get("block_size_m") in (None, q.grid["block_size_m"][0])],
    })


def timed(sweep, workers: int, root: Path) -> tuple[float, float]:
    """(wall s, CPU s of the YADE processes) of one sweep with ``workers`` local workers."""
    out = Path(tempfile.mkdtemp(prefix=f"w{workers}_", dir=root))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with open(os.devnull, "w") as devnull:
        res = run_sweep(sweep, out, executor=LocalExecutor(workers), progress=False, stream=devnull)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if res.failed:
        sys.exit(f"bench: {len(res.failed)} point(s) failed: {res.failed[:2]}")
    shutil.rmtree(out)
    return dt, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--scene", choices=("drop-weight", "rockfall"), default="rockfall")
    ap.add_argument("--record-period-steps", type=int, default=0,
                    help="rockfall: steps between the scene's records (each O.run(n, True) call waits ~40 ms "
                         "in YADE 2023.02, so a small period makes runs wait rather than compute); 0: scene default")
    ap.add_argument("--breakage", action="store_true",
                    help="rockfall: breakage on (runs then differ in cost by 10x: one seed breaks, another not, "
                         "and the sweep's time is that of its longest run)")
    a = ap.parse_args()
    sweep = small_sweep(a.points, a.scene, a.record_period_steps or None, a.breakage)
    root = Path(tempfile.mkdtemp(prefix="rockfrag_bench_sweep_"))
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores; other work on the machine inflates both times)",
          flush=True)
    if a.scene == "rockfall":  # settle the bed outside the timed sweeps (it is cached)
        timed(small_sweep(1, a.scene, a.record_period_steps or None, a.breakage), 1, root)
    ratios, t1s, t2s = [], [], []
    try:
        for r in range(a.repeats):
            if r % 2 == 0:
                (t1, c1), (t2, c2) = timed(sweep, 1, root), timed(sweep, 2, root)
            else:
                (t2, c2), (t1, c1) = timed(sweep, 2, root), timed(sweep, 1, root)
            t1s.append(t1)
            t2s.append(t2)
            ratios.append(t1 / t2)
            print(f"round {r + 1}: 1 worker {t1:.1f} s (YADE CPU {c1:.1f} s, {c1 / t1:.2f} cores busy), "
                  f"2 workers {t2:.1f} s (YADE CPU {c2:.1f} s, {c2 / t2:.2f} cores busy), "
                  f"speed-up {t1 / t2:.2f}", flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"sweep of {a.points} {a.scene} runs: median 1 worker {statistics.median(t1s):.1f} s, "
          f"2 workers {statistics.median(t2s):.1f} s; median speed-up {statistics.median(ratios):.2f} "
          f"(target >= 1.7)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
