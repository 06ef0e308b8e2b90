"""A LIGGGHTS replacement never adds mechanical energy (liggghts_scripts/replace.py, item 6 of
yade_scripts/breakage/replace.py): a spinning cube cut in two, one half clipped by a sphere, so
its whole mass sits at a centroid pushed outwards, holds more kinetic energy than the parent's
share, and the fix takes exactly the excess from the fragments' motion."""
from __future__ import annotations

import math

import numpy as np

from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from liggghts_scripts.replace import Obstacle, batch_obstacles, fragments_of, instant_energy_j, never_add_energy
from yade_scripts.breakage import clip


def _box(lo, hi):
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], dtype=float)


def test_a_clipped_parent_on_the_ground_gives_no_more_energy_than_it_had():
    rho, g = 2700.0, 9.81
    cells = [_box((0, 0, 0), (0.5, 1, 1)), _box((0.5, 0, 0), (1, 1, 1))]     # a 1 m cube cut in two
    mass = rho * 1.0
    c, v, w = np.full(3, 0.5), np.array([3.0, 0.0, 0.0]), np.zeros(3)
    parent_j = 0.5 * mass * v @ v + mass * g * c[2]
    # a bed sphere pushing into the second half from below: clipped, its whole mass at a centroid
    # lifted off the obstacle (potential energy the parent never had)
    ob = Obstacle("sphere", centre=np.array([0.9, 0.5, -0.3]), radius=0.5)
    rep = fragments_of(cells, [0.5, 0.5], None, mass, rho, c, v, w, [ob], min_size_m=0.0, crush_fraction=0.3,
                       parent_id=1, generation=0)
    assert rep.n_clipped == 1 and len(rep.bodies) == 2 and rep.max_density_factor > 1.0
    before_fix = math.fsum(sum(instant_energy_j(b, g)) for b in rep.bodies)
    take, factor = never_add_energy(rep, parent_j, 0.0, g)
    after_fix = math.fsum(sum(instant_energy_j(b, g)) for b in rep.bodies)
    # without the fix the pieces would hold more than the parent had (about 1.2 kJ here)
    assert before_fix > parent_j + 1000.0
    assert math.isclose(take, before_fix - parent_j, rel_tol=1e-12) and 0.0 < factor < 1.0
    assert after_fix <= parent_j * (1.0 + 1e-12)
    assert all(b.velocity[0] == 3.0 * factor for b in rep.bodies)       # one factor for all
    # an unclipped split keeps the parent's energy to rounding and is left alone
    rep2 = fragments_of(cells, [0.5, 0.5], None, mass, rho, c, v, w, [], 0.0, 0.3, 1, 0)
    assert math.isclose(math.fsum(sum(instant_energy_j(b, g)) for b in rep2.bodies), parent_j, rel_tol=1e-9)
    assert never_add_energy(rep2, parent_j * (1.0 + 1e-9), 0.0, g) == (0.0, 1.0)



def _overlap_m3(p, q):
    """Volume (m^3) of the intersection of two convex polytopes (vertex arrays), 0 if they do not meet."""
    hs = np.vstack([clip.halfspaces(p), clip.halfspaces(q)])
    # the deepest interior point (Chebyshev centre of the intersection), for Qhull's halfspace intersection
    res = linprog(c=[0, 0, 0, -1], A_ub=np.hstack([hs[:, :3], np.linalg.norm(hs[:, :3], axis=1)[:, None]]),
                  b_ub=-hs[:, 3], bounds=[(None, None)] * 3 + [(None, 1.0)], method="highs")
    if res.status != 0 or -res.fun <= 1e-9:
        return 0.0
    return float(ConvexHull(HalfspaceIntersection(hs, res.x[:3]).intersections).volume)


def test_a_later_parent_of_a_batch_is_clipped_against_the_fragments_made_before_it():
    """Two cells 0.2 m into each other (as the cells of two clumped pieces resting on each other can
    be): the second parent's fragment is clipped against the first one's, made earlier in the same
    batch and not in LIGGGHTS yet; without ``batch_obstacles`` they overlap by 0.14 m^3."""
    rho, still = 2700.0, np.zeros(3)
    a_cell, b_cell = _box((0, 0, 0), (1, 1, 1)), _box((0.8, 0.2, 0.1), (1.8, 1.2, 1.1))
    first = fragments_of([a_cell], [1.0], None, rho, rho, a_cell.mean(axis=0), still, still, [], 0.0, 0.3, 1, 0).bodies

    def second(obstacles):
        return fragments_of([b_cell], [1.0], None, rho, rho, b_cell.mean(axis=0), still, still, obstacles,
                            0.0, 0.3, 2, 0).bodies[0].vertices_m

    assert _overlap_m3(first[0].vertices_m, second([])) > 0.1
    assert _overlap_m3(first[0].vertices_m, second(batch_obstacles(b_cell, first))) == 0.0


def test_a_clipped_parent_at_rest_keeps_its_potential_energy():
    """The same split at rest (item 7 of yade_scripts/breakage/replace.py): no kinetic energy can pay
    the lift of the clipped half's mass, so the placement keeping the potential energy gives the part
    clipped away to the fines at its own centroid; mass stays exact, and fragments + fines hold the
    parent's potential energy. The first placement lifts (about 1 kJ here): that is what it replaces."""
    rho, g = 2700.0, 9.81
    cells = [_box((0, 0, 0), (0.5, 1, 1)), _box((0.5, 0, 0), (1, 1, 1))]
    mass, c, still = rho * 1.0, np.full(3, 0.5), np.zeros(3)
    ob = Obstacle("sphere", centre=np.array([0.9, 0.5, -0.3]), radius=0.5)
    parent_pe = mass * g * c[2]

    def placed(potential_kept):
        rep = fragments_of(cells, [0.5, 0.5], None, mass, rho, c, still, still, [ob], 0.0, 0.3, 1, 0,
                           potential_kept=potential_kept)
        pe = math.fsum(instant_energy_j(b, g)[1] for b in rep.bodies) + rep.fines_potential_j(g, c[2])
        return rep, pe

    lifted, pe_first = placed(False)
    assert pe_first > parent_pe + 500.0 and lifted.fines_mass_kg == 0.0
    kept, pe_kept = placed(True)
    assert kept.potential_kept and kept.n_clipped == 1 and 0.0 < kept.fines_own_mass_kg == kept.crushed_mass_kg
    assert math.isclose(math.fsum(kept.fragment_masses_kg) + kept.fines_mass_kg, mass, rel_tol=1e-12)
    assert abs(pe_kept - parent_pe) <= 1e-6 * parent_pe       # the gap's rounding only
    assert kept.max_density_factor <= 1.0 + 1e-5               # each piece at the rock's density (but the gap)
