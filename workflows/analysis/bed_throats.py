"""The pore throats of a settled bed, layer by layer: can a piece pass down through the base?

A piece that reaches the base (a crater's floor lies about 1 D down, docs/convergence.md) sinks into
it if the base's pores connect through throats wider than the piece. The throats are the faces of
the Delaunay tetrahedra of the grains' centres (scipy.spatial.Delaunay, Qhull): a face's throat is
the largest sphere passing between its three grains, diameter 2 (R - r_mean) with R the
circumradius of the three centres (exact for equal grains; the grains here vary by +-10 %). A piece
of diameter d percolates through a layer if the tetrahedra joined through faces wider than d
connect the layer's top to its floor. Grains within two radii of the side walls are left out (the
walls close those faces). Measured on the shipped beds in docs/convergence.md ("Where the pieces
go"); the filter rule of workflows/scene/fidelity.py keeps the base's grain where no such path exists.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import Delaunay

__all__ = ["face_throat_d_m", "layer_throats", "bed_layers"]


def face_throat_d_m(c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Throat diameters of triangles of grain centres ``c`` (n, 3, 3) with radii ``r`` (n, 3).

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
    """Throats of one layer of grains (rows x, y, z, r; the bed centred on x = y = 0) for a piece of
    diameter ``piece_d_m``: grains, median grain diameter, median and 90th percentile throat (m), the
    share of inner faces wider than the piece, and whether the piece percolates down through the layer."""
    xyz, r = xyzr[:, :3], xyzr[:, 3]
    tri = Delaunay(xyz)
    simp, n = tri.simplices, len(tri.simplices)
    # face k of tetrahedron i: its vertices but the k-th (tri.neighbors[i, k] lies across it; -1: hull)
    faces = np.stack([np.delete(simp, k, axis=1) for k in range(4)], axis=1).reshape(-1, 3)
    d = face_throat_d_m(xyz[faces], r[faces])
    margin = half_extent_m - 2.0 * r.max()
    inner_face = np.abs(xyz[faces][:, :, :2]).max(axis=(1, 2)) < margin
    inner_tet = np.abs(xyz[simp][:, :, :2]).max(axis=(1, 2)) < margin
    i_idx, j_idx = np.repeat(np.arange(n), 4), tri.neighbors.ravel()
    keep = (j_idx >= 0) & (d > piece_d_m) & inner_tet[i_idx] & inner_tet[np.maximum(j_idx, 0)]
    graph = coo_matrix((np.ones(int(keep.sum())), (i_idx[keep], j_idx[keep])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    zc = xyz[simp][:, :, 2].mean(axis=1)
    band = 2.0 * r.mean()
    top = set(label[inner_tet & (zc > xyz[:, 2].max() - band)])
    bottom = set(label[inner_tet & (zc < xyz[:, 2].min() + band)])
    return {"n_grains": len(r), "grain_d_m": 2.0 * float(np.median(r)),
            "throat_median_m": float(np.median(d[inner_face])), "throat_p90_m": float(np.percentile(d[inner_face], 90)),
            "share_passable": float((d[inner_face] > piece_d_m).mean()), "percolates": bool(top & bottom)}


def bed_layers(xyzr: np.ndarray, bed: dict) -> dict:
    """{"ground": rows, "base": rows} of a bed's grains told apart by radius (a one-layer bed: ground only);
    ``bed`` holds ``d_m`` and, on a coarser base, ``base_d_m`` (params.json's or the reference bed's)."""
    if not bed.get("base_d_m") or bed["base_d_m"] <= bed["d_m"]:
        return {"ground": xyzr}
    cut = 0.25 * (bed["d_m"] + bed["base_d_m"])   # a radius between the two layers'
    return {"ground": xyzr[xyzr[:, 3] < cut], "base": xyzr[xyzr[:, 3] >= cut]}
