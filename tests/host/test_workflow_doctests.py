"""The worked examples in the docstrings of workflows/ run as doctests (host interpreter).

breakage_plugin's run on both interpreters (tests/model/test_model_doctests.py, whose runner
is shown there to report a planted wrong example).
"""
from __future__ import annotations

import doctest
import importlib
import io
import pkgutil

import pytest

import workflows

MODULES = sorted(m.name for m in pkgutil.walk_packages(workflows.__path__, "workflows.")
                 if not m.name.endswith("__main__"))


def run_examples(module) -> tuple:
    """(examples tried, examples failed, the runner's report) of every docstring of ``module``."""
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in doctest.DocTestFinder().find(module):
        runner.run(test, out=out.write)
    res = runner.summarize(verbose=False)
    return res.attempted, res.failed, out.getvalue()


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    tried, failed, report = run_examples(importlib.import_module(name))
    assert failed == 0, report


def test_the_examples_exist():
    assert sum(run_examples(importlib.import_module(n))[0] for n in MODULES) >= 10
