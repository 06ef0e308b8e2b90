"""Where a run's pieces are at given times: depth below the bed's top and distance from the drop axis.

    .venv/bin/python bench/piece_depth.py RUN_DIR [T_S ...]     # default: the last VTK frame

For each time, the rock VTK frame nearest to it (vtk/rocks.pvd): the number of pieces and their
mass; how many lie deeper than 1 D below the bed's top (the default bed's base of coarser grains
begins there, docs/convergence.md) and their share of the pieces' mass; the median, 90th
percentile and deepest piece's depth (D); the median and 90th percentile of the horizontal
distance from the drop axis (D); how many are outside the bed's footprint (handed on to the
run-out); how many are faster than the rest speed. A piece's position is its cell's centroid
(workflows/analysis/reading.read_vtk_bodies). Used to compare the default bed with a bed of the ground's grains all the way down
(docs/convergence.md, "Where the pieces go").
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.analysis.reading import read_pvd, read_vtk_bodies  # noqa: E402


def describe(run_dir: Path, t_s: float | None) -> str:
    params = json.loads((run_dir / "params.json").read_text())
    d_m = float(params["block_size_m"])
    half_m = 0.5 * float(params["bed"]["extent_m"])
    xyzr = np.load(run_dir / "bed.npz")["xyzr"]
    top_m = float((xyzr[:, 2] + xyzr[:, 3]).max())
    series = read_pvd(run_dir / "vtk" / "rocks.pvd")
    row = series.iloc[-1] if t_s is None else series.iloc[int((series["time_s"] - t_s).abs().argmin())]
    t, bodies = float(row["time_s"]), read_vtk_bodies(row["file"])
    pos = bodies[["x_m", "y_m", "z_m"]].to_numpy(dtype=float)
    mass, speed = bodies["mass_kg"].to_numpy(dtype=float), bodies["speed_m_per_s"].to_numpy(dtype=float)
    depth = (top_m - pos[:, 2]) / d_m
    radial = np.hypot(pos[:, 0], pos[:, 1]) / d_m
    deep = depth > 1.0
    outside = (np.abs(pos[:, 0]) > half_m) | (np.abs(pos[:, 1]) > half_m)
    moving = speed > 0.1 * np.sqrt(float(params["gravity_m_per_s2"]) * d_m)
    return (f"t {t:.3f} s: {len(mass)} pieces ({mass.sum():.1f} kg); deeper than 1 D: {deep.sum()} "
            f"({100 * mass[deep].sum() / mass.sum():.1f} % of the mass); depth / D median {np.median(depth):.2f}, "
            f"p90 {np.percentile(depth, 90):.2f}, deepest {depth.max():.2f}; from the axis / D median "
            f"{np.median(radial):.2f}, p90 {np.percentile(radial, 90):.2f}; outside the footprint {outside.sum()} "
            f"({mass[outside].sum():.1f} kg); faster than the rest speed {moving.sum()}")


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    run_dir = Path(argv[0])
    times = [float(a) for a in argv[1:]] or [None]
    print(f"{run_dir}: bed top and footprint from bed.npz and params.json")
    for t in times:
        print(describe(run_dir, t))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
