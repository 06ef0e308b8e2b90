"""Settled beds, cached by their parameters (host side).

A bed is identified by the sha256 of its parameters (sphere size, extent, depth,
polydispersity, seed, gravity), the lithology's material values, and
``BED_ALGORITHM_VERSION`` of ``yade_scripts/bed.py`` (read from its source: bump it
whenever the settling changes, and every cached bed is settled anew).
It lives in ``<cache>/<key>/bed.npz`` (+ ``bed.npz.json`` metadata), with ``<cache>``
= ``$ROCKFRAG_BED_CACHE`` or ``~/.cache/rockfrag/beds``.

Scaling: beds of different block sizes but the same ratios (sphere size, extent and
depth over the sphere size) are geometrically similar up to the gravity overlaps, which
are ~1e-5 of a diameter (rho g d / E for a column of 10 spheres). So only a reference
bed with sphere diameter ``REFERENCE_D_M`` = 0.1 m is settled and cached, and
:func:`install_bed` writes it into a run directory scaled by d / 0.1: one bed per
lithology and ratio set instead of one per block size. The scaled bed starts with
overlaps off its equilibrium by that ~1e-5 d (released in the first steps, damped by
the bed's viscosity).

Shipped beds: ``data/beds/<key>.npz`` (+ ``<key>.json``) hold settled reference beds for
the default bed ratios and the quick study's, for every lithology (:data:`SHIPPED`, written
by :func:`ship_beds`). A bed missing from the cache is taken from there when its key is
shipped (same parameters, material values and settling code, so the same key), so a
fresh machine does not settle the default beds (5 to 14 minutes each here); any other
bed, or a changed material or ``BED_ALGORITHM_VERSION``, is settled as before.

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
import time
from pathlib import Path

import numpy as np

from ..core.atomic_io import replace_into
from ..core.paths import REPO_ROOT
from ..scene.scriptgen import bed_settle_script
from .launcher import launch, log_tail, yade_command

MATERIAL_KEYS = ("young_pa", "poisson", "density_kg_per_m3", "friction_static", "restitution")


def default_cache_dir() -> Path:
    env = os.environ.get("ROCKFRAG_BED_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "rockfrag" / "beds"


def _settle_version(src: str, name: str) -> int:
    """The integer constant ``name`` of yade_scripts/bed.py's source ``src`` (a settling-code version)."""
    m = re.search(rf"^{name} = (\d+)", src, re.M)
    if not m:
        raise RuntimeError(f"yade_scripts/bed.py lacks {name}")
    return int(m.group(1))


def bed_key(bed: dict, material: dict, repo_root: Path | None = None) -> str:
    """Cache key (hex) of a bed: its parameters, the material values, the settling code."""
    repo_root = Path(repo_root) if repo_root else REPO_ROOT
    src = (repo_root / "yade_scripts" / "bed.py").read_text()
    base = tuple(k for k in BASE_KEYS if k in bed)   # a bed without a coarser base keeps the key it always had
    keys = ("d_m", "extent_m", "depth_m", "polydispersity", "seed", "gravity_m_per_s2") + base
    ident = {"bed": {k: bed[k] for k in sorted(keys)},
             "material": {k: material[k] for k in MATERIAL_KEYS},
             "algorithm_version": _settle_version(src, "BED_ALGORITHM_VERSION")}
    if base:   # how a layered bed settles: its own version
        ident["base_settle_version"] = _settle_version(src, "BASE_SETTLE_VERSION")
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:20]


REFERENCE_D_M = 0.1
#: the keys of a bed's coarser base (yade_scripts/bed.py), present only when it has one
BASE_KEYS = ("base_d_m", "base_depth_m")


def reference_bed(bed: dict) -> dict:
    """The reference-size bed (sphere diameter REFERENCE_D_M) similar to ``bed``."""
    f = REFERENCE_D_M / bed["d_m"]
    return {"d_m": REFERENCE_D_M, "extent_m": bed["extent_m"] * f, "depth_m": bed["depth_m"] * f,
            "polydispersity": bed["polydispersity"], "seed": bed["seed"], "gravity_m_per_s2": bed["gravity_m_per_s2"],
            **{k: bed[k] * f for k in BASE_KEYS if k in bed}}


def tile_bed(xyzr: np.ndarray, tile_extent_m: float, tiles: int) -> np.ndarray:
    """``tiles`` x ``tiles`` copies of a bed of side ``tile_extent_m`` centred on the origin, side by side,
    the whole centred on the origin (x, y shifted; z and radii kept)."""
    out = []
    for i in range(tiles):
        for j in range(tiles):
            shift = np.array([(i - (tiles - 1) / 2.0) * tile_extent_m, (j - (tiles - 1) / 2.0) * tile_extent_m, 0.0, 0.0])
            out.append(xyzr + shift)
    return np.vstack(out)


def install_bed(bed: dict, material: dict, run_dir: Path, cache_dir: Path | None = None, yade_cmd: str = "yade",
                progress=None, repo_root: Path | None = None, env: dict | None = None) -> dict:
    """Write ``run_dir/bed.npz`` for ``bed`` (scaled from the cached reference bed); returns its metadata.

    A bed with ``tiles`` > 1 is ``tiles`` x ``tiles`` copies of the settled bed of side
    ``tile_extent_m`` (:func:`tile_bed`): a large bed without settling one (settling 9,000 spheres
    takes 5 to 14 minutes here, a 16 times larger bed some hours); each copy settled against the
    walls of its own box, so the seams hold the looser packing of a wall.
    """
    tiles = int(bed.get("tiles", 1))
    tile = dict(bed, extent_m=bed["tile_extent_m"]) if tiles > 1 else bed
    ref = ensure_bed(reference_bed(tile), material, cache_dir, yade_cmd, progress, repo_root, env)
    with np.load(ref) as z:
        xyzr = np.array(z["xyzr"]) * (bed["d_m"] / REFERENCE_D_M)
    if tiles > 1:
        xyzr = tile_bed(xyzr, tile["extent_m"], tiles)
    tmp = Path(run_dir) / f".bed.npz.tmp{os.getpid()}.npz"
    try:
        np.savez(tmp, xyzr=xyzr)
        replace_into(tmp, Path(run_dir) / "bed.npz")
    finally:
        if tmp.exists():   # a full disk: no half-written bed left beside the run's files
            tmp.unlink()
    meta_file = Path(str(ref) + ".json")
    meta = json.loads(meta_file.read_text()) if meta_file.is_file() else {}
    meta.update({"cache": str(ref.parent), "scale": bed["d_m"] / REFERENCE_D_M, "n_spheres": int(len(xyzr)),
                 "top_z_m": float((xyzr[:, 2] + xyzr[:, 3]).max()), "tiles": tiles})
    return meta


def shipped_dir(repo_root: Path | None = None) -> Path:
    """Directory of the shipped settled beds (``data/beds`` of the repository)."""
    return (Path(repo_root) if repo_root else REPO_ROOT) / "data" / "beds"


#: the reference beds shipped in data/beds: (bed_size_ratio, bed_extent_factor, bed_depth_factor)
#: of the rockfall scene's defaults (the grid's D/10 ground), of data/sweeps/quick.toml (the same
#: bed on its D/4 ground) and the tests' small bed (D/4, 4 D x 0.5 D), bed_seed 0, every lithology
#: (bed_size_ratio, extent, depth, base depth[, base grain factor]): the default bed (D/10, 3 D x 1 D on a 2 D
#: base of D/5), the quick study's on its D/4 ground (the fidelity's rule makes its base of the ground's
#: grains: one layer 3 D deep), the same beds on a rigid floor (base 0: the former defaults), and the
#: tests' and the engine check's small bed (4 D x 0.5 D, on a rigid floor and on a base of D/2 grains)
SHIPPED = ((10.0, 3.0, 1.0, 2.0), (4.0, 3.0, 1.0, 2.0), (10.0, 3.0, 1.0, 0.0), (4.0, 3.0, 1.0, 0.0),
           (4.0, 4.0, 0.5, 0.0), (4.0, 4.0, 0.5, 2.0, 2.0))


def shipped_spec(lithology: str, ratios: tuple):
    """The RockfallSpec (D = 1 m) of one :data:`SHIPPED` entry."""
    from ..scene.kinds.rockfall import RockfallSpec

    ratio, extent, depth, *base = ratios
    return RockfallSpec(lithology, 1.0, 1.0, bed_size_ratio=ratio, bed_extent_factor=extent, bed_depth_factor=depth,
                        bed_base_depth_factor=base[0] if base else 0.0,
                        bed_base_grain_factor=base[1] if len(base) > 1 else None)


def _install_shipped(key: str, work: Path, repo_root: Path | None) -> bool:
    """Copy the shipped bed of ``key`` into the work directory; False if none is shipped."""
    src = shipped_dir(repo_root) / f"{key}.npz"
    if not src.is_file():
        return False
    with np.load(src) as z:
        np.savez(work / "bed.npz", xyzr=np.array(z["xyzr"]))
    meta_src = src.with_suffix(".json")
    meta = json.loads(meta_src.read_text()) if meta_src.is_file() else {}
    meta["source"] = f"shipped: data/beds/{src.name}"
    (work / "bed.npz.json").write_text(json.dumps(meta, indent=2))
    return True


def ship_beds(lithologies, ratios=SHIPPED, cache_dir: Path | None = None, repo_root: Path | None = None,
              progress=None) -> list[Path]:
    """Write ``data/beds/<key>.npz`` (compressed) and ``.json`` for each lithology and ratio set,
    settling the beds that are not cached yet. Returns the files written."""
    from breakage_plugin import load_material

    out = shipped_dir(repo_root)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for lith in lithologies:
        for ratios_k in ratios:
            ratio, extent, depth, *base = ratios_k
            p = shipped_spec(lith, ratios_k).to_params(repo_root)
            ref = reference_bed(p["bed"])
            mat = load_material(lith).to_dict()
            path = ensure_bed(ref, mat, cache_dir, progress=progress, repo_root=repo_root, use_shipped=False)
            key = bed_key(ref, mat, repo_root)
            with np.load(path) as z:
                np.savez_compressed(out / f"{key}.npz", xyzr=np.array(z["xyzr"]))
            meta = json.loads(Path(str(path) + ".json").read_text())
            meta.update({"lithology": lith, "material": {k: mat[k] for k in MATERIAL_KEYS},
                         "ratios": {"bed_size_ratio": ratio, "bed_extent_factor": extent, "bed_depth_factor": depth,
                                    **({"bed_base_depth_factor": base[0],   # grain factor as resolved: 1 = one layer
                                        "bed_base_grain_factor": ref.get("base_d_m", ref["d_m"]) / ref["d_m"]}
                                       if base and base[0] else {})},
                         "units": "xyzr: x, y, z, radius in m (reference bed of 0.1 m spheres)"})
            (out / f"{key}.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
            written += [out / f"{key}.npz", out / f"{key}.json"]
    return written


def ensure_bed(bed: dict, material: dict, cache_dir: Path | None = None, yade_cmd: str = "yade",
               progress=None, repo_root: Path | None = None, env: dict | None = None,
               use_shipped: bool = True) -> Path:
    """Path of the cached ``bed.npz`` for these parameters, from data/beds or settled first if needed."""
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
            try:
                return _fill(work, final, target, key, bed, material, cache_dir, yade_cmd, progress, repo_root, env,
                             use_shipped)
            except BaseException as exc:   # a full disk, an interrupt: no temporary folder left in the cache
                if not isinstance(exc, RuntimeError):   # a failed settle keeps its log there (named in the error)
                    shutil.rmtree(work, ignore_errors=True)
                if isinstance(exc, OSError) and exc.filename is None:   # a full disk: say where
                    raise OSError(exc.errno, exc.strerror, str(work)) from None
                raise
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _fill(work: Path, final: Path, target: Path, key: str, bed: dict, material: dict, cache_dir: Path, yade_cmd,
          progress, repo_root, env, use_shipped: bool) -> Path:
    """Put the bed of ``key`` into the work directory (shipped, or settled by YADE) and rename it into place."""
    if use_shipped and _install_shipped(key, work, repo_root):
        if progress:
            progress(f"bed {key} from data/beds (shipped; cached in {cache_dir})")
        os.replace(work, final)
        return target
    (work / "bed_params.json").write_text(json.dumps({"bed": bed, "material": material}, indent=2))
    (work / "bed_settle.py").write_text(bed_settle_script(repo_root))
    if progress:
        progress(f"settling bed {key} (once; cached in {cache_dir})")
    t0 = time.time()
    res = launch(yade_command("bed_settle.py", 1, yade_cmd), work, work / "log.txt", env=env,
                 progress=progress)
    rc = res.exit_code
    if rc != 0 or not (work / "bed.npz").is_file():
        raise RuntimeError(f"bed settling failed (exit code {rc}); log {work / 'log.txt'}:\n"
                           f"{log_tail(work / 'log.txt')}")
    meta = json.loads((work / "bed.npz.json").read_text())
    meta["settle_wall_s"] = time.time() - t0
    (work / "bed.npz.json").write_text(json.dumps(meta, indent=2))
    os.replace(work, final)
    return target
