"""Cut a convex parent into power cells whose volumes follow given fragment volumes.

Paper section "fast breakage" / Eq. 11: the generator points are seeded
stochastically and their weights chosen so that the Laguerre-Voronoi cells
match the sampled progeny sizes, with the smallest fragments near the
contact point and the largest far from it.

Method (see docs/fragment-geometry.md):
 1. rescale the target volumes so they add up to the parent volume exactly
    (the factor is reported as ``target_scale``);
 2. place the seeds, ordered by target (ascending) and by distance to the
    contact point: among uniform points in the parent (rejection sampling in
    its bounding box, with the caller's numpy Generator) ranked by distance,
    seed k is the point at rank (targets before it + half its own) / total,
    so the seed density follows the target sizes (``_place_seeds``);
 3. find the weights by a damped Newton method on the volumes (the
    semi-discrete optimal-transport solver of Kitagawa, Merigot & Thibert
    2019): dV_i/dw_j = -A_ij / (2 |x_i - x_j|) for neighbours sharing a face
    of area A_ij, dV_i/dw_i = -sum_j dV_i/dw_j. Steps are halved until no cell
    gets smaller than half the smallest target or current volume and the
    volume misfit shrinks, so every cell stays non-empty (starting from the
    plain Voronoi diagram, where every seed owns a neighbourhood of itself).
 4. Empty cells (only possible with near-coincident seeds) are merged: their
    target goes to the cell of the nearest seed, and the pair is reported in
    ``merged``. The non-empty cells always tile the parent exactly.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from .laguerre import _Parent, _power_cells, _unique_rows
from .validation import check_finite, check_int_at_least, check_positive, check_rng

_N_DIAGRAMS = [0]  # diagrams computed (diagnostic for the benchmark)

__all__ = ["Fragmentation", "fragment_polyhedron", "sample_points_in_parent"]


@dataclass
class Fragmentation:
    """Result of ``fragment_polyhedron``; cell k has vertices ``cells[k]``, etc. (SI units)."""

    cells: list  # (k, 3) vertex arrays, m, all non-empty and convex
    volumes_m3: np.ndarray  # volume of each cell
    target_volumes_m3: np.ndarray  # the (rescaled, merged) target of each cell
    seeds: np.ndarray  # (n, 3) generator points, m
    weights: np.ndarray  # (n,) power weights, m^2
    iterations: int  # Newton iterations done
    max_rel_error: float  # max |volume - target| / target
    median_rel_error: float  # median of the same
    target_index: np.ndarray  # for each cell, the index of its target in the input target_volumes_m3
    target_scale: float  # parent volume / sum of input targets (targets were multiplied by it)
    parent_volume_m3: float
    merged: list = field(default_factory=list)  # (input index of an empty cell's target, input index it went to)
    converged: bool = True  # max_rel_error <= tol reached

    def to_dict(self) -> dict:
        """Plain lists and numbers (JSON-ready); cells as lists of [x, y, z] vertices."""
        return dict(
            cells=[np.asarray(c).tolist() for c in self.cells],
            volumes_m3=np.asarray(self.volumes_m3).tolist(),
            target_volumes_m3=np.asarray(self.target_volumes_m3).tolist(),
            seeds=np.asarray(self.seeds).tolist(),
            weights=np.asarray(self.weights).tolist(),
            iterations=int(self.iterations),
            max_rel_error=float(self.max_rel_error),
            median_rel_error=float(self.median_rel_error),
            target_index=[int(i) for i in self.target_index],
            target_scale=float(self.target_scale),
            parent_volume_m3=float(self.parent_volume_m3),
            merged=[[int(a), int(b)] for a, b in self.merged],
            converged=bool(self.converged),
        )


def sample_points_in_parent(parent_vertices, n, rng, name="parent_vertices"):
    """``n`` points drawn uniformly inside the convex parent (rejection sampling in its bounding box)."""
    parent = _Parent.from_vertices(parent_vertices, name)
    n = check_int_at_least("n", n, 1)
    rng = check_rng("rng", rng)
    return parent.to_world(_sample_local(parent, n, rng))


def _sample_local(parent: _Parent, n: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = parent.vertices.min(axis=0), parent.vertices.max(axis=0)
    hs = parent.halfspaces
    frac = parent.volume / float(np.prod(hi - lo))
    out = []
    got = 0
    while got < n:
        m = int(1.2 * (n - got) / frac) + 16
        p = lo + (hi - lo) * rng.random((m, 3))
        p = p[(p @ hs[:, :3].T + hs[:, 3]).max(axis=1) < 0.0]
        out.append(p)
        got += len(p)
    return np.vstack(out)[:n]


def _place_seeds(parent, targ, contact, rng, pool_per_seed=10):
    """Seeds for the ascending targets ``targ``, nearest the contact point first, density matched to the targets.

    A pool of uniform points in the parent, ranked by distance to the contact
    point, estimates the parent volume nearer the contact than any distance;
    seed k is the pool point at rank (sum of the targets before it + half its
    own) / (sum of targets), so the Voronoi cells start close to the targets
    and small ones crowd near the contact point. Distinct ranks, so distinct seeds.
    """
    n = targ.size
    m = max(pool_per_seed * n, 500)
    pool = _sample_local(parent, m, rng)
    order = np.argsort(np.linalg.norm(pool - contact, axis=1), kind="stable")
    frac = (np.cumsum(targ) - 0.5 * targ) / targ.sum()
    rank = np.floor(frac * (m - n)).astype(int) + np.arange(n)
    return pool[order[rank]]


def _jacobian(diagram, x, n):
    """dV/dw as a sparse graph Laplacian: off-diagonal -A_ij / (2 |x_i - x_j|), symmetrised."""
    rows, cols, vals = [], [], []
    for i in range(n):
        js = diagram.neighbours[i]
        if js.size:
            rows.append(np.full(js.size, i))
            cols.append(js)
            vals.append(diagram.areas[i] / (2.0 * np.sqrt(((x[js] - x[i]) ** 2).sum(axis=1))))
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    m = sparse.coo_matrix((np.concatenate([v, v]) * 0.5, (np.concatenate([r, c]), np.concatenate([c, r]))), shape=(n, n))
    m = m.tocsr()
    return sparse.diags(np.asarray(m.sum(axis=1)).ravel()) - m


def _hints(diagram):
    """Interior-point candidates for the next diagram: each cell's centroid, then its vertices pulled in."""
    out = []
    for c, v in zip(diagram.centroids, diagram.vertices):
        out.append(None if v is None else np.vstack([c, 0.5 * (c + v), 0.9 * c + 0.1 * v]))
    return out


def _newton_step(jac, resid):
    """Solve jac dw = resid; jac is a Laplacian (constants in its kernel), so fix dw = 0 at the largest cell.

    Sparse LU (SuperLU): single-threaded, no BLAS thread start-up on a busy machine.
    """
    n = jac.shape[0]
    g = int(np.argmax(jac.diagonal()))
    keep = np.flatnonzero(np.arange(n) != g)
    jac = jac.tocsc()
    red = jac[keep][:, keep]
    dw = np.zeros(n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = spsolve(red.tocsc(), resid[keep])
    if not np.all(np.isfinite(sol)):
        sol = np.linalg.lstsq(red.toarray(), resid[keep], rcond=None)[0]
    dw[keep] = sol
    return dw - dw.mean()


# longer than 80 lines: argument checks and the one-fragment case (35 lines), then one damped Newton iteration on
# the weights whose line search and acceptance test share its state; split, each piece would pass all of it
def fragment_polyhedron(parent_vertices, target_volumes_m3, contact_point, rng, tol=1e-3, max_iter=50):
    """Power-cell fragments of a convex parent with volumes following ``target_volumes_m3`` (paper Eq. 11).

    Parameters
    ----------
    parent_vertices : (m, 3) array, m — a convex polyhedron (``check_convex_polyhedron``).
    target_volumes_m3 : (n,) positive array — wanted fragment volumes; rescaled to sum to the parent volume.
    contact_point : (3,) array, m — the smallest fragments are placed nearest this point.
    rng : numpy.random.Generator — the only source of randomness (seed positions).
    tol : stop when every cell is within this relative volume error of its target.
    max_iter : at most this many Newton iterations.

    Returns a ``Fragmentation``. The non-empty cells tile the parent (volumes add
    up to it within ~1e-14 relative).
    """
    parent = _Parent.from_vertices(parent_vertices)
    t_in = np.atleast_1d(np.asarray(check_finite("target_volumes_m3", target_volumes_m3), dtype=float))
    if t_in.ndim != 1 or t_in.size < 1:
        raise ValueError(f"target_volumes_m3 must hold at least one fragment volume, got {target_volumes_m3!r}")
    check_positive("target_volumes_m3", t_in)
    cp = np.asarray(check_finite("contact_point", contact_point), dtype=float)
    if cp.shape != (3,):
        raise ValueError(f"contact_point must be a point of shape (3,), got {contact_point!r}")
    rng = check_rng("rng", rng)
    tol = float(check_positive("tol", tol))
    max_iter = check_int_at_least("max_iter", max_iter, 0)

    s3 = parent.scale**3
    v_parent = parent.volume * s3
    scale_t = v_parent / float(t_in.sum())
    n = t_in.size
    if n == 1:
        return Fragmentation(
            cells=[parent.to_world(parent.vertices)],
            volumes_m3=np.array([v_parent]),
            target_volumes_m3=np.array([v_parent]),
            seeds=parent.center[None, :].copy(),
            weights=np.zeros(1),
            iterations=0,
            max_rel_error=0.0,
            median_rel_error=0.0,
            target_index=np.zeros(1, dtype=int),
            target_scale=scale_t,
            parent_volume_m3=v_parent,
        )

    tidx = np.argsort(t_in, kind="stable")
    targ = t_in[tidx] * (parent.volume / float(t_in.sum()))
    x = _place_seeds(parent, targ, parent.to_local(cp), rng)
    w = np.zeros(n)
    merged = []

    diagram = _power_cells(parent, x, w, want_areas=True)
    _N_DIAGRAMS[0] += 1
    empty = ~(diagram.volumes > 0.0)
    if empty.any():
        x, w, targ, tidx, merged = _merge_empty(x, w, targ, tidx, empty)
        diagram = _power_cells(parent, x, w, want_areas=True)

    it = 0
    tau_prev = 1.0
    converged = False
    for it in range(max_iter + 1):
        vol = diagram.volumes
        resid = targ - vol
        if np.max(np.abs(resid) / targ) <= tol:
            converged = True
            break
        if it == max_iter:
            break
        dw = _newton_step(_jacobian(diagram, x, x.shape[0]), resid)
        floor = 0.5 * min(vol.min(), targ.min())
        norm0 = np.abs(resid).sum()
        tau = min(1.0, 2.0 * tau_prev)
        accepted = False
        hints = _hints(diagram)
        for _ in range(30):
            trial = _power_cells(
                parent,
                x,
                w + tau * dw,
                want_areas=True,
                hints=hints,
                neighbour_hints=diagram.neighbours,
                min_volume=floor,
            )
            _N_DIAGRAMS[0] += 1
            if trial is not None and np.abs(targ - trial.volumes).sum() <= (1.0 - 0.5 * tau) * norm0:
                accepted = True
                break
            tau *= 0.5
        if not accepted:
            break
        w = w + tau * dw
        tau_prev = tau
        diagram = trial

    vol = diagram.volumes
    rel = np.abs(vol - targ) / targ
    return Fragmentation(
        cells=[parent.to_world(_unique_rows(v)) for v in diagram.vertices],
        volumes_m3=vol * s3,
        target_volumes_m3=targ * s3,
        seeds=parent.to_world(x),
        weights=w * parent.scale**2,
        iterations=it,
        max_rel_error=float(rel.max()),
        median_rel_error=float(np.median(rel)),
        target_index=tidx.copy(),
        target_scale=scale_t,
        parent_volume_m3=v_parent,
        merged=merged,
        converged=converged,
    )


def _merge_empty(x, w, targ, tidx, empty):
    """Give each empty cell's target to the cell of the nearest non-empty seed; drop the empty generators."""
    keep = np.flatnonzero(~empty)
    targ = targ.copy()
    merged = []
    for i in np.flatnonzero(empty):
        j = keep[np.argmin(np.linalg.norm(x[keep] - x[i], axis=1))]
        targ[j] += targ[i]
        merged.append((int(tidx[i]), int(tidx[j])))
    return x[keep], w[keep], targ[keep], tidx[keep], merged
