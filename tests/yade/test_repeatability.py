"""Same inputs and seed, same bytes out: two runs of one spec give byte-identical
fragments.csv, energy.csv and, with breakage on, ledger.csv, events.csv and fines.csv,
for a drop-weight and a rockfall run that break and for both with breakage off.

The two runs differ in everything that used to leak into the results (docs/scenes.md,
"Repeatability"): run directories of different name lengths, different Python hash
seeds, and for the second run the first free TCP ports from 9000 up held by this test,
so its YADE takes other ports than the first (a different heap history in its main
thread). A scene re-run by hand, without the launcher's environment, restarts itself
with it and gives the same bytes again.
"""
from __future__ import annotations

import filecmp
import os
import re
import shutil
import socket
import subprocess
from contextlib import contextmanager

import pytest

from workflows.run.runner import run_scene
from workflows.scene.specs import DropWeightSpec, RockfallSpec

pytestmark = pytest.mark.yade
if shutil.which("yade") is None:  # pragma: no cover - CI installs yade (.ci/setup)
    pytest.fail("yade is not installed: run bash .ci/setup", pytrace=False)

ROCKFALL = RockfallSpec("limestone", 0.2, 10.0, 1, bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5, bed_base_depth_factor=0.0,
                        max_time_s=0.0013, end_criterion="max_time", min_fragment_size_m=0.04, vtk_frames=0,
                        size_law="vogel_peukert")   # breaks at the first impact (the default law: not here)
DROP_WEIGHT = DropWeightSpec("limestone", 0.02, 3.5, 1, min_fragment_size_m=0.007, vtk_frames=0)
BREAKAGE_FILES = ("ledger.csv", "events.csv", "event_rules.csv", "fines.csv")


@contextmanager
def ports_held(first=9000, n=8):
    """Listen on the first ``n`` free ports from ``first`` (YADE's python prompt starts its search at 9000)."""
    held = []
    port = first
    while len(held) < n and port < first + 200:
        s = socket.socket()
        try:
            s.bind(("localhost", port))
            s.listen()
            held.append(s)
        except OSError:
            s.close()
        port += 1
    try:
        yield [s.getsockname()[1] for s in held]
    finally:
        for s in held:
            s.close()


def _run(spec, out, hash_seed):
    old = os.environ.get("PYTHONHASHSEED")
    os.environ["PYTHONHASHSEED"] = str(hash_seed)   # the launcher passes the environment on to YADE
    try:
        res = run_scene(spec, out, timeout_s=300)
    finally:
        if old is None:
            os.environ.pop("PYTHONHASHSEED")
        else:
            os.environ["PYTHONHASHSEED"] = old
    assert res.status == "completed", (res.message, (out / "log.txt").read_text()[-3000:])
    return out


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """pair(spec, breakage) -> (first run dir, second run dir), run once per module."""
    made = {}

    def get(spec, breakage):
        key = (spec.kind, breakage)
        if key not in made:
            d = tmp_path_factory.mktemp(f"{spec.kind}-{'on' if breakage else 'off'}")
            spec = spec.replace(breakage_enabled=breakage)
            a = _run(spec, d / "a", 1)
            with ports_held():
                b = _run(spec, d / "second_run_with_a_longer_name", 2)
            made[key] = (a, b)
        return made[key]

    return get


def _lines(path):
    return path.read_text().count("\n")


def _prompt_port(run_dir) -> int:
    return int(re.search(r"TCP python prompt on localhost:(\d+)", (run_dir / "log.txt").read_text()).group(1))


@pytest.mark.parametrize("breakage", [True, False], ids=["breakage_on", "breakage_off"])
@pytest.mark.parametrize("spec", [ROCKFALL, DROP_WEIGHT], ids=["rockfall", "drop_weight"])
def test_two_runs_give_the_same_bytes(spec, breakage, pair):
    a, b = pair(spec, breakage)
    assert _prompt_port(a) != _prompt_port(b)   # the second YADE searched further for its ports
    names = ("fragments.csv", "energy.csv") + (BREAKAGE_FILES if breakage else ())
    for name in names:
        assert filecmp.cmp(a / name, b / name, shallow=False), f"{name} differs between two runs of one spec"
    if breakage:   # the case must break into several fragments, or the comparison proves little
        assert _lines(a / "ledger.csv") >= 2 and _lines(a / "fragments.csv") >= 3
    else:
        assert not (a / "ledger.csv").exists()


def test_scene_run_by_hand_restarts_itself_and_repeats(pair, tmp_path):
    """``yade -j1 -x -n scene.py`` without the launcher's GLIBC_TUNABLES: same bytes as the launched run."""
    a, _ = pair(ROCKFALL, True)
    hand = tmp_path / "by_hand"
    hand.mkdir()
    for name in ("params.json", "scene.py", "bed.npz"):
        shutil.copy(a / name, hand / name)
    env = {k: v for k, v in os.environ.items() if k not in ("GLIBC_TUNABLES", "PYTHONPATH", "VIRTUAL_ENV")}
    proc = subprocess.run(["yade", "-j1", "-x", "-n", "scene.py"], cwd=hand, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "rockfrag: restarting YADE with GLIBC_TUNABLES=glibc.malloc.tcache_count=0" in proc.stdout
    for name in ("fragments.csv", "energy.csv") + BREAKAGE_FILES:
        assert filecmp.cmp(a / name, hand / name, shallow=False), name
