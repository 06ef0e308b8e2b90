"""Benchmark: Laguerre-cell fragmentation against the per-cell ConvexHull floor.

For a parent (convex hull of a randomly perturbed sphere, ~50 vertices, radius
1 m) cut into N cells, prints the median wall time of
  * one ``fragment_polyhedron`` call (seeds, damped-Newton weight iterations, cells),
  * one ``laguerre_cells`` call with the converged seeds and weights,
  * the floor: ``scipy.spatial.ConvexHull`` of the parent, repeated N times,
and the ratios of the first two to the floor, measured side by side (the
repeats are interleaved, so machine load hits all three alike). Times are
CPU seconds of this process (time.process_time: less disturbed by other jobs
on a shared 2-core machine); the wall time of the fragmentation is shown too.

Run: .venv/bin/python bench/bench_laguerre.py [--sizes 20 50 100 400] [--repeats 5]
(also runs under Debian's /usr/bin/python3.11 with PYTHONPATH=.)
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import scipy
from scipy.spatial import ConvexHull

import breakage_plugin.fragmentation as frag_mod
import breakage_plugin.laguerre as lag_mod
from breakage_plugin import fragment_polyhedron, laguerre_cells


def parent_vertices(seed=0, n_points=80):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n_points, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    p *= 1.0 + 0.25 * rng.random((n_points, 1))
    return p[ConvexHull(p).vertices]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 50, 100, 400])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)

    parent = parent_vertices()
    contact = parent[np.argmin(parent[:, 2])]
    print(f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}")
    print(f"parent: {len(parent)} vertices, volume {ConvexHull(parent).volume:.4f} m^3; "
          f"targets: 1 + Pareto(1.5) volumes; median of {args.repeats} interleaved repeats")
    head = (f"{'cells':>5} {'wall frag s':>11} {'fragment s':>10} {'laguerre s':>10} {'floor s':>9} {'frag/floor':>10} "
            f"{'lag/floor':>9} {'newton it':>9} {'diagrams':>8} {'LPs':>5} {'median err':>10} {'max err':>9}")
    print(head)
    for n in args.sizes:
        targets = 1.0 + np.random.default_rng(args.seed + n).pareto(1.5, n)
        t_frag, t_lag, t_floor, t_wall = [], [], [], []
        for r in range(args.repeats):
            frag_mod._N_DIAGRAMS[0] = 0
            lag_mod._N_LP = 0
            w0, t0 = time.perf_counter(), time.process_time()
            res = fragment_polyhedron(parent, targets, contact, np.random.default_rng(args.seed))
            t_frag.append(time.process_time() - t0)
            t_wall.append(time.perf_counter() - w0)
            n_diag, n_lp = frag_mod._N_DIAGRAMS[0], lag_mod._N_LP
            t0 = time.process_time()
            cells = laguerre_cells(parent, res.seeds, res.weights)
            t_lag.append(time.process_time() - t0)
            t0 = time.process_time()
            for _ in range(n):
                ConvexHull(parent)
            t_floor.append(time.process_time() - t0)
        assert sum(c is None for c in cells) == 0
        f, lg, fl = np.median(t_frag), np.median(t_lag), np.median(t_floor)
        print(f"{n:>5} {np.median(t_wall):>11.3f} {f:>10.3f} {lg:>10.4f} {fl:>9.4f} {f / fl:>10.1f} {lg / fl:>9.1f} {res.iterations:>9} "
              f"{n_diag:>8} {n_lp:>5} {res.median_rel_error:>10.1e} {res.max_rel_error:>9.1e}")


if __name__ == "__main__":
    main()
