"""A body at rest whose fragments' cells are clipped must not lift its mass: the energy no kinetic
energy can pay for. Real YADE; ``replace_body`` as the breakage callback calls it.

A clump's cell reaches beyond its spheres, so grains can sit in its corners; when it breaks, its
progeny's cells are clipped against them and each piece keeps its whole cell's mass at the clipped
shape's centroid, higher up. A moving parent pays that from its kinetic energy (replace.py, item 6);
one at rest cannot (a quick-study refinement of pieces resting in their crater lifted 0.14 to
27.6 J against 0.003 to 0.3 J of kinetic energy and failed its run). Then (item 7) a clump piece
takes its whole cell's centroid and inertia with its spheres in the clipped cell, and a polyhedron
gives the part clipped away to the fines at that part's centroid. Without item 7 this test fails:
the pieces at rest gain potential energy (mechanical change > 0)."""

import pytest

from yade_snippet import REPLACE_SNIPPET_HEAD, run_yade_snippet

pytestmark = pytest.mark.yade

AT_REST = REPLACE_SNIPPET_HEAD + r'''
from yade import O, Vector3, utils
from yade.wrapper import FrictMat
out = []
for speed, representation in ((0.0, "clump"), (5.0, "clump"), (0.0, "polyhedron")):
    O.reset()
    O.engines = sphere_contact_engines()
    O.dt = 1e-7
    reg = RockRegistry()
    pid, cube = cube_rock(O, reg)           # 0.4 m, about the origin
    cid = replace_body(O, reg, params, pid, [cube], None, representation="clump").fragment_ids[0]
    O.run(1, True)
    st = O.bodies[cid].state
    st.vel = Vector3(0, 0, -speed)
    mat = FrictMat(density=2650.0, young=1e8)
    O.materials.append(mat)
    for sx in (-1, 1):                      # four grains in the cube's lower corners, where its spheres are not
        for sy in (-1, 1):
            O.bodies.append(utils.sphere(Vector3(0.17 * sx, 0.17 * sy, -0.2), 0.09, material=mat, fixed=True))
    mix = ReplacingMixin(); mix.O, mix.registry = O, reg
    cell = mix._parent_vertices(cid)
    M = float(st.mass)
    cells = fragment_polyhedron(cell, np.full(8, 0.008), np.zeros(3), np.random.default_rng(1)).cells
    res = replace_body(O, reg, params, cid, list(cells), None, representation=representation)
    out.append({{"speed": speed, "representation": representation, "change_j": res.mechanical_change_j, "parent_kinetic_j": res.parent_kinetic_j,
                 "scale_j": M * 9.81 * 0.4, "n_clipped": res.n_clipped, "density": res.max_density_factor,
                 "second_pass": bool(getattr(res, "potential_kept", False)),
                 "mass_rel": (sum(res.fragment_masses_kg) + res.fines_mass_kg - M) / M,
                 "crushed_kg": res.crushed_mass_kg}})
json.dump(out, open("at_rest.json", "w"))
'''


def test_a_clipped_body_at_rest_lifts_no_mass(tmp_path):
    """A 0.4 m cube as one clump, at rest (then at 5 m/s), four grains in its lower corners, broken
    into 8 Laguerre cells: at rest the placement adds no mechanical energy and keeps the mass
    exactly (clump pieces: all of it in the pieces; polyhedra: the part clipped away in the
    fines); moving, the kinetic energy pays the lift as before (whole cells' mass, denser pieces)."""
    rest, moving, polyhedra = run_yade_snippet(tmp_path, "at_rest.py", AT_REST, "at_rest.json")
    for r in (rest, moving, polyhedra):
        assert r["n_clipped"] >= 4 and abs(r["mass_rel"]) <= 1e-12, r
        assert r["change_j"] <= 1e-9 * r["scale_j"], r
    assert rest["second_pass"] and rest["crushed_kg"] == 0.0 and rest["density"] > 1.01, rest
    assert polyhedra["second_pass"] and polyhedra["crushed_kg"] > 0.0, polyhedra
    assert not moving["second_pass"] and moving["density"] > 1.01, moving
