"""The pore throats of a run's bed, layer by layer: which pieces can pass into the base.

    .venv/bin/python bench/base_throats.py RUN_DIR [RUN_DIR ...]

A piece that reaches the base (the crater's floor lies about 1 D down, docs/convergence.md) sinks
into it if the base's pores connect through throats wider than the piece. The throats are the
faces of the Delaunay tetrahedra of the grains' centres (scipy.spatial.Delaunay, Qhull): a face's
throat is the largest sphere passing between its three grains, diameter 2 (R - r_mean) with R the
circumradius of the three centres (exact for equal grains; the grains here vary by +-10 %). For
each layer (the ground's grains, the base's, told apart by radius) the script prints the throat
diameters' median and 90th percentile / D, the share of faces a sphere of the smallest simulated
fragment (``min_fragment_size_m``) passes, and whether such a sphere percolates, i.e. whether the
tetrahedra joined by passable faces connect the layer's top to its floor (a path down through
it). Grains within one throat of the side walls are left out (the walls close those faces).
Read by docs/convergence.md, "Where the pieces go".
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import Delaunay


def face_throat_d_m(c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Throat diameter of triangles of grain centres ``c`` (n, 3, 3) with radii ``r`` (n, 3).

    >>> s = np.sqrt(3.0)   # three touching unit spheres: the classic throat 2 (2/sqrt(3) - 1) = 0.309
    >>> round(float(face_throat_d_m(np.array([[[0, 0, 0], [2, 0, 0], [1, s, 0]]], float), np.ones((1, 3)))[0]), 3)
    0.309
    """
    a = np.linalg.norm(c[:, 1] - c[:, 2], axis=1)
    b = np.linalg.norm(c[:, 0] - c[:, 2], axis=1)
    e = np.linalg.norm(c[:, 0] - c[:, 1], axis=1)
    area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
    circum = a * b * e / np.maximum(4.0 * area, 1e-300)
    return np.maximum(2.0 * (circum - r.mean(axis=1)), 0.0)


def layer_throats(xyzr: np.ndarray, half_extent_m: float, piece_d_m: float) -> dict:
    """Throat statistics of one layer of grains (rows x, y, z, r) for a piece of diameter ``piece_d_m``."""
    xyz, r = xyzr[:, :3], xyzr[:, 3]
    tri = Delaunay(xyz)
    simp = tri.simplices
    faces, owner = [], []
    for k in range(4):   # face k of each tetrahedron: its vertices but the k-th
        faces.append(np.delete(simp, k, axis=1))
        owner.append(np.arange(len(simp)))
    faces, owner = np.concatenate(faces), np.concatenate(owner)
    d = face_throat_d_m(xyz[faces], r[faces])
    inner = (np.abs(xyz[faces][:, :, :2]).max(axis=(1, 2)) < half_extent_m - 2.0 * r.max())
    passable = d > piece_d_m
    # tetrahedra joined through passable faces: faces shared by two tetrahedra (tri.neighbors)
    nb = tri.neighbors   # nb[i, k]: the tetrahedron across face k of i (-1: hull)
    i_idx = np.repeat(np.arange(len(simp)), 4)
    j_idx = nb.ravel()
    open_face = (d.reshape(4, -1).T.ravel() > piece_d_m)   # faces are ordered k-major above
    tet_inner = np.abs(xyz[simp][:, :, :2]).max(axis=(1, 2)) < half_extent_m - 2.0 * r.max()
    keep = (j_idx >= 0) & open_face & tet_inner[i_idx] & tet_inner[np.maximum(j_idx, 0)]
    g = coo_matrix((np.ones(keep.sum()), (i_idx[keep], j_idx[keep])), shape=(len(simp), len(simp)))
    _, lab = connected_components(g, directed=False)
    zc = xyz[simp].mean(axis=1)[:, 2]
    z_lo, z_hi = xyz[:, 2].min(), xyz[:, 2].max()
    top = set(lab[tet_inner & (zc > z_hi - 2.0 * r.mean())])
    bottom = set(lab[tet_inner & (zc < z_lo + 2.0 * r.mean())])
    return {"n_grains": len(r), "grain_d_m": 2.0 * float(np.median(r)),
            "throat_median_m": float(np.median(d[inner])), "throat_p90_m": float(np.percentile(d[inner], 90)),
            "share_passable": float(passable[inner].mean()), "percolates": bool(top & bottom)}


def describe(run_dir: Path) -> str:
    params = json.loads((run_dir / "params.json").read_text())
    D = float(params["block_size_m"])
    bed = params["bed"]
    xyzr = np.load(run_dir / "bed.npz")["xyzr"]
    piece_d_m = float(params["fidelity"]["min_fragment_size_m"])
    half = 0.5 * float(bed["extent_m"])
    lines = [f"{run_dir}: D {D:g} m, piece {piece_d_m / D:.3g} D"]
    layers = {"ground": xyzr}
    if bed.get("base_d_m"):
        cut = 0.25 * (bed["d_m"] + bed["base_d_m"])   # radius between the two layers' radii
        layers = {"ground": xyzr[xyzr[:, 3] < cut], "base": xyzr[xyzr[:, 3] >= cut]}
    for name, xs in layers.items():
        t = layer_throats(xs, half, piece_d_m)
        lines.append(f"  {name}: {t['n_grains']} grains of {t['grain_d_m'] / D:.3f} D; throats / D median "
                     f"{t['throat_median_m'] / D:.3f}, p90 {t['throat_p90_m'] / D:.3f}; passable by the piece "
                     f"{100 * t['share_passable']:.1f} % of faces; a path down through the layer: "
                     f"{'yes' if t['percolates'] else 'no'}")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for arg in sys.argv[1:]:
        print(describe(Path(arg)))
