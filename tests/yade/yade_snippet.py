"""Run a short Python script inside real YADE for a test and read the JSON it writes."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

#: the repository root, for the scripts' ``sys.path.insert(0, {repo!r})``
REPO = str(Path(__file__).resolve().parents[2])

#: the head of a snippet that calls ``replace_body`` as the breakage callback does: the fixtures, the
#: replacement's modules and a limestone ``params`` (a template, like the scripts it starts)
REPLACE_SNIPPET_HEAD = r'''
import json, sys
sys.path.insert(0, {repo!r})
sys.path.insert(0, {repo!r} + "/tests/yade/fixtures")
from breakage_testscene import cube_rock, sphere_contact_engines
import numpy as np
from yade_scripts.registry import RockRegistry
from yade_scripts.breakage.replace import replace_body
from yade_scripts.breakage.replacing import ReplacingMixin
from breakage_plugin.fragmentation import fragment_polyhedron
params = {{"material": {{"young_pa": 2e10, "poisson": 0.25, "density_kg_per_m3": 2710.0, "friction_static": 0.39}}, "gravity_m_per_s2": 9.81}}
'''


def run_yade_snippet(tmp_path, name: str, script: str, out_json: str, timeout_s: float = 120) -> dict:
    """Write ``script`` (a template with ``{repo}``) to ``tmp_path/name``, run ``yade -x -n -j1`` on it
    there, assert it exited 0 (stderr's tail in the message), and return the JSON it wrote."""
    (tmp_path / name).write_text(script.format(repo=REPO))
    assert shutil.which("yade")
    proc = subprocess.run(["yade", "-x", "-n", "-j1", name], cwd=tmp_path, capture_output=True, text=True,
                          timeout=timeout_s, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads((tmp_path / out_json).read_text())
