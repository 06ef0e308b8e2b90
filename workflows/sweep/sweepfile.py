"""Sweep files: the TOML model of a parameter sweep, its validation, and its points.

A sweep file names the scene kind, the lithologies, the grid (block size D and
height h for ``rockfall``, as in the paper's Table 4; particle size and impact
velocity for ``drop-weight``), the replicates with their seeds, the fidelity
settings shared by every point, and optional per-point overrides::

    [sweep]
    name = "quick"                 # optional, default: the file's stem
    scene = "rockfall"             # or "drop-weight"
    lithologies = ["limestone", "hs_sandstone"]
    timeout_s = 900                # wall-time limit of one run (default 3600)
    # grid_file = "../paper_grid.toml"  # take lithologies / grid axes from there

    [grid]
    block_size_m = [0.25, 0.5]
    height_m = [2.0, 10.0, 25.0]

    [replicates]
    seeds = [1, 2]                 # or: count = 3, first_seed = 1

    [fidelity]                     # any field of the scene spec (workflows.scene.specs)
    # bed_size_ratio = 10.0

    [[override]]                   # optional; points matching `match` get these settings
    match = { lithology = "limestone", height_m = 25.0, seed = 2 }
    timeout_s = 1
    # fidelity = { ... }

Every point (lithology x grid x seed) becomes one run directory whose name is
human-readable and ends in a short hash of all the spec's parameters
(defaults included), so changed fidelity gives a new directory
(``rockfall_limestone_D0.5_h10_s1_3fa9c2d1``). This is signac's rule: a run's
identity is the hash of its sorted parameters.

Bad files are refused with :class:`SweepFileError` (a ``ValueError``) giving
the file, the line and the key path at fault.
"""
from __future__ import annotations

import dataclasses
import hashlib
import inspect
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from breakage_plugin.materials import known_materials

from ..core.nodes import check_length, require_readable_file
from ..core.toml_locate import format_path, locate
from ..scene.specs import DropWeightSpec, RockfallSpec

#: scene kind -> its two grid axes (spec field names)
SCENE_AXES = {
    "rockfall": ("block_size_m", "height_m"),
    "drop-weight": ("particle_size_m", "velocity_m_per_s"),
}
#: scene kind -> the run-name prefix
NAME_PREFIX = {"rockfall": "rockfall", "drop-weight": "dropweight"}
#: grid axis -> its letter in run names
AXIS_LETTER = {"block_size_m": "D", "height_m": "h", "particle_size_m": "d", "velocity_m_per_s": "v"}
#: default wall-time limit of one run (s)
DEFAULT_TIMEOUT_S = 3600.0
#: length of the parameter hash in run names (hex digits)
HASH_LEN = 8
#: most points a sweep may have: the manifest (4 MB at 10,000 points) is rewritten after every
#: finished point, 0.5 s each here, and planning 10,000 points takes 5 s; 1e5 points would spend
#: 14 h writing manifests (and 1e8, [replicates] count = 100000000, ran out of memory)
MAX_POINTS = 10_000

_SECTIONS = {"sweep", "grid", "replicates", "fidelity", "override"}
_SWEEP_KEYS = {"name", "scene", "lithologies", "timeout_s", "grid_file", "description"}
_REPLICATE_KEYS = {"seeds", "count", "first_seed"}
_OVERRIDE_KEYS = {"match", "timeout_s", "fidelity"}


class SweepFileError(ValueError):
    """A sweep file that cannot be run: names the file, line and key at fault."""

    def __init__(self, message: str, *, path=None, key=None, line=None):
        self.path = str(path) if path is not None else "<sweep>"
        self.key = key
        self.line = line
        where = self.path + (f":{line}" if line else "")
        keytxt = f" key {key!r}:" if key else ""
        super().__init__(f"{where}:{keytxt} {message}")


def spec_class(kind: str):
    """The spec class of a scene kind (``workflows.scene.specs``)."""
    return {"rockfall": RockfallSpec, "drop-weight": DropWeightSpec}[kind]


def spec_fields(kind: str) -> list[str]:
    """Names of the parameters a spec of ``kind`` accepts."""
    cls = spec_class(kind)
    if dataclasses.is_dataclass(cls):
        return [f.name for f in dataclasses.fields(cls) if f.init]
    return [p for p in inspect.signature(cls).parameters if p != "self"]


def _canonical(obj):
    """JSON-ready, order-independent form for hashing (numbers as floats, tuples as lists)."""
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (int, float)):
        return float(obj)
    if dataclasses.is_dataclass(obj):
        return _canonical(dataclasses.asdict(obj))
    if hasattr(obj, "item"):  # numpy scalar
        return _canonical(obj.item())
    return str(obj)


def spec_identity(kind: str, spec) -> dict:
    """Every input parameter of a spec (defaults included), the basis of its hash."""
    if dataclasses.is_dataclass(spec):
        params = dataclasses.asdict(spec)
    else:
        params = spec.to_params()
    return {"scene": kind, "params": _canonical(params)}


def params_hash(identity: dict) -> str:
    """Short sha256 of the canonical JSON of ``identity``."""
    blob = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:HASH_LEN]


def _num(x: float) -> str:
    return f"{float(x):g}"


def run_name(kind: str, lithology: str, axes: dict, seed: int, phash: str) -> str:
    """``rockfall_limestone_D1_h10_s1_<hash>`` (drop-weight: ``dropweight_..._d0.02_v2.5_...``)."""
    bits = [NAME_PREFIX[kind], lithology]
    bits += [AXIS_LETTER[a] + _num(axes[a]) for a in SCENE_AXES[kind]]
    bits += [f"s{int(seed)}", phash]
    return "_".join(bits)


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: a spec plus where and how long it may run."""

    kind: str
    lithology: str
    axes: dict  # grid axis name -> value
    seed: int
    fidelity: dict  # spec fields beyond lithology, axes and seed
    timeout_s: float | None
    name: str = ""
    params_hash: str = ""
    #: hooks installed in the point's scene.py (``scene.scriptgen.scene_script``), each
    #: {"module", "config_file", "config"}; not part of the spec nor of its hash
    monitors: tuple = ()

    def spec_kwargs(self) -> dict:
        return dict(lithology=self.lithology, **self.axes, seed=self.seed, **self.fidelity)

    def make_spec(self):
        """The scene spec object (``workflows.scene.specs``) of this point."""
        return spec_class(self.kind)(**self.spec_kwargs())

    def to_dict(self) -> dict:
        """JSON-ready description (used as the task sent to executors)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "lithology": self.lithology,
            "axes": dict(self.axes),
            "seed": self.seed,
            "fidelity": dict(self.fidelity),
            "timeout_s": self.timeout_s,
            "params_hash": self.params_hash,
            **({"monitors": [dict(m) for m in self.monitors]} if self.monitors else {}),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "SweepPoint":
        return cls(
            kind=d["kind"], lithology=d["lithology"], axes=dict(d["axes"]), seed=int(d["seed"]),
            fidelity=dict(d.get("fidelity", {})), timeout_s=d.get("timeout_s"),
            name=d.get("name", ""), params_hash=d.get("params_hash", ""),
            monitors=tuple(dict(m) for m in d.get("monitors", ())),
        )


@dataclass
class Sweep:
    """A validated sweep file."""

    name: str
    kind: str
    lithologies: list[str]
    grid: dict  # axis -> list of floats
    seeds: list[int]
    fidelity: dict = field(default_factory=dict)
    timeout_s: float | None = DEFAULT_TIMEOUT_S
    overrides: list = field(default_factory=list)  # [{"match": {...}, "timeout_s": .., "fidelity": {...}}]
    description: str = ""
    source_path: str | None = None
    source_text: str = ""
    #: where values did not come from the sweep file: grid axis or "lithologies" -> the grid file's
    #: context (errors in them name that file and line)
    origins: dict = field(default_factory=dict, repr=False, compare=False)
    _points: list | None = field(default=None, repr=False, compare=False)

    def points(self) -> list[SweepPoint]:
        """All points, in file order (lithology, then the grid axes, then seed), each named."""
        if self._points is None:
            self._points = _build_points(self)
        return list(self._points)

    def to_dict(self) -> dict:
        return {
            "name": self.name, "scene": self.kind, "lithologies": list(self.lithologies),
            "grid": {k: list(v) for k, v in self.grid.items()}, "seeds": list(self.seeds),
            "fidelity": dict(self.fidelity), "timeout_s": self.timeout_s,
            "overrides": [dict(o) for o in self.overrides], "description": self.description,
            "source_path": self.source_path,
        }


# ----------------------------------------------------------------------------- parsing


class _Ctx:
    """Raises SweepFileError with the line of a key path."""

    def __init__(self, path, text):
        self.path = path
        self.text = text

    def fail(self, keypath, message):
        keypath = tuple(keypath)
        line = locate(self.text, keypath) if keypath else None
        raise SweepFileError(message, path=self.path, key=format_path(keypath) or None, line=line)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _positive_list(ctx, keypath, v, *, allow_zero=False) -> list[float]:
    if _is_number(v):
        v = [v]
    if not isinstance(v, list) or not v:
        ctx.fail(keypath, f"must be a non-empty list of numbers, got {v!r}")
    out = []
    for i, x in enumerate(v):
        if not _is_number(x) or not math.isfinite(float(x)) or float(x) < 0 or (float(x) == 0 and not allow_zero):
            need = ">= 0" if allow_zero else "> 0"
            ctx.fail(tuple(keypath) + (i,), f"must be a finite number {need}, got {x!r}")
        out.append(float(x))
    seen = set()
    for x in out:   # one pass (a count per value was quadratic: 20,000 equal values took minutes)
        if x in seen:
            ctx.fail(keypath, f"has the value {x:g} twice")
        seen.add(x)
    return out


def _check_keys(ctx, keypath, table, allowed, what):
    if not isinstance(table, dict):
        ctx.fail(keypath, f"must be a table, got {table!r}")
    for k in table:
        if k not in allowed:
            ctx.fail(tuple(keypath) + (k,), f"unknown key in {what}; allowed: {', '.join(sorted(allowed))}")


def _timeout(ctx, keypath, v):
    if not _is_number(v) or not math.isfinite(float(v)) or float(v) <= 0:
        ctx.fail(keypath, f"must be a positive number of seconds, got {v!r}")
    return float(v)


def _read_grid_file(ctx, base_dir: Path, rel: str, kind: str) -> tuple[dict, "_Ctx"]:
    """The grid file's table and a :class:`_Ctx` that blames its own lines; only ``lithologies``
    and the scene's grid axes may be in it."""
    p = (base_dir / rel) if not Path(rel).is_absolute() else Path(rel)
    key = ("sweep", "grid_file")
    if p.is_dir():
        ctx.fail(key, f"{p} is a directory, not a grid file")
    try:
        require_readable_file(p, "grid file", "grid")   # a FIFO would block the read for ever
    except ValueError as exc:
        if p.exists() or p.is_symlink():
            ctx.fail(key, str(exc))
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        ctx.fail(key, f"file not found: {p}")
    except UnicodeDecodeError as exc:
        ctx.fail(key, f"{p} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start}): "
                      "a binary file?")
    except OSError as exc:
        ctx.fail(key, f"{p} cannot be read: {exc.strerror}")
    gctx = _Ctx(p, text)
    doc = _toml(text, p)
    allowed = {"lithologies", *SCENE_AXES[kind]}
    for k, v in doc.items():
        if k not in allowed:
            gctx.fail((k,), f"unknown key in a {kind} grid file; allowed: {', '.join(sorted(allowed))}")
    return doc, gctx


def _toml(text: str, path) -> dict:
    """The TOML document ``text``; SweepFileError naming the file (and line) when it is not TOML
    or nests tables and arrays deeper than Python's parser can follow."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"at line (\d+)", str(exc))
        raise SweepFileError(f"not valid TOML: {exc}", path=path, line=int(m.group(1)) if m else None) from None
    except RecursionError:
        raise SweepFileError("not readable: arrays or tables nested too deeply", path=path) from None


def parse_sweep(text: str, path=None, *, check_specs: bool = True) -> Sweep:
    """Parse and validate sweep-file ``text`` (``path`` is for messages and ``grid_file``).

    With ``check_specs`` every point's spec is built and ``validate()``-d, and
    fidelity keys are checked against the spec's fields; a failure names the
    key of the sweep file that supplied the bad value.
    """
    ctx = _Ctx(path, text)
    doc = _toml(text, path)

    for k in doc:
        if k not in _SECTIONS:
            ctx.fail((k,), f"unknown section; allowed: {', '.join(sorted(_SECTIONS))}")
    if "sweep" not in doc:
        raise SweepFileError("missing the [sweep] table (scene, lithologies)", path=path, line=1)
    head = doc["sweep"]
    _check_keys(ctx, ("sweep",), head, _SWEEP_KEYS, "[sweep]")

    kind = head.get("scene")
    if kind is None:
        ctx.fail(("sweep",), "missing key 'scene' (one of: " + ", ".join(SCENE_AXES) + ")")
    if kind not in SCENE_AXES:
        ctx.fail(("sweep", "scene"), f"unknown scene {kind!r}; known: {', '.join(SCENE_AXES)}")
    axes = SCENE_AXES[kind]

    base_dir = Path(path).resolve().parent if path else Path.cwd()
    external, gctx = {}, ctx
    if "grid_file" in head:
        if not isinstance(head["grid_file"], str):
            ctx.fail(("sweep", "grid_file"), f"must be a path string, got {head['grid_file']!r}")
        external, gctx = _read_grid_file(ctx, base_dir, head["grid_file"], kind)
        gtab0 = doc.get("grid", {})
        for k in external:   # one value per key: a key in both places is refused, never overridden
            here = ("sweep", "lithologies") if k == "lithologies" else ("grid", k)
            if k in (head if k == "lithologies" else (gtab0 if isinstance(gtab0, dict) else {})):
                ctx.fail(here, f"is also given by grid_file {str(gctx.path)!r} (line "
                               f"{locate(gctx.text, (k,))}); give it in one place")
    origins = {}   # grid axis / "lithologies" -> the grid file's context (values from there)

    name = head.get("name", Path(path).stem if path else "sweep")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0"):
        ctx.fail(("sweep", "name"), f"must be a non-empty string without slashes, got {name!r}")
    description = head.get("description", "")
    if not isinstance(description, str):
        ctx.fail(("sweep", "description"), f"must be a string, got {description!r}")

    # lithologies
    if "lithologies" in head:
        liths, lkey = head["lithologies"], ("sweep", "lithologies")
        lctx = ctx
    elif "lithologies" in external:
        liths, lkey, lctx = external["lithologies"], ("lithologies",), gctx
        origins["lithologies"] = gctx
    else:
        ctx.fail(("sweep",), "missing key 'lithologies' (a list of names from data/materials.toml)")
    if isinstance(liths, str):
        liths = [liths]
    if not isinstance(liths, list) or not liths:
        lctx.fail(lkey, f"must be a non-empty list of lithology names, got {liths!r}")
    known = known_materials("rock")
    for i, lith in enumerate(liths):
        if lith not in known:
            lctx.fail(lkey + (i,), f"unknown lithology {lith!r}; known: {', '.join(known)}")
    if len(set(liths)) != len(liths):
        lctx.fail(lkey, "lists a lithology twice")

    timeout_s = DEFAULT_TIMEOUT_S
    if "timeout_s" in head:
        timeout_s = _timeout(ctx, ("sweep", "timeout_s"), head["timeout_s"])

    # grid
    gtab = doc.get("grid", {})
    _check_keys(ctx, ("grid",), gtab, set(axes), f"[grid] of a {kind} sweep")
    grid = {}
    for a in axes:
        if a in gtab:
            v, key, actx = gtab[a], ("grid", a), ctx
        elif a in external:
            v, key, actx = external[a], (a,), gctx
            origins[a] = gctx
        else:
            ctx.fail(("grid",), f"missing grid axis {a!r} (a {kind} sweep needs {', '.join(axes)})")
        # heights may be 0 (a block set on the bed); sizes and velocities must be > 0
        grid[a] = _positive_list(actx, key, v, allow_zero=(a == "height_m"))

    # replicates
    rtab = doc.get("replicates", {"count": 1})
    _check_keys(ctx, ("replicates",), rtab, _REPLICATE_KEYS, "[replicates]")
    if "seeds" in rtab and ("count" in rtab or "first_seed" in rtab):
        ctx.fail(("replicates", "seeds"), "give either 'seeds' or 'count' (with 'first_seed'), not both")
    if "seeds" in rtab:
        seeds = rtab["seeds"]
        if not isinstance(seeds, list) or not seeds:
            ctx.fail(("replicates", "seeds"), f"must be a non-empty list of integers, got {seeds!r}")
        for i, s in enumerate(seeds):
            if not isinstance(s, int) or isinstance(s, bool) or s < 0:
                ctx.fail(("replicates", "seeds", i), f"must be an integer >= 0, got {s!r}")
        if len(set(seeds)) != len(seeds):
            ctx.fail(("replicates", "seeds"), "lists a seed twice (replicates need distinct seeds)")
    else:
        count = rtab.get("count", 1)
        first = rtab.get("first_seed", 1)
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            ctx.fail(("replicates", "count"), f"must be an integer >= 1, got {count!r}")
        if count > MAX_POINTS:
            ctx.fail(("replicates", "count"), f"must be at most {MAX_POINTS:,} (a sweep's most points: every "
                                              f"point is a run and a manifest row), got {count!r}")
        if not isinstance(first, int) or isinstance(first, bool) or first < 0:
            ctx.fail(("replicates", "first_seed"), f"must be an integer >= 0, got {first!r}")
        seeds = list(range(first, first + count))

    n_points = len(liths) * math.prod(len(grid[a]) for a in axes) * len(seeds)
    if n_points > MAX_POINTS:
        ctx.fail(("replicates",), f"lithologies x grid x seeds = {n_points:,} points, more than a sweep's "
                                  f"{MAX_POINTS:,} (the manifest is rewritten after every point): split the sweep")

    # fidelity
    fidelity = doc.get("fidelity", {})
    if not isinstance(fidelity, dict):
        ctx.fail(("fidelity",), f"must be a table, got {fidelity!r}")
    reserved = {"lithology", "seed", *axes}
    allowed_fid = None
    if check_specs:
        allowed_fid = set(spec_fields(kind)) - reserved
    _check_fidelity(ctx, ("fidelity",), fidelity, reserved, allowed_fid, kind)

    # overrides
    overrides_raw = doc.get("override", [])
    if not isinstance(overrides_raw, list):
        ctx.fail(("override",), "must be an array of tables: write [[override]]")
    overrides = []
    match_keys = {"lithology", "seed", *axes}
    for i, o in enumerate(overrides_raw):
        kp = ("override", i)
        _check_keys(ctx, kp, o, _OVERRIDE_KEYS, "[[override]]")
        match = o.get("match")
        if not isinstance(match, dict) or not match:
            ctx.fail(kp + ("match",), "missing or empty 'match' table (e.g. match = { lithology = \"limestone\", seed = 1 })")
        for mk, mv in match.items():
            if mk not in match_keys:
                ctx.fail(kp + ("match", mk), f"cannot match on this key; allowed: {', '.join(sorted(match_keys))}")
            if mk == "lithology" and mv not in liths:
                ctx.fail(kp + ("match", mk), f"lithology {mv!r} is not in this sweep ({', '.join(liths)})")
            if mk == "seed" and mv not in seeds:
                ctx.fail(kp + ("match", mk), f"seed {mv!r} is not in this sweep ({seeds})")
            if mk in axes and (not _is_number(mv) or float(mv) not in grid[mk]):
                ctx.fail(kp + ("match", mk), f"{mv!r} is not a value of grid axis {mk} ({grid[mk]})")
        entry = {"match": {k: (float(v) if k in axes else v) for k, v in match.items()}}
        if "timeout_s" in o:
            entry["timeout_s"] = _timeout(ctx, kp + ("timeout_s",), o["timeout_s"])
        if "fidelity" in o:
            _check_fidelity(ctx, kp + ("fidelity",), o["fidelity"], reserved, allowed_fid, kind)
            entry["fidelity"] = dict(o["fidelity"])
        if len(entry) == 1:
            ctx.fail(kp, "sets nothing: give 'timeout_s' and/or a 'fidelity' table")
        overrides.append(entry)

    sweep = Sweep(
        name=name, kind=kind, lithologies=list(liths), grid=grid, seeds=list(seeds),
        fidelity=dict(fidelity), timeout_s=timeout_s, overrides=overrides,
        description=description, source_path=str(path) if path else None, source_text=text, origins=origins,
    )
    if check_specs:
        sweep._points = _build_points(sweep, ctx)
        used = set()
        for p in sweep._points:
            used.update(_matching_overrides(sweep, p))
        for i in range(len(overrides)):
            if i not in used:
                ctx.fail(("override", i, "match"), "matches no point of the sweep")
    return sweep


def _check_fidelity(ctx, keypath, tab, reserved, allowed, kind):
    if not isinstance(tab, dict):
        ctx.fail(keypath, f"must be a table, got {tab!r}")
    for k in tab:
        if k in reserved:
            where = "[grid]" if k not in ("lithology", "seed") else ("[sweep] lithologies" if k == "lithology" else "[replicates]")
            ctx.fail(tuple(keypath) + (k,), f"is set by {where}, not by fidelity")
        if allowed is not None and k not in allowed:
            ctx.fail(tuple(keypath) + (k,), f"is not a setting of the {kind} scene; allowed: {', '.join(sorted(allowed))}")


def _matching_overrides(sweep: Sweep, point_like) -> list[int]:
    out = []
    vals = {"lithology": point_like.lithology, "seed": point_like.seed, **point_like.axes}
    for i, o in enumerate(sweep.overrides):
        if all(vals.get(k) == v for k, v in o["match"].items()):
            out.append(i)
    return out


def _build_points(sweep: Sweep, ctx: _Ctx | None = None) -> list[SweepPoint]:
    ctx = ctx or _Ctx(sweep.source_path, sweep.source_text)
    axes = SCENE_AXES[sweep.kind]
    points = []
    seen = {}
    for lith_i, lith in enumerate(sweep.lithologies):
        for combo in itertools.product(*(sweep.grid[a] for a in axes)):
            for seed_i, seed in enumerate(sweep.seeds):
                ax = dict(zip(axes, combo))
                proto = SweepPoint(sweep.kind, lith, ax, seed, {}, sweep.timeout_s)
                fid = dict(sweep.fidelity)
                timeout = sweep.timeout_s
                fid_src = {k: ("fidelity", k) for k in fid}
                for oi in _matching_overrides(sweep, proto):
                    o = sweep.overrides[oi]
                    if "timeout_s" in o:
                        timeout = o["timeout_s"]
                    for k, v in o.get("fidelity", {}).items():
                        fid[k] = v
                        fid_src[k] = ("override", oi, "fidelity", k)
                point = SweepPoint(sweep.kind, lith, ax, seed, fid, timeout)
                try:
                    spec = point.make_spec()
                    if hasattr(spec, "validate"):
                        spec.validate()
                except (ValueError, TypeError) as exc:
                    keypath = _blame(str(exc), sweep, lith_i, ax, seed_i, fid_src)
                    if keypath[0] == "grid" and len(keypath) > 1 and keypath[1] in sweep.origins:   # the value came from the grid file
                        keypath, blame_ctx = keypath[1:], sweep.origins[keypath[1]]
                    elif keypath[:2] == ("sweep", "lithologies") and "lithologies" in sweep.origins:
                        keypath, blame_ctx = keypath[1:], sweep.origins["lithologies"]
                    else:
                        blame_ctx = ctx
                    blame_ctx.fail(keypath, f"invalid {sweep.kind} point (lithology={lith}, "
                             + ", ".join(f"{a}={_num(v)}" for a, v in ax.items())
                             + f", seed={seed}): {exc}")
                phash = params_hash(spec_identity(sweep.kind, spec))
                name = run_name(sweep.kind, lith, ax, seed, phash)
                if name in seen:  # cannot happen with distinct grid values; guard anyway
                    ctx.fail(("grid",), f"two points share the run name {name}")
                seen[name] = True
                points.append(dataclasses.replace(point, name=name, params_hash=phash))
    return points


def _blame(message: str, sweep: Sweep, lith_i: int, ax: dict, seed_i: int, fid_src: dict) -> tuple:
    """The sweep-file key that supplied the parameter named in a spec's error message."""
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", message))
    for k, src in fid_src.items():
        if k in words:
            return src
    for a, v in ax.items():
        if a in words:
            return ("grid", a, sweep.grid[a].index(v))
    if "seed" in words:
        return ("replicates", "seeds", seed_i)
    if "lithology" in words:
        return ("sweep", "lithologies", lith_i)
    return ("sweep",)


def load_sweep(path, *, check_specs: bool = True) -> Sweep:
    """Read and validate a sweep file (see :func:`parse_sweep`)."""
    p = Path(path)
    check_length(p, "SWEEP_FILE")
    if p.is_dir():
        raise ValueError(f"SWEEP_FILE {str(p)!r} is a directory, not a sweep file")
    if p.exists() or p.is_symlink():
        require_readable_file(p, "SWEEP_FILE", "sweep")   # a FIFO, a device, a broken link: one line
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ValueError(f"SWEEP_FILE: no such file {str(p)!r}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"SWEEP_FILE {str(p)!r} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start}): a binary file?") from None
    except OSError as exc:
        raise ValueError(f"SWEEP_FILE {str(p)!r} cannot be read: {exc.strerror}") from None
    return parse_sweep(text, path=p, check_specs=check_specs)


def sweep_from_dict(d: dict, *, name: str | None = None) -> Sweep:
    """Build a validated sweep from a dict of the same shape as the TOML file."""
    return parse_sweep(dumps_toml(d), path=f"<{name or d.get('sweep', {}).get('name', 'sweep')}>")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"cannot write {v!r} to TOML")


def dumps_toml(d: dict) -> str:
    """A small TOML writer for sweep-shaped dicts (tables of scalars/lists, [[override]])."""
    lines = []
    for section in ("sweep", "grid", "replicates", "fidelity"):
        if section in d:
            lines.append(f"[{section}]")
            for k, v in d[section].items():
                lines.append(f"{k} = {_toml_value(v)}")
            lines.append("")
    for o in d.get("override", []):
        lines.append("[[override]]")
        for k, v in o.items():
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)
