"""Arguments shared by the field commands (``validate``, ``calibrate-field``): events, beds, how blocks run."""
from __future__ import annotations

from typing import NamedTuple

from ..core.numbers import parse_int
from ..scene.fidelity import DEFAULT_FIDELITY as _F
from .argtypes import number
from .run_options import add_engine_option, add_executor_options, engine_fields

#: (option, lowest, highest) of the bed options, as RockfallSpec accepts them
BED_OPTIONS = (("bed_size_ratio", 2.0, 50.0), ("bed_extent_factor", 1.0, 50.0), ("bed_depth_factor", 0.2, 20.0),
               ("bed_base_depth_factor", 0.0, 40.0))


def seed_list(name, text) -> list:
    """``1-5`` or ``1,3,7`` (or a mix, ``1-3,9``) as a list of distinct integers >= 0; a ValueError naming
    the option. A range is measured before it is made: ``1-99999999999`` is refused, not built."""
    from ..scene.bounds import COUNTS

    most = COUNTS["validation_seeds"].hi
    out = []
    for part in str(text).split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        try:
            a, b = (parse_int(lo, name), parse_int(hi, name)) if sep else (parse_int(part, name),) * 2
        except ValueError:
            raise ValueError(f"{name} must be integers or ranges like 1-5, got {str(text)[:40]!r}") from None
        if sep and b < a:
            raise ValueError(f"{name}: range {part!r} is empty")
        if b - a + 1 + len(out) > most:
            raise ValueError(f"{name} must be 1 to {most:,} integers >= 0 ({COUNTS['validation_seeds'].why}), "
                             f"got {str(text)[:40]!r} ({b - a + 1 + len(out):,} seeds)")
        out += list(range(a, b + 1))
    out = list(dict.fromkeys(out))
    if not out or min(out) < 0 or len(out) > most:
        raise ValueError(f"{name} must be 1 to {most:,} integers >= 0, got {str(text)[:40]!r}")
    if max(out) > COUNTS["seed"].hi:
        raise ValueError(f"{name}: a seed must be <= {COUNTS['seed'].hi:,} ({COUNTS['seed'].why}), got {max(out)}")
    return out


def add_bed_options(p, what: str = "") -> None:
    """--bed-size-ratio, --bed-extent-factor, --bed-depth-factor, --bed-base-depth-factor (defaults: the validation's)."""
    p.add_argument("--bed-size-ratio", default=None, metavar="R",
                   help=f"largest block size / bed particle size{what} (default 5; the paper: 10)")
    p.add_argument("--bed-extent-factor", default=None, metavar="F", help=f"bed side / largest block (default: the one fidelity's, {_F.bed_extent_D:g})")
    p.add_argument("--bed-depth-factor", default=None, metavar="F", help=f"bed depth / largest block (default: the one fidelity's, {_F.bed_depth_D:g})")
    p.add_argument("--bed-base-depth-factor", default=None, metavar="F",
                   help=f"depth of the bed's coarser base / largest block (default: the one fidelity's, "
                        f"{_F.bed_base_depth_D:g}; 0: the bed on the rigid floor)")


def add_event_options(p, ibsd_help: str) -> None:
    """--event NAME (repeatable; default: all of Table 1) and --ibsd CSV (the blocks of one event)."""
    p.add_argument("--event", action="append", default=None, metavar="NAME",
                   help="vallirana, omells or lluca (repeatable; default: all three)")
    p.add_argument("--ibsd", metavar="CSV", default=None, help=ibsd_help)


def add_block_run_options(p, mff_help: str, timeout_help: str, what: str = "", progress_help: str = "no progress bar"):
    """How a field command runs every in-situ block: the bed (:func:`add_bed_options`),
    --min-fragment-fraction, --timeout (default 7200 s), where the runs go and --engine."""
    add_bed_options(p, what)
    p.add_argument("--min-fragment-fraction", default=None, metavar="F", help=mff_help)
    p.add_argument("--timeout", default="7200", metavar="S", help=timeout_help)
    add_executor_options(p, progress_help)
    add_engine_option(p)


class BlockRuns(NamedTuple):
    """The options of :func:`add_event_options` and :func:`add_block_run_options`, checked."""

    events: list
    timeout_s: float
    fidelity: dict                  # the bed options and --engine, as RockfallSpec fields
    min_fragment_fraction: float


def block_runs_from_args(args) -> BlockRuns:
    """The events, block timeout, fidelity and smallest fragment a field command was given (one line
    naming the first bad option)."""
    return BlockRuns(events_from_args(args), number("--timeout", args.timeout, 1e-3),
                     {**bed_fidelity_from_args(args), **engine_fields(args)}, min_fragment_fraction_from_args(args))


def events_from_args(args) -> list:
    """The --event names (default: all of Table 1), checked; --ibsd needs exactly one."""
    from ..analysis import field_validation as fv

    known = list(fv.load_events())
    events = list(dict.fromkeys(args.event)) if args.event else known
    for e in events:
        if e not in known:
            raise ValueError(f"--event must be one of {', '.join(known)}, got {e!r}")
    if args.ibsd and len(events) != 1:
        raise ValueError("--ibsd holds the blocks of one event: give exactly one --event")
    return events


def bed_fidelity_from_args(args) -> dict:
    """The bed options given, as RockfallSpec fields."""
    out = {}
    for opt, lo, hi in BED_OPTIONS:
        v = getattr(args, opt)
        if v is not None:
            out[opt] = number("--" + opt.replace("_", "-"), v, lo, hi)
    return out


def min_fragment_fraction_from_args(args) -> float:
    """--min-fragment-fraction, default the validation's (0.25)."""
    from ..studies.validation import DEFAULT_MIN_FRAGMENT_FRACTION

    if args.min_fragment_fraction is None:
        return DEFAULT_MIN_FRAGMENT_FRACTION
    return number("--min-fragment-fraction", args.min_fragment_fraction, 0.01, 0.999999)
