"""``fragment_release = "contact_energy"`` (a sensitivity, not the default): the fragments of a parent get
their mass share of the contact energy it held as a radial expansion about their mass centre, so
their kinetic energy grows by exactly that share while their momentum and angular momentum stay the
parent's (yade_scripts/breakage/replace.py ``release_energy``). Real YADE; ``replace_body`` as the
breakage callback calls it, once without and once with the release, from the same state."""

import pytest

from yade_snippet import run_yade_snippet

pytestmark = pytest.mark.yade

SCRIPT = r'''
import json, sys
sys.path.insert(0, {repo!r})
sys.path.insert(0, {repo!r} + "/tests/yade/fixtures")
from breakage_testscene import cube_rock
import numpy as np
from yade import O, Vector3
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Polyhedra_Aabb, InteractionLoop,
                          NewtonIntegrator)
from yade_scripts.registry import RockRegistry
from yade_scripts.breakage.replace import replace_body, set_angular_velocity
from yade_scripts.outputs import kinetic_energy_j
from breakage_plugin.fragmentation import fragment_polyhedron

params = {{"material": {{"young_pa": 2e10, "poisson": 0.25, "density_kg_per_m3": 2710.0, "friction_static": 0.39}},
          "gravity_m_per_s2": 9.81}}
out = {{}}
for case, release_j in (("none", 0.0), ("release", 50.0)):
    O.reset()
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Polyhedra_Aabb()]),
                 InteractionLoop([], [], []), NewtonIntegrator(gravity=(0, 0, 0))]
    O.dt = 1e-7
    reg = RockRegistry()
    pid, cube = cube_rock(O, reg, centre=(0, 0, 5))
    O.bodies[pid].state.vel = Vector3(3.0, -2.0, 1.0)
    set_angular_velocity(O.bodies[pid].state, Vector3(0.5, 1.0, -2.0))
    frag = fragment_polyhedron(cube, np.full(8, 0.008), np.array([0, 0, 5.0]), np.random.default_rng(2))
    rep = replace_body(O, reg, params, pid, list(frag.cells), None, representation="clump", release_j=release_j)
    st = [O.bodies[i].state for i in rep.fragment_ids]
    c = sum(np.array(list(s.pos)) * s.mass for s in st) / sum(s.mass for s in st)
    out[case] = {{"ke_j": sum(kinetic_energy_j(O.bodies[i]) for i in rep.fragment_ids),
                 "momentum": [float(x) for x in sum(np.array(list(s.vel)) * s.mass for s in st)],
                 "ang_momentum": [float(x) for x in sum(np.cross(np.array(list(s.pos)) - c, np.array(list(s.vel))) * s.mass
                                                        for s in st)],
                 "released_j": rep.released_j, "fragments_kg": sum(s.mass for s in st), "parent_kg": 0.064 * 2710.0,
                 "fragments_kinetic_j": rep.fragments_kinetic_j, "energy_fix_j": rep.energy_fix_j}}
json.dump(out, open("release.json", "w"))
'''


def test_the_fragments_get_their_share_of_the_contact_energy_as_a_radial_expansion(tmp_path):
    out = run_yade_snippet(tmp_path, "release.py", SCRIPT, "release.json")
    none, rel = out["none"], out["release"]
    share = 50.0 * rel["fragments_kg"] / rel["parent_kg"]
    assert none["released_j"] == 0.0 and rel["released_j"] == pytest.approx(share, rel=1e-12)
    assert rel["ke_j"] - none["ke_j"] == pytest.approx(share, rel=1e-9)       # exactly the share, no more
    assert rel["fragments_kinetic_j"] == pytest.approx(rel["ke_j"], rel=1e-12)
    # the fix (a placement never adds energy) takes what it takes without the release, not the release
    assert rel["energy_fix_j"] == pytest.approx(none["energy_fix_j"], abs=1e-9 * share)
    # momentum and angular momentum kept, up to the fix's one factor on every velocity (1 - 1e-8 here)
    assert rel["momentum"] == pytest.approx(none["momentum"], rel=1e-8)
    assert rel["ang_momentum"] == pytest.approx(none["ang_momentum"], rel=1e-8, abs=1e-8)
