"""Sweep files: the TOML model of a parameter sweep, its validation, and its points.

A sweep file (docs/sweeps.md gives the format; data/sweeps/quick.toml is one) names the
scene kind, the lithologies, the grid (the kind's axes, ``scene.kind.SceneKind.axes``: for
the rockfall the block size D and height h of the paper's Table 4), the replicates with their
seeds, the fidelity settings shared by every point (any field of the kind's spec) and
optional per-point overrides. Its sections are read by ``sweep/sections.py``.

Every point (lithology x grid x seed) becomes one run directory whose name is
human-readable and ends in a short hash of all the spec's parameters
(``scene/identity.py``), so changed fidelity gives a new directory.

Bad files are refused with :class:`SweepFileError` (a ``ValueError``) giving
the file, the line and the key path at fault.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..core.nodes import check_length, require_readable_file
from ..run import engines
from ..scene import kind as kinds
from ..scene.identity import name_and_hash
from ..scene.specs import spec_class
from . import sections as sec
from .sections import MAX_POINTS, SweepFileError  # noqa: F401 (SweepFileError: the error of this module too)
from .toml_write import dumps_toml

#: default wall-time limit of one run (s)
DEFAULT_TIMEOUT_S = 3600.0


def spec_fields(kind: str) -> list[str]:
    """Names of the parameters a spec of ``kind`` accepts."""
    return [f.name for f in dataclasses.fields(spec_class(kind)) if f.init]


def _num(x: float) -> str:
    return f"{float(x):g}"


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

    def named(self, name: str | None = None) -> "SweepPoint":
        """This point with its parameter hash and run name (``scene.identity``; ``name`` instead of
        the run name when given); its spec is validated (ValueError naming the bad parameter)."""
        spec = self.make_spec().validate()
        engines.get(spec.engine)
        run, phash = name_and_hash(spec)
        return dataclasses.replace(self, name=name or run, params_hash=phash)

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


def parse_sweep(text: str, path=None, *, check_specs: bool = True, engine: str | None = None) -> Sweep:
    """Parse and validate sweep-file ``text`` (``path`` is for messages and ``grid_file``).

    With ``check_specs`` every point's spec is built and ``validate()``-d, and
    fidelity keys are checked against the spec's fields; a failure names the
    key of the sweep file that supplied the bad value. ``engine`` (``--engine``): every
    point's engine, unless the file's ``[fidelity]`` names another (refused).
    """
    ctx = sec.Context(path, text)
    doc = sec.load_toml(text, path)
    head, kind = sec.head(ctx, doc, path)
    external, gctx = sec.grid_file_values(ctx, doc, head, kind, path)
    origins = {}   # grid axis / "lithologies" -> the grid file's context (values from there)
    name, description = sec.name_and_description(ctx, head, path)
    liths = sec.lithologies(ctx, head, external, gctx, origins)
    timeout_s = sec.timeout(ctx, ("sweep", "timeout_s"), head["timeout_s"]) if "timeout_s" in head else DEFAULT_TIMEOUT_S
    grid = sec.grid(ctx, doc, kind, external, gctx, origins)
    seeds = sec.seeds(ctx, doc)
    n_points = len(liths) * math.prod(len(v) for v in grid.values()) * len(seeds)
    if n_points > MAX_POINTS:
        ctx.fail(("replicates",), f"lithologies x grid x seeds = {n_points:,} points, more than a sweep's "
                                  f"{MAX_POINTS:,} (the manifest is rewritten after every point): split the sweep")
    fidelity = doc.get("fidelity", {})
    if not isinstance(fidelity, dict):
        ctx.fail(("fidelity",), f"must be a table, got {fidelity!r}")
    reserved = {"lithology", "seed", *grid}
    allowed_fid = set(spec_fields(kind)) - reserved if check_specs else None
    sec.check_fidelity(ctx, ("fidelity",), fidelity, reserved, allowed_fid, kind)
    if engine is not None:
        if fidelity.get("engine", engine) != engine:
            ctx.fail(("fidelity", "engine"), f"is {fidelity['engine']!r}, but --engine asks for {engine!r}: give one")
        fidelity = {**fidelity, "engine": engine}
    overrides = sec.overrides(ctx, doc, liths, grid, seeds, reserved, allowed_fid, kind)
    sweep = Sweep(
        name=name, kind=kind, lithologies=liths, grid=grid, seeds=seeds,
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


def _matching_overrides(sweep: Sweep, point_like) -> list[int]:
    out = []
    vals = {"lithology": point_like.lithology, "seed": point_like.seed, **point_like.axes}
    for i, o in enumerate(sweep.overrides):
        if all(vals.get(k) == v for k, v in o["match"].items()):
            out.append(i)
    return out


def _point_settings(sweep: Sweep, proto: SweepPoint) -> tuple[dict, float | None, dict]:
    """(fidelity, timeout, fidelity key -> the sweep-file key that set it) of a point, overrides applied."""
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
    return fid, timeout, fid_src


def _fail_point(ctx, sweep: Sweep, exc: Exception, lith_i: int, ax: dict, seed_i: int, fid_src: dict):
    """SweepFileError of a point whose spec is invalid, at the key (of the sweep or grid file) that gave it."""
    keypath = _blame(str(exc), sweep, lith_i, ax, seed_i, fid_src)
    if keypath[0] == "grid" and len(keypath) > 1 and keypath[1] in sweep.origins:   # the value came from the grid file
        keypath, ctx = keypath[1:], sweep.origins[keypath[1]]
    elif keypath[:2] == ("sweep", "lithologies") and "lithologies" in sweep.origins:
        keypath, ctx = keypath[1:], sweep.origins["lithologies"]
    ctx.fail(keypath, f"invalid {sweep.kind} point (lithology={sweep.lithologies[lith_i]}, "
                      + ", ".join(f"{a}={_num(v)}" for a, v in ax.items())
                      + f", seed={sweep.seeds[seed_i]}): {exc}")


def _build_points(sweep: Sweep, ctx: sec.Context | None = None) -> list[SweepPoint]:
    """Every point (lithology x grid x seed, in that order), named; an invalid one fails at its key."""
    ctx = ctx or sec.Context(sweep.source_path, sweep.source_text)
    axes = kinds.get(sweep.kind).axes
    points, seen = [], set()
    for (lith_i, lith), combo, (seed_i, seed) in itertools.product(
            enumerate(sweep.lithologies), itertools.product(*(sweep.grid[a] for a in axes)), enumerate(sweep.seeds)):
        ax = dict(zip(axes, combo))
        fid, timeout, fid_src = _point_settings(sweep, SweepPoint(sweep.kind, lith, ax, seed, {}, sweep.timeout_s))
        try:
            point = SweepPoint(sweep.kind, lith, ax, seed, fid, timeout).named()
        except (ValueError, TypeError) as exc:
            _fail_point(ctx, sweep, exc, lith_i, ax, seed_i, fid_src)
        if point.name in seen:  # cannot happen with distinct grid values; guard anyway
            ctx.fail(("grid",), f"two points share the run name {point.name}")
        seen.add(point.name)
        points.append(point)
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


def load_sweep(path, *, check_specs: bool = True, engine: str | None = None) -> Sweep:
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
    return parse_sweep(text, path=p, check_specs=check_specs, engine=engine)


def sweep_from_dict(d: dict, *, name: str | None = None) -> Sweep:
    """Build a validated sweep from a dict of the same shape as the TOML file."""
    return parse_sweep(dumps_toml(d), path=f"<{name or d.get('sweep', {}).get('name', 'sweep')}>")
