"""Every test below tests/liggghts runs real LIGGGHTS (libliggghts.so.3 under Debian's python3.11):
marked ``liggghts`` here, and the library is looked for once.

A missing library fails these tests (never a skip: CI installs it with .ci/setup); the
LIGGGHTS version found is printed in the report header.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from workflows.run import liggghts_engine

HERE = Path(__file__).resolve().parent


def pytest_report_header(config):
    why = liggghts_engine.available()
    return f"liggghts: {liggghts_engine.version() or 'unknown version'}" if why is None else \
        f"liggghts: NOT USABLE ({why}; tests/liggghts fail; run bash .ci/setup)"


def pytest_collection_modifyitems(config, items):
    for item in items:
        if HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.liggghts)


@pytest.fixture(scope="session", autouse=True)
def liggghts_installed():
    """Fails every LIGGGHTS test, once per session, when the library cannot be loaded."""
    why = liggghts_engine.available()
    if why is not None:
        pytest.fail(f"LIGGGHTS cannot run: {why}; run bash .ci/setup", pytrace=False)
