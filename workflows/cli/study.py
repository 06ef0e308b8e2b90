"""``rockfrag study [--out DIR] [--preset quick|paper]``: the main job (sweep, analysis, report)."""
from __future__ import annotations

from .run_options import (add_engine_option, add_executor_options, add_figures_option, engine_from_args,
                          executor_from_args, figure_writer_from_args)


def add_parser(subparsers):
    p = subparsers.add_parser(
        "study",
        help="run the built-in study (sweep + analysis + report); start here",
        description=(
            "Run a built-in rockfall study: the preset's sweep (data/sweeps/<preset>.toml) into "
            "DIR/runs, then the analysis (breakage.csv, fits.json, figures/, report.md) into DIR. "
            "'quick' (48 runs; its measured time is in docs/sweeps.md); 'paper' is the paper's Table 4 grid "
            "for three lithologies (288 runs). Run again on the same DIR, only what is missing is redone."),
    )
    p.add_argument("--out", metavar="DIR", default="results/study", help="study directory (default: results/study)")
    p.add_argument("--preset", choices=("quick", "paper"), default="quick", help="which study (default: quick)")
    p.add_argument("--retry-failed", action="store_true", help="also re-run points that failed before")
    add_executor_options(p)
    add_figures_option(p)
    add_engine_option(p)
    p.set_defaults(func=main)
    return p


def main(args) -> int:
    from ..studies.study import run_study

    executor = executor_from_args(args)
    figures = figure_writer_from_args(args)
    try:
        res = run_study(args.out, preset=args.preset, executor=executor, retry_failed=args.retry_failed,
                        progress=not args.no_progress, after_run=figures, engine=engine_from_args(args))
    finally:
        if figures is not None:
            figures.close()
    for line in res.lines:
        print(line)
    ok = not res.sweep_result.failed and res.analysis_error is None
    return 0 if ok else 1

