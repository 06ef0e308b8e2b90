"""``rockfrag run``: run one scene (drop-weight test or rockfall) into a run directory.

    rockfrag run drop-weight --lithology limestone --particle-size 0.02 --velocity 2.5 --seed 1 --out DIR
    rockfrag run rockfall --lithology limestone --block-size 1.0 --height 10 --seed 1 --out DIR
    rockfrag run --scene FILE.toml --out DIR

Breakage is on in the ``drop-weight`` and ``rockfall`` sub-commands (``--no-breakage`` for
the elastic checks); a ``--scene`` file says itself (``breakage_enabled``, default off).
Any other spec field can be set with ``--set name=value`` (repeatable; the value is read
as TOML, e.g. ``--set bed_far_field='"fixed"'`` or ``--set timestep_safety=0.2``).
Exit code 0 for a completed (or skipped) run, 1 for a failed one, 2 for bad input.
"""
from __future__ import annotations

import argparse
import sys
import tomllib


def _common(p: argparse.ArgumentParser, top: bool) -> None:
    d = (lambda v: v) if top else (lambda v: argparse.SUPPRESS)
    p.add_argument("--out", metavar="DIR", default=d(None), help="run directory (created if needed)")
    p.add_argument("--force", action="store_true", default=d(False), help="re-run even if DIR holds a completed run")
    p.add_argument("--timeout", type=float, metavar="S", default=d(None), help="kill YADE after S seconds of wall time")
    p.add_argument("--threads", type=int, default=d(1), help="YADE threads (-j), default 1")
    p.add_argument("--bed-cache", metavar="DIR", default=d(None), help="settled-bed cache (default ~/.cache/rockfrag/beds)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", default=d([]), dest="overrides",
                   help="set any other spec field (value parsed as TOML)")
    p.add_argument("--quiet", action="store_true", default=d(False), help="no progress lines")


def _breakage_switch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-breakage", action="store_false", dest="breakage", default=True,
                   help="no breakage (elastic run); breakage is on by default")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("run", help="run one scene (drop-weight or rockfall) into a run directory",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", metavar="FILE", dest="scene_file", help="TOML scene file (instead of a sub-command)")
    _common(p, top=True)
    sub = p.add_subparsers(dest="scene_kind", metavar="SCENE")
    dw = sub.add_parser("drop-weight", help="88 mm steel ball onto one rock particle on a steel anvil")
    dw.add_argument("--lithology", required=True)
    dw.add_argument("--particle-size", type=float, required=True, metavar="M", help="equivalent diameter (m)")
    dw.add_argument("--velocity", type=float, required=True, metavar="M_PER_S", help="impact velocity (m/s)")
    dw.add_argument("--seed", type=int, default=0)
    _breakage_switch(dw)
    _common(dw, top=False)
    rf = sub.add_parser("rockfall", help="a block of size D from height h onto a granular bed")
    rf.add_argument("--lithology", required=True)
    rf.add_argument("--block-size", type=float, required=True, metavar="M", help="equivalent diameter D (m)")
    rf.add_argument("--height", type=float, required=True, metavar="M", help="fall height h (m)")
    rf.add_argument("--seed", type=int, default=0)
    _breakage_switch(rf)
    _common(rf, top=False)
    p.set_defaults(func=main)


def _overrides(items) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[name.strip()] = value  # a bare word: keep it as a string
    return out


def spec_from_args(args):
    """The validated spec the arguments describe."""
    from ..scene.specs import load_scene_file, scene_from_dict

    over = _overrides(args.overrides)
    if args.scene_file:
        if args.scene_kind:
            raise ValueError("give either --scene FILE or a scene sub-command, not both")
        spec = load_scene_file(args.scene_file)
        return scene_from_dict({**spec.to_dict(), **over}) if over else spec
    if args.scene_kind == "drop-weight":
        d = {"scene": "drop-weight", "lithology": args.lithology, "particle_size_m": args.particle_size,
             "velocity_m_per_s": args.velocity, "seed": args.seed, "breakage_enabled": args.breakage}
    elif args.scene_kind == "rockfall":
        d = {"scene": "rockfall", "lithology": args.lithology, "block_size_m": args.block_size,
             "height_m": args.height, "seed": args.seed, "breakage_enabled": args.breakage}
    else:
        raise ValueError("give a scene: rockfrag run drop-weight|rockfall ... or rockfrag run --scene FILE")
    d.update(over)
    return scene_from_dict(d)


def main(args) -> int:
    from ..run.runner import run_scene

    spec = spec_from_args(args)
    if not args.out:
        raise ValueError("--out DIR is required")

    def progress(line: str) -> None:
        print(f"[{spec.kind}] {line}", file=sys.stderr, flush=True)

    res = run_scene(spec, args.out, force=args.force, timeout_s=args.timeout, threads=args.threads,
                    bed_cache_dir=args.bed_cache, progress=None if args.quiet else progress)
    print(f"{res.status}: {res.run_dir} ({res.message}; exit code {res.exit_code}, {res.wall_s:.1f} s"
          + (f", {res.steps} steps, {res.sim_time_s:.4g} s simulated" if res.steps else "") + ")")
    return 0 if res.ok else 1
