"""The sections of a sweep file, each read and checked by its own function (``sweepfile.parse_sweep``).

Every check fails with :class:`SweepFileError`, naming the file, the line and the key path at
fault (``Context.fail``); values read from a ``grid_file`` are blamed on that file's lines.
"""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

from breakage_plugin.materials import known_materials

from ..core.nodes import require_readable_file
from ..core.toml_locate import format_path, locate
from ..scene import kind as kinds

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


class Context:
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


def timeout(ctx, keypath, v):
    if not _is_number(v) or not math.isfinite(float(v)) or float(v) <= 0:
        ctx.fail(keypath, f"must be a positive number of seconds, got {v!r}")
    return float(v)


def _read_grid_file(ctx, base_dir: Path, rel: str, kind: str) -> tuple[dict, "Context"]:
    """The grid file's table and a :class:`Context` that blames its own lines; only ``lithologies``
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
    gctx = Context(p, text)
    doc = load_toml(text, p)
    allowed = {"lithologies", *kinds.get(kind).axes}
    for k, v in doc.items():
        if k not in allowed:
            gctx.fail((k,), f"unknown key in a {kind} grid file; allowed: {', '.join(sorted(allowed))}")
    return doc, gctx


def load_toml(text: str, path) -> dict:
    """The TOML document ``text``; SweepFileError naming the file (and line) when it is not TOML
    or nests tables and arrays deeper than Python's parser can follow."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"at line (\d+)", str(exc))
        raise SweepFileError(f"not valid TOML: {exc}", path=path, line=int(m.group(1)) if m else None) from None
    except RecursionError:
        raise SweepFileError("not readable: arrays or tables nested too deeply", path=path) from None


def head(ctx, doc: dict, path) -> tuple[dict, str]:
    """The [sweep] table and its scene kind (after the sections are checked)."""
    for k in doc:
        if k not in _SECTIONS:
            ctx.fail((k,), f"unknown section; allowed: {', '.join(sorted(_SECTIONS))}")
    if "sweep" not in doc:
        raise SweepFileError("missing the [sweep] table (scene, lithologies)", path=path, line=1)
    head = doc["sweep"]
    _check_keys(ctx, ("sweep",), head, _SWEEP_KEYS, "[sweep]")
    kind = head.get("scene")
    if kind is None:
        ctx.fail(("sweep",), "missing key 'scene' (one of: " + ", ".join(kinds.names()) + ")")
    if not isinstance(kind, str) or kind not in kinds.names():
        ctx.fail(("sweep", "scene"), f"unknown scene {kind!r}; known: {', '.join(kinds.names())}")
    return head, kind


def grid_file_values(ctx, doc: dict, head: dict, kind: str, path) -> tuple[dict, "Context"]:
    """The grid file's values and context (none: ``{}`` and the sweep file's); a key given both
    there and in the sweep file is refused, never overridden."""
    if "grid_file" not in head:
        return {}, ctx
    if not isinstance(head["grid_file"], str):
        ctx.fail(("sweep", "grid_file"), f"must be a path string, got {head['grid_file']!r}")
    base_dir = Path(path).resolve().parent if path else Path.cwd()
    external, gctx = _read_grid_file(ctx, base_dir, head["grid_file"], kind)
    gtab = doc.get("grid", {})
    for k in external:
        here = ("sweep", "lithologies") if k == "lithologies" else ("grid", k)
        if k in (head if k == "lithologies" else (gtab if isinstance(gtab, dict) else {})):
            ctx.fail(here, f"is also given by grid_file {str(gctx.path)!r} (line "
                           f"{locate(gctx.text, (k,))}); give it in one place")
    return external, gctx


def name_and_description(ctx, head: dict, path) -> tuple[str, str]:
    name = head.get("name", Path(path).stem if path else "sweep")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0"):
        ctx.fail(("sweep", "name"), f"must be a non-empty string without slashes, got {name!r}")
    description = head.get("description", "")
    if not isinstance(description, str):
        ctx.fail(("sweep", "description"), f"must be a string, got {description!r}")
    return name, description


def lithologies(ctx, head: dict, external: dict, gctx, origins: dict) -> list:
    if "lithologies" in head:
        liths, lkey, lctx = head["lithologies"], ("sweep", "lithologies"), ctx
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
    return list(liths)


def grid(ctx, doc: dict, kind: str, external: dict, gctx, origins: dict) -> dict:
    k = kinds.get(kind)
    gtab = doc.get("grid", {})
    _check_keys(ctx, ("grid",), gtab, set(k.axes), f"[grid] of a {kind} sweep")
    grid = {}
    for a in k.axes:
        if a in gtab:
            v, key, actx = gtab[a], ("grid", a), ctx
        elif a in external:
            v, key, actx = external[a], (a,), gctx
            origins[a] = gctx
        else:
            ctx.fail(("grid",), f"missing grid axis {a!r} (a {kind} sweep needs {', '.join(k.axes)})")
        grid[a] = _positive_list(actx, key, v, allow_zero=a in k.zero_axes)   # a height may be 0
    return grid


def seeds(ctx, doc: dict) -> list:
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
        return list(seeds)
    count = rtab.get("count", 1)
    first = rtab.get("first_seed", 1)
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        ctx.fail(("replicates", "count"), f"must be an integer >= 1, got {count!r}")
    if count > MAX_POINTS:
        ctx.fail(("replicates", "count"), f"must be at most {MAX_POINTS:,} (a sweep's most points: every "
                                          f"point is a run and a manifest row), got {count!r}")
    if not isinstance(first, int) or isinstance(first, bool) or first < 0:
        ctx.fail(("replicates", "first_seed"), f"must be an integer >= 0, got {first!r}")
    return list(range(first, first + count))


def overrides(ctx, doc: dict, liths: list, grid: dict, seeds: list, reserved: set, allowed_fid, kind: str) -> list:
    raw = doc.get("override", [])
    if not isinstance(raw, list):
        ctx.fail(("override",), "must be an array of tables: write [[override]]")
    axes = tuple(grid)
    match_keys = {"lithology", "seed", *axes}
    out = []
    for i, o in enumerate(raw):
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
            entry["timeout_s"] = timeout(ctx, kp + ("timeout_s",), o["timeout_s"])
        if "fidelity" in o:
            check_fidelity(ctx, kp + ("fidelity",), o["fidelity"], reserved, allowed_fid, kind)
            entry["fidelity"] = dict(o["fidelity"])
        if len(entry) == 1:
            ctx.fail(kp, "sets nothing: give 'timeout_s' and/or a 'fidelity' table")
        out.append(entry)
    return out


def check_fidelity(ctx, keypath, tab, reserved, allowed, kind):
    if not isinstance(tab, dict):
        ctx.fail(keypath, f"must be a table, got {tab!r}")
    for k in tab:
        if k in reserved:
            where = "[grid]" if k not in ("lithology", "seed") else ("[sweep] lithologies" if k == "lithology" else "[replicates]")
            ctx.fail(tuple(keypath) + (k,), f"is set by {where}, not by fidelity")
        if allowed is not None and k not in allowed:
            ctx.fail(tuple(keypath) + (k,), f"is not a setting of the {kind} scene; allowed: {', '.join(sorted(allowed))}")
