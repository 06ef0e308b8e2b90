"""yade_scripts/bulk.Coordinates in real YADE: the bed's coordinates from one C++ pass are the bodies'
own, and stay so when a body below them is erased (YADE's list then shifts by one; the reader must
notice and read the bodies one by one, which a reader indexing the C++ list blindly does not)."""
from __future__ import annotations

from yade_snippet import run_yade_snippet

SCRIPT = r'''
import json, sys
sys.path.insert(0, {repo!r})
import numpy as np
from yade import O, utils, _utils
from yade_scripts.bulk import Coordinates
rng = np.random.default_rng(3)
ids = [O.bodies.append(utils.sphere(tuple(rng.uniform(-1, 1, 3)), 0.05)) for _ in range(40)]
bed = ids[5:30]                       # a bed that does not start at id 0
reader = Coordinates(O, bed)
out = {{"before": [reader.axis(k) for k in range(3)],
        "truth_before": [[O.bodies[i].state.pos[k] for i in bed] for k in range(3)]}}
O.bodies.erase(ids[2])                # a body below the bed goes: the C++ list shifts
column = _utils.coordsAndDisplacements(2)[0]
out["blind_after"] = [column[i] for i in bed]    # what indexing the list without the check gives
out["after"] = [reader.axis(k) for k in range(3)]
out["truth_after"] = [[O.bodies[i].state.pos[k] for i in bed] for k in range(3)]
out["empty"] = Coordinates(O, []).axis(2)
json.dump(out, open("bulk.json", "w"))
'''


def test_bulk_coordinates_are_the_bodies_own_and_survive_an_erased_body_below(tmp_path):
    out = run_yade_snippet(tmp_path, "bulk.py", SCRIPT, "bulk.json")
    assert out["before"] == out["truth_before"]          # the same floats, bit for bit
    assert out["blind_after"] != out["truth_after"][2]   # the shifted list is wrong: the check matters
    assert out["after"] == out["truth_after"]
    assert out["empty"] == []
