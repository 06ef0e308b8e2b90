"""energy.csv's bed kinetic energy (YADE's C++ total less the rock's and the impactor's) equals the bed
spheres' own sum while clump fragments spin beside them: YADE's total counts a clump once, not its
members (outputs.EnergyRecorder.record). Real YADE."""

import pytest

from yade_snippet import run_yade_snippet

pytestmark = pytest.mark.yade

SCRIPT = r'''
import json, sys
sys.path.insert(0, {repo!r})
sys.path.insert(0, {repo!r} + "/tests/yade/fixtures")
from breakage_testscene import cube_rock, sphere_contact_engines
import numpy as np
from yade import O, Vector3, utils
from yade_scripts.registry import RockRegistry
from yade_scripts.breakage.replace import replace_body, set_angular_velocity
from yade_scripts.outputs import EnergyRecorder, kinetic_energy_j
from breakage_plugin.fragmentation import fragment_polyhedron

params = {{"material": {{"young_pa": 2e10, "poisson": 0.25, "density_kg_per_m3": 2710.0, "friction_static": 0.39}},
          "gravity_m_per_s2": 9.81}}
O.engines = sphere_contact_engines(gravity=(0, 0, -9.81))
O.dt = 1e-6
rng = np.random.default_rng(2)
bed = [O.bodies.append(utils.sphere((x, 3.0, 0.1), 0.05)) for x in np.linspace(-1, 1, 9)]
for i in bed:
    O.bodies[i].state.vel = Vector3(*rng.normal(size=3) * 0.3)
reg = RockRegistry()
pid, cube = cube_rock(O, reg, centre=(0, 0, 5))
O.bodies[pid].state.vel = Vector3(3, -2, 1)
frag = fragment_polyhedron(cube, np.full(8, 0.008), np.array([0, 0, 5.0]), rng)
ids = replace_body(O, reg, params, pid, list(frag.cells), None, representation="clump").fragment_ids
for i in ids:
    set_angular_velocity(O.bodies[i].state, Vector3(*rng.normal(size=3) * 5))
O.run(20, True)
rec = EnergyRecorder(params, reg, None, impactor_ids=[], bed_ids=bed)
row = rec.record()
members = [k for i in ids for k in reg[i].extra["members"] + reg[i].extra["mass_points"]]
json.dump({{"ke_bed_j": row["ke_bed_j"], "bed_sum_j": sum(kinetic_energy_j(O.bodies[i]) for i in bed),
           "ke_rock_j": row["ke_rock_j"], "members_sum_j": sum(kinetic_energy_j(O.bodies[k]) for k in members),
           "n_clumps": len(ids)}}, open("rec.json", "w"))
'''


def test_bed_kinetic_energy_is_the_bed_spheres_own_beside_spinning_clumps(tmp_path):
    out = run_yade_snippet(tmp_path, "rec.py", SCRIPT, "rec.json")
    assert out["n_clumps"] == 8 and out["ke_rock_j"] > 1000 * out["bed_sum_j"] > 0, out
    assert out["members_sum_j"] == pytest.approx(out["ke_rock_j"], rel=1e-12)   # a rigid clump: the same energy
    assert out["ke_bed_j"] == pytest.approx(out["bed_sum_j"], rel=1e-9, abs=1e-9 * out["ke_rock_j"]), out
