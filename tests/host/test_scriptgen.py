"""Snapshot tests of generated scene scripts: each scene holds only the functors it uses.

The expected scripts live in tests/host/snapshots/. After an intended change to the
generator, refresh them with:

    ROCKFRAG_REFRESH_SNAPSHOTS=1 .venv/bin/python -m pytest tests/host/test_scriptgen.py

and review the diff (git diff tests/host/snapshots) before committing.
"""
import os
import re
from pathlib import Path

import pytest

from workflows.scene.specs import DropWeightSpec, RockfallSpec
from workflows.scene.scriptgen import bed_settle_script, functors, scene_script

SNAP = Path(__file__).parent / "snapshots"
REPO = "/REPO"   # placeholder repository path, so snapshots do not depend on the checkout

CASES = {
    "drop_weight_ball": DropWeightSpec("limestone", 0.02, 2.5, 1),
    "drop_weight_particle_only": DropWeightSpec("limestone", 0.02, 2.0, 1, impactor="none", particle_shape="cube"),
    "drop_weight_breakage": DropWeightSpec("limestone", 0.02, 2.5, 1, breakage_enabled=True),
    "rockfall": RockfallSpec("limestone", 1.0, 10.0, 1),
    "rockfall_breakage": RockfallSpec("limestone", 1.0, 10.0, 1, breakage_enabled=True),
}


def _check(name: str, text: str):
    path = SNAP / f"{name}.py.txt"
    if os.environ.get("ROCKFRAG_REFRESH_SNAPSHOTS") == "1":
        SNAP.mkdir(exist_ok=True)
        path.write_text(text)
    assert path.is_file(), f"missing snapshot {path}; create it with ROCKFRAG_REFRESH_SNAPSHOTS=1 (see module doc)"
    assert text == path.read_text(), (f"generated script {name} differs from {path}; if intended, refresh with "
                                      "ROCKFRAG_REFRESH_SNAPSHOTS=1 .venv/bin/python -m pytest tests/host/test_scriptgen.py")


@pytest.mark.parametrize("name", sorted(CASES))
def test_scene_script_matches_snapshot(name):
    text = scene_script(CASES[name].to_params(REPO), REPO)
    compile(text, name, "exec")
    _check(name, text)


def test_bed_settle_script_matches_snapshot():
    _check("bed_settle", bed_settle_script(REPO))


def _used_classes(text):
    return set(re.findall(r"\b((?:Bo1|Ig2|Ip2|Law2)_\w+)\(", text))


def _imported_classes(text):
    block = text.split("from yade.wrapper import (")[1].split(")")[0]
    return {w.strip().rstrip(",") for w in block.split() if w.strip(",")}


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_imported_functor_is_used_and_nothing_else(name):
    params = CASES[name].to_params(REPO)
    text = scene_script(params, REPO)
    used = _used_classes(text)
    fn = functors(params)
    assert used == set(fn["bound"] + fn["ig2"] + fn["ip2"] + fn["law2"])
    imported = _imported_classes(text)
    for cls in imported:        # nothing imported that the script does not call
        assert re.search(rf"\b{cls}\(", text), f"{cls} imported but unused in {name}"
    assert ("BreakageCallback" in text) == params["breakage"]["enabled"]


def test_functor_sets_follow_the_bodies_present():
    dw_none = functors(CASES["drop_weight_particle_only"].to_params(REPO))
    assert not any("Sphere" in f for f in sum(dw_none.values(), []))        # no ball: no sphere functor
    rf = functors(CASES["rockfall"].to_params(REPO))
    assert "Ig2_Polyhedra_Polyhedra_PolyhedraGeom" in rf["ig2"]             # the block on the apron's slabs
    clumps = functors(CASES["rockfall_breakage"].to_params(REPO))   # default: clump fragments (member spheres)
    assert "Ig2_Sphere_Sphere_ScGeom" in clumps["ig2"] and "Ig2_Sphere_Polyhedra_ScGeom" in clumps["ig2"]
    assert "Law2_ScGeom_ViscElPhys_Basic" not in sum(functors(CASES["drop_weight_ball"].to_params(REPO)).values(), [])
