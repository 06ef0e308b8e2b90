"""``rockfrag calibrate-field``: fit the size law's field-scale parameter to Table 1 (with 95% intervals).

Runs every in-situ block of the events as rockfrag validate does, with breakage recorded but not
applied; evaluates the criterion offline on the recorded impacts for each parameter value (first
breakage; fragments are not broken again); fits the parameter to Table 1's block counts and
largest blocks by maximum likelihood with 95% profile intervals: shared by the lithologies, per
lithology, and held out (fit on two events, predict the third). Writes DIR/field_fit.json,
profile.csv, held_out.csv, histories.csv, material_<lithology>_field.toml and the figure; never
data/. Without --ibsd the IBSDs are SYNTHETIC, the documented rule for seeds 1..--ibsd-seeds.
"""
from __future__ import annotations

import shlex
import sys

from ..scene.fidelity import DEFAULT_FIDELITY as _F
from .argtypes import number as _number
from .command import command_parser
from .field_args import add_block_run_options, add_event_options, block_runs_from_args
from .run_options import executor_from_args


def add_parser(subparsers):
    p = command_parser(subparsers, "calibrate-field", __doc__, main,
                       "fit the size law's field-scale parameter (tavares d0, power gamma) to Table 1, with a held-out "
                       "test", out="output directory (records and results)")
    add_event_options(p, "in-situ block volumes (volume_m3) of one --event")
    p.add_argument("--ibsd-seeds", default="5", metavar="K", help="synthetic IBSD draws, seeds 1..K (default 5)")
    p.add_argument("--family", action="append", default=None, metavar="LAW",
                   help="size-law family to fit (repeatable): a size law with a field parameter, "
                        "breakage_plugin/size_law.py (default: all of them, tavares and power)")
    p.add_argument("--t10-rule", default=None, metavar="RULE",
                   help="t10 of a breaking block in the offline criterion: beyond_strength (default: the rockfall "
                        "scene's) or pb (the paper's t10 = A Pb)")
    p.add_argument("--replicates", default="200", metavar="R", help="replicates per IBSD and parameter value")
    p.add_argument("--count-sigma", default=None, metavar="S", help="log observation error of a count (default ln(63/57))")
    p.add_argument("--volume-sigma", default=None, metavar="S", help="log observation error of the largest volume (0.25)")
    p.add_argument("--no-run", action="store_true", help="use the record runs already in DIR, run nothing")
    add_block_run_options(p, f"smallest simulated fragment / its block's size (default: the one fidelity's, {_F.min_fragment_D:g}, "
                          "as rockfrag validate)",
                          "wall-time limit of one record run (s)", " of the record runs", "no progress lines")
    return p


def main(args) -> int:
    from breakage_plugin import DEFAULT_T10_RULE, T10_RULES

    from ..analysis import field_fit as ff
    from ..scene.bounds import check_count
    from ..studies import field_calibration as fc
    from ..studies.field_records import run_records

    runs = block_runs_from_args(args)
    events = runs.events
    k = check_count("ibsd_seeds", _number("--ibsd-seeds", args.ibsd_seeds, 1, integer=True), "--ibsd-seeds")
    reps = check_count("field_replicates", _number("--replicates", args.replicates, 1, integer=True), "--replicates")
    sn = _number("--count-sigma", args.count_sigma, 1e-6, 10) if args.count_sigma is not None else ff.COUNT_SIGMA
    sv = _number("--volume-sigma", args.volume_sigma, 1e-6, 10) if args.volume_sigma is not None else ff.VOLUME_SIGMA
    families = tuple(dict.fromkeys(args.family)) if args.family else ff.DEFAULT_FAMILIES
    for fam in families:
        if fam not in ff.FAMILIES:
            raise ValueError(f"--family must be one of {', '.join(ff.FAMILIES)}, got {fam!r}")
    if args.t10_rule is not None and args.t10_rule not in T10_RULES:
        raise ValueError(f"--t10-rule must be one of {', '.join(T10_RULES)}, got {args.t10_rule!r}")
    rule = args.t10_rule or DEFAULT_T10_RULE
    # the record runs break nothing, so the t10 rule cannot change them: they run (and are found again by
    # --no-run) at the scenes' default rule whatever --t10-rule says; field_fit.json says the fit's rule
    fidelity = {**runs.fidelity, "t10_rule": DEFAULT_T10_RULE}
    mff = runs.min_fragment_fraction
    executor = None if args.no_run else executor_from_args(args)
    if not args.ibsd:
        print(f"note: no --ibsd given: the IBSDs are SYNTHETIC (seeds 1..{k}, docs/validation.md)")
    records = run_records(events, args.out, ibsd_seeds=range(1, k + 1), ibsd_csv=args.ibsd, executor=executor,
                          timeout_s=runs.timeout_s, progress=not args.no_progress, run=not args.no_run,
                          min_fragment_fraction=mff, fidelity=fidelity)
    missing = [(n, ib.seed, b.index, b.status) for n, per in records.items() for ib, bl in per for b in bl
               if b.status != "completed"]
    for name, per in records.items():   # the fit needs every event's record runs: say which are missing, once
        if not any(b.status == "completed" for _, bl in per for b in bl):
            how = ("--no-run uses the record runs already in --out: run without it first" if args.no_run
                   else "see the warnings above")
            raise ValueError(f"no completed record run of {name} under {args.out!r} ({how})")
    for m in missing:
        print(f"warning: record run of {m[0]} IBSD {m[1]} block {m[2]} is {m[3]}: left out of the fit")
    progress = None if args.no_progress else fc.main_progress
    fit = ff.fit_field(records, families=families, n_replicates=reps, sigma_n=sn, sigma_v=sv, progress=progress,
                       min_fragment_fraction=mff, t10_rule=rule)
    command = "rockfrag " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["calibrate-field"] \
        else "rockfrag calibrate-field " + " ".join(f"--event {e}" for e in events) + f" --out {args.out}"
    files = fc.write_outputs(fit, records, args.out, command)
    for fam, f in fit.fits.items():
        s = f["shared"]
        print(f"{fam}: {f['parameter']} = {s['value']:.4g} (95% {s['ci95']}), log-lik {s['loglik_max']:.2f}"
              f" (MC s.e. {s['mc_se_at_max']:.2f})" + ("  <- adopted" if fam == fit.adopted else ""))
        for n, pe in f["per_event"].items():
            print(f"  {n} ({pe['lithology']}) alone: {pe['value']:.4g} (95% {pe['ci95']})")
    for r in fit.held_out.itertuples():
        fitted = {"nothing": "nothing fitted", "laboratory": f"laboratory only: {r.fitted_value:.4g}"}.get(
            r.fitted_on, f"fitted on {r.fitted_on}: {r.fitted_value:.4g}")
        if r.fitted_on == "laboratory" and r.fitted_value != r.fitted_value:   # NaN: no laboratory value
            print(f"held out {r.held_out_event} ({r.family}, laboratory only): {r.basis}")
            continue
        print(f"held out {r.held_out_event} ({r.family}, {fitted}): "
              f"blocks {r.predicted_blocks:.0f} [{r.predicted_blocks_p05:.0f}, {r.predicted_blocks_p95:.0f}] vs "
              f"{r.reported_blocks}; largest {r.predicted_largest_m3:.3g} m3 vs {r.reported_largest_m3:g}; "
              f"comparison that can fail {'PASS' if r.comparison_passes else 'FAIL'}")
    for f in files:
        print(f"wrote {f}")
    return 0 if not missing else 1
