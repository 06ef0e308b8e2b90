"""The option vocabularies the host checks a spec against are the ones the engine side reads.

The host validates a spec's choices (scene/spec_base.py) before any engine starts; the
engine side (yade_scripts/, which imports ``yade`` and cannot be imported here) reads the same
choices from params.json. Each engine-side tuple is read from its source with ``ast`` and
compared with the host's; the reader is shown to catch a planted difference.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from breakage_plugin import T10_RULES
from breakage_plugin.events import EVENT_RULES as TRACKER_RULES
from workflows.scene import spec_base

REPO = Path(__file__).resolve().parents[2]

#: host name -> (engine-side file, its name there)
TIES = {
    "REPRESENTATIONS": ("yade_scripts/breakage/replace.py", "REPRESENTATIONS"),
    "SMALL_REPRESENTATIONS": ("yade_scripts/breakage/replace.py", "SMALL_REPRESENTATIONS"),
    "FRAGMENT_RELEASES": ("yade_scripts/breakage/replace.py", "FRAGMENT_RELEASES"),
    "DRAW_MODES": ("yade_scripts/draws.py", "DRAW_MODES"),
    "BREAKAGE_DRAWS": ("yade_scripts/draws.py", "BREAKAGE_DRAWS"),
    "END_CRITERIA": ("yade_scripts/run_end.py", "CRITERIA"),
    "REST_RULES": ("yade_scripts/run_end.py", "REST_RULES"),
    "OVERLAP_SPEEDS": ("yade_scripts/timestep.py", "OVERLAP_SPEEDS"),
}


def engine_value(path: Path, name: str):
    """The literal value of the module-level assignment ``name = ...`` in ``path`` (KeyError when absent)."""
    tree = ast.parse(path.read_text(), str(path))
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        if any(isinstance(t, ast.Name) and t.id == name for t in targets) and node.value is not None:
            return ast.literal_eval(node.value)
    raise KeyError(f"{path}: no module-level {name} = <literal>")


def imported_names(path: Path, module: str) -> set:
    tree = ast.parse(path.read_text(), str(path))
    return {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == module for a in n.names}


@pytest.mark.parametrize("host_name", sorted(TIES))
def test_host_vocabulary_is_the_engine_sides(host_name):
    path, name = TIES[host_name]
    assert getattr(spec_base, host_name) == engine_value(REPO / path, name), f"{host_name} differs from {path} {name}"


def test_event_rules_are_the_trackers_and_the_callbacks_within_impact_rule():
    within = engine_value(REPO / "yade_scripts/breakage/callback.py", "WITHIN_IMPACT_RULE")
    assert spec_base.EVENT_RULES == TRACKER_RULES + (within,)
    assert "EVENT_RULES" in imported_names(REPO / "yade_scripts/breakage/callback.py", "breakage_plugin.events")


def test_t10_rules_are_shared_not_copied():
    """Both sides import the t10 rules from breakage_plugin (no copy to keep in step)."""
    assert spec_base.T10_RULES is T10_RULES
    assert "T10_RULES" in imported_names(REPO / "yade_scripts/breakage/callback.py", "breakage_plugin.criterion")


def test_the_reader_catches_a_planted_difference(tmp_path):
    planted = tmp_path / "draws.py"
    planted.write_text('import yade\nDRAW_MODES = ("independent", "paired", "shuffled")\n')
    assert engine_value(planted, "DRAW_MODES") != spec_base.DRAW_MODES
    with pytest.raises(KeyError):
        engine_value(planted, "END_CRITERIA")
