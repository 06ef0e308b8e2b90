"""Where a run's pieces are at given times: depth below the bed's top and distance from the drop axis.

    .venv/bin/python bench/piece_depth.py RUN_DIR [T_S ...]     # default: the last VTK frame

For each time, the rock VTK frame nearest to it (vtk/rocks.pvd): the number of pieces and their
mass; how many lie deeper than 1 D below the bed's top (the default bed's base of coarser grains
begins there, docs/convergence.md) and their share of the pieces' mass; the median, 90th
percentile and deepest piece's depth (D); the median and 90th percentile of the horizontal
distance from the drop axis (D); how many are outside the bed's footprint (handed on to the
run-out); how many are faster than the rest speed. A piece's position is the mean of its cell's
points. Used to compare the default bed with a bed of the ground's grains all the way down
(docs/convergence.md, "Where the pieces go").
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pyvista as pv


def frames(run_dir: Path) -> list[tuple[float, str]]:
    """(time s, file name) of every rock frame of ``run_dir``'s vtk/rocks.pvd."""
    text = (run_dir / "vtk" / "rocks.pvd").read_text()
    return [(float(t), f) for t, f in re.findall(r'timestep="([^"]*)"[^>]*file="(scene-polyhedra[^"]*)"', text)]


def piece_table(mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (n, 3), masses, speeds) of the pieces of one rock frame."""
    ids = mesh["id"]
    uniq = np.unique(ids)
    pos = np.array([mesh.extract_cells(np.where(ids == i)[0]).points.mean(axis=0) for i in uniq])
    first = np.array([np.where(ids == i)[0][0] for i in uniq])
    return pos, mesh["mass_kg"][first], mesh["speed_m_per_s"][first]


def describe(run_dir: Path, t_s: float | None) -> str:
    params = json.loads((run_dir / "params.json").read_text())
    d_m = float(params["block_size_m"])
    half_m = 0.5 * float(params["bed"]["extent_m"])
    xyzr = np.load(run_dir / "bed.npz")["xyzr"]
    top_m = float((xyzr[:, 2] + xyzr[:, 3]).max())
    fr = frames(run_dir)
    t, name = fr[-1] if t_s is None else min(fr, key=lambda x: abs(x[0] - t_s))
    pos, mass, speed = piece_table(pv.read(run_dir / "vtk" / name))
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
