"""``rockfrag run``: run one scene (of a scene kind, workflows/scene/kinds/) into a run directory.

    rockfrag run drop-weight --lithology limestone --particle-size 0.02 --velocity 2.5 --seed 1 --out DIR
    rockfrag run rockfall --lithology limestone --block-size 1.0 --height 10 --seed 1 --out DIR
    rockfrag run --scene FILE.toml --out DIR

Each scene kind is a sub-command with its own options. Breakage is on in them (``--no-breakage`` for
the elastic checks); a ``--scene`` file says itself (``breakage_enabled``, default off).
Any other spec field can be set with ``--set name=value`` (repeatable; the value is read
as TOML, e.g. ``--set bed_far_field='"fixed"'`` or ``--set timestep_safety=0.2``).
A run is killed after ``--timeout S`` seconds of wall time; without it, after three times the
upper wall time projected from the scene's bodies and steps (at least 10 min;
workflows/scene/bounds.py, docs/scenes.md "Bounds"); ``--timeout none`` sets no limit.
Exit code 0 for a completed (or skipped) run, 1 for a failed one, 2 for bad input.
"""
from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

from ..core.numbers import is_decimal_text, parse_float
from .argtypes import decimal, integer
from .command import command_parser


def _common(p: argparse.ArgumentParser, top: bool) -> None:
    d = (lambda v: v) if top else (lambda v: argparse.SUPPRESS)
    p.add_argument("--out", metavar="DIR", default=d(None), help="run directory (created if needed)")
    p.add_argument("--force", action="store_true", default=d(False), help="re-run even if DIR holds a completed run")
    p.add_argument("--timeout", metavar="S", default=d(None),
                   help="kill YADE after S seconds of wall time (default: 3x the projected cost, at least 600 s; "
                        "'none': no limit)")
    p.add_argument("--threads", type=integer, default=d(1), help="YADE threads (-j), default 1")
    p.add_argument("--bed-cache", metavar="DIR", default=d(None), help="settled-bed cache (default ~/.cache/rockfrag/beds)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", default=d([]), dest="overrides",
                   help="set any other spec field (value parsed as TOML)")
    p.add_argument("--quiet", action="store_true", default=d(False), help="no progress lines")
    p.add_argument("--no-figures", action="store_true", default=d(False),
                   help="no pictures (figures/initial.png, final.png) of the completed run")
    p.add_argument("--engine", default=d(None), metavar="NAME",
                   help="the engine that runs the scene (workflows/run/engines.py; default: the spec's, yade)")


def _breakage_switch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-breakage", action="store_false", dest="breakage", default=True,
                   help="no breakage (elastic run); breakage is on by default")


def add_parser(subparsers) -> None:
    from ..scene import kind as kinds

    p = command_parser(subparsers, "run", __doc__, main, "run one scene (of a registered scene kind) into a run directory")
    p.add_argument("--scene", metavar="FILE", dest="scene_file", help="TOML scene file (instead of a sub-command)")
    _common(p, top=True)
    sub = p.add_subparsers(dest="scene_kind", metavar="SCENE")
    for k in kinds.all_kinds():   # one sub-command per scene kind (workflows/scene/kinds/)
        kp = sub.add_parser(k.name, help=k.help)
        kp.add_argument("--lithology", required=True)
        for o in k.options:
            kp.add_argument(o.flag, dest=o.field, type=integer if o.integer else decimal, required=True, metavar=o.metavar,
                            help=o.help)
        kp.add_argument("--seed", type=integer, default=None, help="seed (default 0)")
        _breakage_switch(kp)
        _common(kp, top=False)


def option_of(kind) -> dict:
    """Spec field -> the sub-command option that sets it (a --set of it is refused: one value per field)."""
    return {"lithology": "--lithology", "seed": "--seed", "breakage_enabled": "--no-breakage",
            **{o.field: o.flag for o in kind.options}}


def _set_value(name: str, value: str):
    """The value of ``--set name=value``: TOML, with numbers only in ASCII decimal form (TOML's
    ``1_000``, ``0x10``, ``0o7`` and ``0b1`` are refused); a bare word stays a string."""
    try:
        v = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return value  # a bare word: keep it as a string
    except RecursionError:
        raise ValueError(f"--set {name}=...: the value is nested too deeply to be read") from None
    if isinstance(v, (int, float)) and not isinstance(v, bool) and not is_decimal_text(value, isinstance(v, int)):
        raise ValueError(f"--set {name}={value.strip()[:40]!r}: a number must be written in ASCII decimal digits "
                         "(0-9, optionally '.' and 'e'; no '_', no hexadecimal, octal or binary)")
    return v


def set_overrides(items) -> dict:
    """The spec fields of the ``--set NAME=VALUE`` items (``rockfrag run`` and ``rockfrag study``), each given once."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        name = name.strip()
        if name in out:
            raise ValueError(f"--set {name} is given twice ({name}={out[name]!r} and {item!r}): give it once")
        if name == "scene":
            raise ValueError("--set scene=...: the scene is the sub-command (or the scene file), not a field")
        out[name] = _set_value(name, value)
    return out


def spec_from_args(args):
    """The validated spec the arguments describe (an error names the option that gave the bad value)."""
    from ..scene import kind as kinds
    from ..scene.specs import load_scene_file, scene_from_dict

    from .run_options import engine_from_args

    over = set_overrides(args.overrides)
    engine = engine_from_args(args)
    if engine is not None:
        if "engine" in over:
            raise ValueError(f"--set engine conflicts with --engine {engine}: give one of them")
        over["engine"] = engine
    if args.scene_file:
        if args.scene_kind:
            raise ValueError("give either --scene FILE or a scene sub-command, not both")
        spec = load_scene_file(args.scene_file)
        return _named(scene_from_dict, {**spec.to_dict(), **over}, over, {}) if over else spec
    if not args.scene_kind:
        raise ValueError(f"give a scene: rockfrag run {'|'.join(kinds.names())} ... or rockfrag run --scene FILE")
    kind = kinds.get(args.scene_kind)
    d = {"scene": kind.name, "lithology": args.lithology, **{o.field: getattr(args, o.field) for o in kind.options},
         "seed": 0 if args.seed is None else args.seed, "breakage_enabled": args.breakage}
    # options given on the command line (seed and breakage have defaults: given only when named)
    options = option_of(kind)
    given = {k for k in d if (k != "seed" or args.seed is not None) and (k != "breakage_enabled" or not args.breakage)}
    for name in over:
        if name in given:
            raise ValueError(f"--set {name} conflicts with {options[name]} (which sets {name}): give one of them")
    d.update(over)
    return _named(scene_from_dict, d, over, {k: options[k] for k in given if k in options})


def _shown(v) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _named(build, d: dict, over: dict, options: dict):
    """``build(d)``, its ValueError prefixed with the option that gave the parameter it names."""
    try:
        return build(d)
    except ValueError as exc:
        keypath = getattr(exc, "keypath", ())
        first = keypath[-1] if keypath else str(exc).split(" ", 1)[0]
        if first in options:
            raise ValueError(f"{options[first]} {_shown(d[first])}: {exc}") from None
        if first in over:
            raise ValueError(f"--set {first}={_shown(d[first])}: {exc}") from None
        raise


def time_limit_s(text, spec) -> float | None:
    """``--timeout``: seconds (> 0), ``none`` (no limit), or absent: the default from the spec's projected cost."""
    from ..scene.bounds import default_time_limit_s

    if text is None:
        return default_time_limit_s(spec)
    if str(text).strip().lower() == "none":
        return None
    try:
        v = parse_float(text, "--timeout", finite=False)
    except ValueError:
        raise ValueError(f"--timeout must be a number of seconds or 'none', got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"--timeout must be a finite number of seconds > 0 (or 'none'), got {text!r}")
    return v


def main(args) -> int:
    from ..core.outpaths import usable_dir
    from ..run.outdir import claim
    from ..run.rundir import is_kept
    from ..run.runner import run_scene
    from ..scene.bounds import check_count, projected_cost

    spec = spec_from_args(args)
    if not args.out:
        raise ValueError("--out DIR is required")
    check_count("threads", args.threads, "--threads")
    timeout_s = time_limit_s(args.timeout, spec)
    if args.bed_cache is not None:
        usable_dir(args.bed_cache, "--bed-cache")
    run_dir = Path(args.out).resolve()
    claim(run_dir, "--out", force=args.force, keep_check=False)   # before the projection is shown
    kept = not args.force and is_kept(run_dir)                    # skipped or refused by run_scene, at once

    def progress(line: str) -> None:
        print(f"[{spec.kind}] {line}", file=sys.stderr, flush=True)

    if not args.quiet and not kept:
        limit = f"{timeout_s:.0f} s" if timeout_s is not None else "none"
        progress(f"projected: {projected_cost(spec).describe()}; time limit {limit} (--timeout)")
    try:
        res = run_scene(spec, args.out, force=args.force, timeout_s=timeout_s, threads=args.threads,
                        bed_cache_dir=args.bed_cache, progress=None if args.quiet else progress)
    except ValueError as exc:   # the runner names its argument out_dir: here it is --out
        msg = str(exc)
        raise ValueError("--out" + msg[len("out_dir"):] if msg.startswith("out_dir") else msg) from None
    print(f"{res.status}: {res.run_dir} ({res.message}; exit code {res.exit_code}, {res.wall_s:.1f} s"
          + (f", {res.steps} steps, {res.sim_time_s:.4g} s simulated" if res.steps else "") + ")")
    if res.ok and not args.no_figures and (res.status == "completed" or not (res.run_dir / "figures" / "final.png").exists()):
        _pictures(res.run_dir)
    return 0 if res.ok else 1


def _pictures(run_dir) -> None:
    """figures/initial.png and final.png; a failure is a warning (the run itself is complete)."""
    from ..present.budget_series_figure import draw_budget_series, read_series
    from ..present.energy_budget_figure import draw_energy_budget, read_budget
    from ..present.run_pictures import render_run_pictures

    try:
        out = render_run_pictures(run_dir)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"warning: no pictures for {run_dir}: {exc}", file=sys.stderr)
        return
    print(f"figures: {out['initial']}, {out['final']}")
    budget = read_budget(run_dir)
    if budget and budget.get("initial_kinetic_j"):
        paths = draw_energy_budget({f"{Path(run_dir).name}": budget}, Path(run_dir) / "figures" / "energy_budget",
                                   title="Where the block's energy went (run.json summary.energy_budget)")
        print(f"energy budget: {paths[0]}")
    series = read_series(run_dir) if budget and budget.get("initial_kinetic_j") else None   # the budget's parts in time
    if series is not None and (series["time_s"] > 0).any():
        try:
            paths = draw_budget_series(series, Path(run_dir) / "figures" / "energy_over_time",
                                       title="Where the block's energy is, through the run (energy.csv, ledger.csv)")
            print(f"energy through the run: {paths[0]}")
        except ValueError as exc:
            print(f"warning: no energy-over-time figure for {run_dir}: {exc}", file=sys.stderr)
