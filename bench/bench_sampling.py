"""Fidelity, fragment counts and speed of ``sample_fragment_volumes``.

For each lithology and t10 in (0.01, 0.05, 0.2, A), draws a 1 m parent many times
and prints the largest deviation of the mean sampled cumulative volume fraction
passing d/75 ... d/1.2 (and the fines, at the min size) from the progeny curve,
with its standard error, plus the median fragment count and the median time per call.

Run: .venv/bin/python bench/bench_sampling.py [--draws 4000] [--min-size 0.05] [--seed0 100000]
(also runs under Debian's /usr/bin/python3.11 with PYTHONPATH=.)
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from breakage_plugin import load_material, progeny_passing, sample_fragment_volumes

V1 = math.pi / 6.0  # a 1 m sphere: sizes read as d / d_parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=4000)
    ap.add_argument("--min-size", type=float, default=0.05, help="min size as a fraction of d_parent")
    ap.add_argument("--seed0", type=int, default=100000)
    args = ap.parse_args(argv)
    ms = args.min_size
    edges = np.unique(np.clip([ms, 1 / 75, 1 / 50, 1 / 25, 0.1, 0.25, 0.5, 1 / 1.5, 1 / 1.2, 1.0], ms, 1.0))
    print(f"min size d/{1 / ms:.3g}, {args.draws} draws per row")
    for name in ("hs_sandstone", "limestone", "ls_sandstone"):
        mat = load_material(name)
        for t in (0.01, 0.05, 0.2, mat.t10_max):
            rows, counts, times = [], [], []
            for seed in range(args.seed0, args.seed0 + args.draws):
                rng = np.random.default_rng(seed)
                t0 = time.perf_counter()
                s = sample_fragment_volumes(V1, t, mat, ms, rng)
                times.append(time.perf_counter() - t0)
                h, _ = np.histogram(s.sizes_m, bins=edges, weights=s.volumes_m3 / V1)
                f0 = s.fines_volume_m3 / V1
                rows.append(np.concatenate(([f0], f0 + np.cumsum(h))))
                counts.append(s.n_fragments)
            rows = np.array(rows)
            dev = np.abs(rows.mean(axis=0) - progeny_passing(edges, t, mat))
            se = rows.std(axis=0) / math.sqrt(args.draws)
            i = int(np.argmax(dev))
            print(f"{name:13s} t10={t:.3f}  max|dF|={dev[i]:.4f} (se {se[i]:.4f}) at d/{1 / edges[i]:.3g}"
                  f"  median n_fragments {np.median(counts):.0f}  median {np.median(times) * 1e3:.2f} ms/call")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
