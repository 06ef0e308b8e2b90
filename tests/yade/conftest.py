"""Every test below tests/yade runs real YADE: marked ``yade`` here, and YADE is looked for once.

A missing ``yade`` fails these tests (it is never a skip: CI installs it with .ci/setup);
the YADE version found is printed in the report header.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
YADE = shutil.which("yade")


def _version() -> str:
    try:
        out = subprocess.run([YADE, "--version"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        return f"unknown ({exc})"
    return out.strip().splitlines()[0] if out.strip() else "unknown"


def pytest_report_header(config):
    return f"yade: {YADE} ({_version()})" if YADE else "yade: NOT FOUND (tests/yade fail; run bash .ci/setup)"


def pytest_collection_modifyitems(config, items):
    for item in items:
        if HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.yade)


@pytest.fixture(scope="session", autouse=True)
def yade_installed():
    """Fails every YADE test, once per session, when ``yade`` is not on PATH."""
    if YADE is None:
        pytest.fail("yade is not installed: run bash .ci/setup", pytrace=False)
    return YADE
