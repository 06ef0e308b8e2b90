"""Cost of running YADE with glibc's per-thread malloc cache off (what makes runs repeatable,
docs/scenes.md "Repeatability"), measured side by side on the same run directories.

    .venv/bin/python bench/bench_repeatable_malloc.py [--repeats 3]

Makes two run directories with ``run_scene`` (the tests' small breaking rockfall,
D = 0.2 m at h = 10 m on 88 bed spheres, and a 2 cm limestone particle under the
drop-weight ball at 3.5 m/s, breakage on for both), then re-runs each ``scene.py``
alternately with ``GLIBC_TUNABLES=glibc.malloc.tcache_count=0`` (as the launcher does)
and without it (``ROCKFRAG_MALLOC_RESTART=1`` keeps the scene from restarting itself
with it), ``--repeats`` times, and prints the median stepping-loop wall time
(completed.json ``loop.loop_wall_s``) of each and their ratio, and the median of the
back-to-back pair ratios (target <= 1.10).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.run.launcher import yade_env  # noqa: E402
from workflows.run.runner import run_scene  # noqa: E402
from workflows.scene.specs import DropWeightSpec, RockfallSpec  # noqa: E402

SCENES = {
    "rockfall": RockfallSpec("limestone", 0.2, 10.0, 1, bed_size_ratio=4.0, bed_extent_factor=2.0,
                             bed_depth_factor=0.5, max_time_s=0.0015, breakage_enabled=True,
                             min_fragment_size_m=0.04),
    "drop-weight": DropWeightSpec("limestone", 0.02, 3.5, 1, breakage_enabled=True, min_fragment_size_m=0.004,
                                  vtk_frames=0),
}


def loop_wall_s(run_dir: Path, cache_off: bool) -> float:
    env = yade_env(1)
    if not cache_off:
        env.pop("GLIBC_TUNABLES", None)
        env["ROCKFRAG_MALLOC_RESTART"] = "1"
    with open(run_dir / "log.bench.txt", "w") as log:
        subprocess.run(["yade", "-j1", "-x", "-n", "scene.py"], cwd=run_dir, env=env, stdout=log,
                       stderr=subprocess.STDOUT, check=True)
    done = json.loads((run_dir / "completed.json").read_text())
    assert done["malloc_cache_off"] is cache_off, done["malloc_cache_off"]
    return float(done["loop"]["loop_wall_s"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench-malloc-"))
    try:
        for name, spec in SCENES.items():
            res = run_scene(spec, tmp / name, timeout_s=600)
            if res.status != "completed":
                print(f"{name}: set-up run failed: {res.message}")
                return 1
            on, off, pairs = [], [], []
            for k in range(args.repeats):
                order = (True, False) if k % 2 == 0 else (False, True)
                got = {flag: loop_wall_s(res.run_dir, flag) for flag in order}
                off.append(got[True])
                on.append(got[False])
                pairs.append(got[True] / got[False])
            print(f"{name}: loop wall time, median of {args.repeats}: cache off {statistics.median(off):.2f} s, "
                  f"cache on {statistics.median(on):.2f} s, "
                  f"ratio {statistics.median(off) / statistics.median(on):.3f}; "
                  f"median pair ratio {statistics.median(pairs):.3f} (target <= 1.10)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    os.environ.pop("GLIBC_TUNABLES", None)
    sys.exit(main())
