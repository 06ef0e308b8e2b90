"""``rockfrag validate``: simulate the Catalonia rockfalls of Table 1 and compare with the field data."""
from __future__ import annotations

import math


def add_parser(subparsers):
    p = subparsers.add_parser(
        "validate",
        help="field validation: the three Catalonia rockfalls of Table 1 (vallirana, omells, lluca)",
        description=(
            "For each event, every in-situ block (IBSD) falls from the event's total impact height onto a bed "
            "of its lithology (one rockfall run per block, breakage enabled), through the sweep driver "
            "(resumes; one YADE process per core, or Dask). The fragments of all blocks form the simulated "
            "RBSD, compared with Table 1 in validation.csv and the validation figure. Without --ibsd the IBSD "
            "is SYNTHETIC (docs/validation.md gives the rule), and every output says so."),
    )
    p.add_argument("--event", action="append", default=None, metavar="NAME",
                   help="vallirana, omells or lluca (repeatable; default: all three)")
    p.add_argument("--ibsd", metavar="CSV", default=None,
                   help="in-situ block volumes of the event (column volume_m3); needs exactly one --event")
    p.add_argument("--seed", default="1", metavar="S", help="base seed (synthetic IBSD and block shapes)")
    p.add_argument("--bed", choices=("shared", "per-block"), default="shared",
                   help="one bed per event scaled to its largest block (default), or one per block")
    p.add_argument("--bed-size-ratio", default=None, metavar="R",
                   help="largest block size / bed particle size (default 5; the paper: 10)")
    p.add_argument("--bed-extent-factor", default=None, metavar="F", help="bed side / largest block (default 2)")
    p.add_argument("--bed-depth-factor", default=None, metavar="F", help="bed depth / largest block (default 0.5)")
    p.add_argument("--fragment-representation", choices=("polyhedron", "sphere"), default=None,
                   help="fragment bodies (default: the scene's, polyhedron)")
    p.add_argument("--min-fragment-fraction", default=None, metavar="F",
                   help="smallest simulated fragment as a fraction of its block's size (default 0.25; the scene's own "
                        "default is 0.1); smaller ones become fines (counted per size class)")
    p.add_argument("--timeout", default="7200", metavar="S", help="wall-time limit of one block's run (s)")
    p.add_argument("--retry-failed", action="store_true", help="re-run blocks whose run failed before")
    p.add_argument("--workers", default=None, metavar="N", help="local YADE processes (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address")
    p.add_argument("--dask-local", default=None, metavar="N", help="Dask LocalCluster of N workers")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.set_defaults(func=main)
    return p


def _number(name, text, lo, hi=math.inf, integer=False):
    try:
        v = int(text) if integer else float(text)
    except ValueError:
        raise ValueError(f"{name} must be {'an integer' if integer else 'a number'}, got {text!r}") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name} must be in [{lo:g}, {hi:g}], got {text!r}")
    return v


def main(args) -> int:
    from ..analysis import field_validation as fv
    from ..sweep.executors import make_executor
    from ..studies.validation import run_validation

    known = list(fv.load_events())
    events = list(dict.fromkeys(args.event)) if args.event else known
    for e in events:
        if e not in known:
            raise ValueError(f"--event must be one of {', '.join(known)}, got {e!r}")
    if args.ibsd and len(events) != 1:
        raise ValueError("--ibsd holds the blocks of one event: give exactly one --event")
    seed = _number("--seed", args.seed, 0, integer=True)
    timeout = _number("--timeout", args.timeout, 1e-3)
    fidelity = {}
    for opt, key, lo, hi in (("bed_size_ratio", "bed_size_ratio", 2.0, 50.0),
                             ("bed_extent_factor", "bed_extent_factor", 1.0, 50.0),
                             ("bed_depth_factor", "bed_depth_factor", 0.2, 20.0)):
        v = getattr(args, opt)
        if v is not None:
            fidelity[key] = _number("--" + opt.replace("_", "-"), v, lo, hi)
    if args.fragment_representation:
        fidelity["fragment_representation"] = args.fragment_representation
    workers = _number("--workers", args.workers, 1, integer=True) if args.workers is not None else None
    dask_local = _number("--dask-local", args.dask_local, 1, integer=True) if args.dask_local is not None else None
    executor = make_executor(workers=workers, scheduler=args.scheduler, dask_local=dask_local)
    if not args.ibsd:
        print(f"note: no --ibsd given: the IBSD of {', '.join(events)} is SYNTHETIC (docs/validation.md)")
    from ..studies.validation import DEFAULT_MIN_FRAGMENT_FRACTION

    mff = _number("--min-fragment-fraction", args.min_fragment_fraction, 1e-6, 0.999999) \
        if args.min_fragment_fraction is not None else DEFAULT_MIN_FRAGMENT_FRACTION
    res = run_validation(events, args.out, ibsd_csv=args.ibsd, seed=seed, executor=executor, bed=args.bed,
                         timeout_s=timeout, fidelity=fidelity, retry_failed=args.retry_failed,
                         progress=not args.no_progress, min_fragment_fraction=mff)
    for line in res.summary_lines():
        print(line)
    return 0 if res.ok else 1
