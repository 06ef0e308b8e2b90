"""The worked examples of the engine-side modules that import no engine (pure Python), run as doctests
on the host: yade_scripts/run_end.py (the rest rule: a body at the apex of a flight is never at rest
by the window), yade_scripts/fragment_table.py and yade_scripts/draws.py. The runner is the one of
tests/host/test_workflow_doctests.py."""
from __future__ import annotations

import importlib

import pytest

from tests.host.test_workflow_doctests import run_examples

PURE_MODULES = ("yade_scripts.run_end", "yade_scripts.fragment_table", "yade_scripts.draws")


@pytest.mark.parametrize("name", PURE_MODULES)
def test_engine_side_examples(name):
    tried, failed, report = run_examples(importlib.import_module(name))
    assert tried >= 2 and failed == 0, report
