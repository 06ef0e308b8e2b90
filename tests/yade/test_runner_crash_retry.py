"""A YADE process killed by SIGABRT/SIGSEGV (YADE 2023.02a's random heap corruption in its
polyhedra code) is relaunched by the runner, and the crash is kept on record.

The crash is injected by a launcher that aborts itself on its first call and then runs
the real ``yade``: the completed attempt is a real YADE run.
"""
import json
import stat

from workflows.run.runner import run_scene
from workflows.scene.specs import DropWeightSpec

LAUNCHER = """#!/bin/bash
if [ ! -f crashed_once ]; then touch crashed_once; kill -ABRT $$; fi
exec yade "$@"
"""


def _launcher(tmp_path):
    p = tmp_path / "yade_crashing_once"
    p.write_text(LAUNCHER)
    p.chmod(p.stat().st_mode | stat.S_IEXEC)
    return str(p)


def _spec():
    return DropWeightSpec("limestone", 0.02, 2.0, seed=1)


def test_crashed_attempt_is_relaunched_and_recorded(tmp_path):
    res = run_scene(_spec(), tmp_path / "run", yade_cmd=_launcher(tmp_path))
    assert res.status == "completed", res.message
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["crashes"] == [{"exit_code": -6, "log": "log.crash-1.txt"}]
    assert (tmp_path / "run" / "log.crash-1.txt").is_file()
    assert (tmp_path / "run" / "fragments.csv").is_file()


def test_no_retry_leaves_the_crash_recorded_as_failed(tmp_path):
    res = run_scene(_spec(), tmp_path / "run", yade_cmd=_launcher(tmp_path), crash_retries=0)
    assert res.status == "failed"
    assert res.exit_code == -6 and "code -6" in res.message
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["status"] == "failed" and "crashes" not in info
