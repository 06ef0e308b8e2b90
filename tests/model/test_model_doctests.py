"""The worked examples in breakage_plugin's docstrings run, on both interpreters (tests/model).

Each ``>>>`` example is a doctest: a number that changes with the model fails here instead of
standing wrong in the prose. The runner is shown to report a planted wrong example.
"""
from __future__ import annotations

import doctest
import importlib
import io
import pkgutil

import pytest

import breakage_plugin

OPTIONS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
MODULES = sorted(m.name for m in pkgutil.iter_modules(breakage_plugin.__path__, "breakage_plugin."))


def run_examples(obj, name: str) -> tuple:
    """(examples tried, examples failed, the runner's report) of every docstring of ``obj``."""
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=OPTIONS)
    for test in doctest.DocTestFinder().find(obj, name):
        runner.run(test, out=out.write)
    res = runner.summarize(verbose=False)
    return res.attempted, res.failed, out.getvalue()


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    tried, failed, report = run_examples(importlib.import_module(name), name)
    assert failed == 0, report


def test_the_examples_exist_and_a_wrong_one_fails():
    assert sum(run_examples(importlib.import_module(n), n)[0] for n in MODULES) >= 8

    def planted():
        """>>> 1 + 1
        3
        """
    tried, failed, report = run_examples(planted, "planted")
    assert (tried, failed) == (1, 1) and "Expected:" in report
