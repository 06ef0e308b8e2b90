"""Fragments replaced at one step (a family refined at once) must not be placed into one another:
a clump's cell reaches beyond its spheres, so two clumps whose spheres only touch can have cells
that interpenetrate; the later one's new fragments must be clipped against the earlier one's, which
the collider has not bounded yet. Real YADE; ``replace_body`` as the breakage callback calls it.

Without that (``bodies_in_box`` skipping unbounded bodies) seed 3 here puts two new clumps 4.7 mm
into each other, and in a quick-study run 36 replacements of one refinement gained 3 J to 96 kJ."""

import pytest

from yade_snippet import REPLACE_SNIPPET_HEAD, run_yade_snippet

pytestmark = pytest.mark.yade

BATCH = REPLACE_SNIPPET_HEAD + r'''
from yade import O, Vector3, Quaternion
out = []
for seed in range(6):
    O.reset()
    O.engines = sphere_contact_engines()
    O.dt = 1e-7
    rng = np.random.default_rng(seed)
    reg = RockRegistry()
    pid, cube = cube_rock(O, reg)
    frag = fragment_polyhedron(cube, np.full(8, 0.008), np.zeros(3), rng)
    ids = replace_body(O, reg, params, pid, list(frag.cells), None, representation="clump").fragment_ids
    O.run(1, True)
    for i in ids:   # each piece turned about its centroid, all moved out so that only their spheres touch
        st = O.bodies[i].state
        ax = rng.normal(size=3); ax /= np.linalg.norm(ax)
        st.ori = Quaternion(Vector3(*ax), float(rng.uniform(0.2, 0.6))) * st.ori
    def members(idl):
        return [(i, np.array(O.bodies[c].state.pos), O.bodies[c].shape.radius) for i in idl for c in reg.contact_ids(i)]
    def pen(idl):
        mm = members(idl)
        return max([r1 + r2 - float(np.linalg.norm(c1 - c2)) for i, c1, r1 in mm for j, c2, r2 in mm if i < j], default=-1)
    O.run(1, True)
    c0 = {{i: np.array(O.bodies[i].state.pos) for i in ids}}
    for s in np.linspace(1.0, 1.6, 61):
        for i in ids:
            O.bodies[i].state.pos = Vector3(*(c0[i] * s))
        O.run(1, True)
        if pen(ids) <= 0.001:
            break
    before = pen(ids)
    mix = ReplacingMixin(); mix.O, mix.registry = O, reg
    cells = {{i: mix._parent_vertices(i) for i in ids}}
    new = []
    for i in ids:
        new += replace_body(O, reg, params, i, [cells[i]], None, representation="clump").fragment_ids
    out.append({{"seed": seed, "before_m": before, "after_m": pen(new), "n_new": len(new)}})
json.dump(out, open("batch.json", "w"))
'''


def test_fragments_of_one_batch_are_not_placed_into_one_another(tmp_path):
    """8 Laguerre pieces of a 0.4 m cube as clumps, each turned by 0.2-0.6 rad and moved apart until
    their spheres overlap by at most 1 mm, then all replaced by their whole cells in one batch."""
    out = run_yade_snippet(tmp_path, "batch.py", BATCH, "batch.json")
    assert len(out) == 6 and all(r["before_m"] <= 1e-3 and r["n_new"] >= 7 for r in out), out
    assert max(r["after_m"] for r in out) <= 1e-9, out


GUARD = r'''
import json, sys
sys.path.insert(0, {repo!r})
sys.path.insert(0, {repo!r} + "/tests/yade/fixtures")
import numpy as np
from yade import O
from breakage_testscene import base_params, build_block_drop
from yade_scripts import runtime
from yade_scripts.registry import RockRegistry
from yade_scripts.breakage.callback import BreakageCallback

params = base_params("limestone")
params["guards"] = {{"speed_factor": 10.0}}
reg = RockRegistry()
build_block_drop(O, reg, params, block_size_m=0.5, speed_m_per_s=10.0, seed=3, with_runner=False,
                 damping=0.0, bed_sphere_ratio=0.2, bed_n=5, bed_layers=1)
cb = BreakageCallback(O, params, reg, rng=np.random.default_rng(1), out_dir=".")
out = {{}}


def pending(fines_kinetic_j):
    """A replacement row whose parent (100 J kinetic) left no fragments, only fines moving off."""
    cb._pending = [{{"event": 7, "parent_id": 0, "step": O.iter, "fragment_ids": [], "parent_kinetic_j": 100.0,
                    "parent_potential_j": 0.0, "parent_elastic_j": 0.0, "fragments_kinetic_j": 0.0,
                    "fragments_potential_j": 0.0, "fines_kinetic_j": fines_kinetic_j, "fines_potential_j": 0.0}}]
    cb._complete_pending()


def failure():
    try:
        runtime.check_state(O, reg, params)
        return None
    except runtime.SceneFailure as exc:
        return str(exc)


pending(100.5)                   # +0.5 %: inside the 1 % bound
out["within"] = failure()
pending(150.0)                   # +50 %: the run fails, the first failing row named
out["beyond"] = failure()
budget = {{"initial_kinetic_j": 1000.0, "residual_j": 0.0}}
for name, residual in (("closes", -40.0), ("open", -60.0), ("open_positive", 60.0)):
    budget["residual_j"] = residual
    try:
        runtime.check_budget({{"energy_budget": budget}})
        out[name] = None
    except runtime.SceneFailure as exc:
        out[name] = str(exc)
json.dump(out, open("guard.json", "w"))
'''


def test_a_replacement_that_makes_energy_or_an_open_budget_fails_the_run(tmp_path):
    """The callback's energy check of a replacement is a guard: above 1 % of the parent's kinetic +
    elastic energy the scene's next state check raises (the run is recorded failed, not completed);
    a budget whose residual passes 5 % of the initial kinetic energy fails at completion."""
    out = run_yade_snippet(tmp_path, "guard.py", GUARD, "guard.json")
    assert out["within"] is None, out
    assert out["beyond"].startswith("guard energy_check: replacement 7 (rock body 0"), out
    assert out["closes"] is None, out
    assert out["open"].startswith("guard energy_budget") and out["open_positive"].startswith("guard energy_budget"), out
