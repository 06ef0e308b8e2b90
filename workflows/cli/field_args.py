"""Arguments shared by the field commands (``validate``, ``calibrate-field``): events, beds, numbers."""
from __future__ import annotations

import math

#: (option, lowest, highest) of the bed options, as RockfallSpec accepts them
BED_OPTIONS = (("bed_size_ratio", 2.0, 50.0), ("bed_extent_factor", 1.0, 50.0), ("bed_depth_factor", 0.2, 20.0))


def number(name, text, lo, hi=math.inf, integer=False):
    """``text`` as a number in [lo, hi]; a ValueError naming the option and the value otherwise."""
    try:
        v = int(text) if integer else float(text)
    except ValueError:
        raise ValueError(f"{name} must be {'an integer' if integer else 'a number'}, got {text!r}") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name} must be in [{lo:g}, {hi:g}], got {text!r}")
    return v


def seed_list(name, text) -> list:
    """``1-5`` or ``1,3,7`` (or a mix, ``1-3,9``) as a list of distinct integers >= 0; a ValueError naming the option."""
    out = []
    for part in str(text).split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        try:
            vals = range(int(lo), int(hi) + 1) if sep else [int(part)]
        except ValueError:
            raise ValueError(f"{name} must be integers or ranges like 1-5, got {text!r}") from None
        if sep and int(hi) < int(lo):
            raise ValueError(f"{name}: range {part!r} is empty")
        out += list(vals)
    out = list(dict.fromkeys(out))
    if not out or min(out) < 0 or len(out) > 1000:
        raise ValueError(f"{name} must be 1 to 1000 integers >= 0, got {text!r}")
    return out


def add_bed_options(p, what: str = "") -> None:
    """--bed-size-ratio, --bed-extent-factor, --bed-depth-factor (defaults: the validation's)."""
    p.add_argument("--bed-size-ratio", default=None, metavar="R",
                   help=f"largest block size / bed particle size{what} (default 5; the paper: 10)")
    p.add_argument("--bed-extent-factor", default=None, metavar="F", help="bed side / largest block (default 2)")
    p.add_argument("--bed-depth-factor", default=None, metavar="F", help="bed depth / largest block (default 0.5)")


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
