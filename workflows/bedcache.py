"""Settled beds, cached by their parameters (host side).

A bed is identified by the sha256 of its parameters (sphere size, extent, depth,
polydispersity, seed, gravity), the lithology's material values, and
``BED_ALGORITHM_VERSION`` of ``yade_scripts/bed.py`` (read from its source: bump it
whenever the settling changes, and every cached bed is settled anew).
It lives in ``<cache>/<key>/bed.npz`` (+ ``bed.npz.json`` metadata), with ``<cache>``
= ``$ROCKFRAG_BED_CACHE`` or ``~/.cache/rockfrag/beds``.

Concurrency: the first run needing a bed takes an exclusive ``flock`` on
``<cache>/<key>.lock``, settles it in a private temporary directory with YADE
(``bed_settle.py``) and renames that directory into place; runs arriving meanwhile
wait on the lock and then find the bed. A crashed settle leaves only its temporary
directory (ignored, removed by the next settle of that key).
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

from .scriptgen import REPO_ROOT, bed_settle_script

MATERIAL_KEYS = ("young_pa", "poisson", "density_kg_per_m3", "friction_static", "restitution")


def default_cache_dir() -> Path:
    env = os.environ.get("ROCKFRAG_BED_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "rockfrag" / "beds"


def bed_key(bed: dict, material: dict, repo_root: Path | None = None) -> str:
    """Cache key (hex) of a bed: its parameters, the material values, the settling code."""
    repo_root = Path(repo_root) if repo_root else REPO_ROOT
    src = (repo_root / "yade_scripts" / "bed.py").read_text()
    m = re.search(r"^BED_ALGORITHM_VERSION = (\d+)", src, re.M)
    if not m:
        raise RuntimeError("yade_scripts/bed.py lacks BED_ALGORITHM_VERSION")
    ident = {"bed": {k: bed[k] for k in sorted(("d_m", "extent_m", "depth_m", "polydispersity", "seed",
                                                 "gravity_m_per_s2"))},
             "material": {k: material[k] for k in MATERIAL_KEYS},
             "algorithm_version": int(m.group(1))}
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:20]


def ensure_bed(bed: dict, material: dict, cache_dir: Path | None = None, yade_cmd: str = "yade",
               progress=None, repo_root: Path | None = None, env: dict | None = None) -> Path:
    """Path of the cached ``bed.npz`` for these parameters, settling it first if needed."""
    cache_dir = Path(cache_dir) if cache_dir else default_cache_dir()
    cache_dir.mkdir(parents=True, exist_ok=True)
    key = bed_key(bed, material, repo_root)
    final = cache_dir / key
    target = final / "bed.npz"
    if target.is_file():
        return target
    with open(cache_dir / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if target.is_file():        # settled by another run while we waited
                return target
            for old in cache_dir.glob(f"{key}.tmp-*"):
                shutil.rmtree(old, ignore_errors=True)
            work = cache_dir / f"{key}.tmp-{os.getpid()}"
            work.mkdir()
            (work / "bed_params.json").write_text(json.dumps({"bed": bed, "material": material}, indent=2))
            (work / "bed_settle.py").write_text(bed_settle_script(repo_root))
            if progress:
                progress(f"settling bed {key} (once; cached in {cache_dir})")
            t0 = time.time()
            with open(work / "log.txt", "w") as log:
                proc = subprocess.Popen([yade_cmd, "-j1", "-x", "-n", "bed_settle.py"], cwd=work, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, env=env, text=True, errors="replace", bufsize=1)
                for line in proc.stdout:
                    log.write(line)
                    if progress and line.startswith("rockfrag-progress:"):
                        progress(line[len("rockfrag-progress:"):].strip())
                rc = proc.wait()
            if rc != 0 or not (work / "bed.npz").is_file():
                tail = (work / "log.txt").read_text(errors="replace")[-2000:]
                raise RuntimeError(f"bed settling failed (exit code {rc}); log {work / 'log.txt'}:\n{tail}")
            meta = json.loads((work / "bed.npz.json").read_text())
            meta["settle_wall_s"] = time.time() - t0
            (work / "bed.npz.json").write_text(json.dumps(meta, indent=2))
            os.replace(work, final)
            return target
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
