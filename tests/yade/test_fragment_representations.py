"""Fragment representations in real YADE: clumps of spheres carry exactly their cell's mass,
centroid and inertia; "polyhedron_above" mixes polyhedra and clumps; a fragment keeps the
parent's spin (YADE integrates aspherical bodies from their angular momentum)."""

import pytest

from test_breakage_callback import check_ledger, run_trials
from yade_snippet import run_yade_snippet

pytestmark = pytest.mark.yade

BLOCK = {"scene": "block_drop", "trials": 1, "seed": 3, "lithology": "limestone", "max_steps": 4000,
         "stop_on_first_event": False,
         "scene_kwargs": {"block_size_m": 0.5, "speed_m_per_s": 30.0, "bed_sphere_ratio": 0.2}}


@pytest.fixture(scope="module")
def clump_and_mixed(tmp_path_factory):
    """Both cases in one YADE process: all clumps, 20 steps on (re-breaking included); mixed,
    the bodies just after the first breakage (later ones may break again)."""
    spec = dict(BLOCK, cases=[
        {"breakage": {"min_fragment_size_m": 0.07, "representation": "clump"}, "after_break_steps": 20, "chunk": 20},
        {"breakage": {"min_fragment_size_m": 0.07, "representation": "polyhedron_above", "sphere_below_m": 0.08,
                      "small_representation": "clump"}, "after_break_steps": 0, "chunk": 2}])
    cases = run_trials(tmp_path_factory.mktemp("reps"), spec)["cases"]
    return {"clump": cases[0]["trials"][0], "mixed": cases[1]["trials"][0]}


def test_clump_fragments_have_their_cells_exact_mass_and_inertia(clump_and_mixed):
    t = clump_and_mixed["clump"]
    check_ledger(t)
    clumps = [r for r in t["registry"] if r["representation"] == "clump"]
    assert len(clumps) >= 5, t["ledger"][0]["n_fragments"]
    for r in clumps:
        assert r["mass_kg"] == pytest.approx(r["registry_mass_kg"], rel=1e-12)
        assert r["inertia_kg_m2"] == pytest.approx(r["cell_inertia_kg_m2"], rel=1e-9)
        assert r["cell_centroid_offset_m"] < 1e-9 * r["cell_volume_m3"] ** (1 / 3)   # clump origin = cell centroid
        assert 1 <= r["n_contact_spheres"] <= 5
    assert t["finite"] and t["summary"]["mass_rel_error"] == pytest.approx(0.0, abs=1e-12)


def test_polyhedron_above_keeps_the_large_cells_as_polyhedra(clump_and_mixed):
    t = clump_and_mixed["mixed"]
    check_ledger(t)
    reps = {r["representation"] for r in t["registry"] if r["generation"] >= 1}
    assert reps == {"polyhedron", "clump"}, reps
    for r in t["registry"]:
        d = (6 * r["registry_mass_kg"] / 2710 / 3.141592653589793) ** (1 / 3)
        if r["representation"] == "polyhedron" and r["generation"] >= 1:
            assert d >= 0.08 * 0.999


SPIN = r'''
import json, sys
sys.path.insert(0, {repo!r})
import numpy as np
from yade import O, Vector3, Quaternion, polyhedra_utils, utils
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Polyhedra_Aabb, InteractionLoop,
                          NewtonIntegrator, PolyhedraMat)
from yade_scripts.breakage.replace import set_angular_velocity
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Polyhedra_Aabb()]), InteractionLoop([], [], []),
             NewtonIntegrator(gravity=(0, 0, 0))]
m = PolyhedraMat(density=2700); O.materials.append(m)
rng = np.random.default_rng(1)
p = O.bodies.append(polyhedra_utils.polyhedra(m, v=[Vector3(*x) for x in rng.normal(size=(12, 3)) * [0.3, 0.2, 0.1]]))
cid, _ = O.bodies.appendClumped([utils.sphere((5, 0, 0), 0.1), utils.sphere((5.25, 0, 0.05), 0.06)])
w0 = Vector3(0.7, -0.4, 1.1)
out = {{}}
for i in (p, cid):
    set_angular_velocity(O.bodies[i].state, w0)
O.dt = 1e-6
O.run(1, True)
for i, name in ((p, "polyhedron"), (cid, "clump")):
    out[name] = [O.bodies[i].state.angVel[k] for k in range(3)]
out["w0"] = [w0[k] for k in range(3)]
json.dump(out, open("spin.json", "w"))
'''


def test_fragments_keep_the_spin_they_are_given(tmp_path):
    out = run_yade_snippet(tmp_path, "spin.py", SPIN, "spin.json")
    for name in ("polyhedron", "clump"):   # one step of torque-free motion: the spin is kept (was lost: 0)
        assert out[name] == pytest.approx(out["w0"], rel=1e-4, abs=1e-5), name
