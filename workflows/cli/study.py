"""``rockfrag study [--out DIR] [--preset quick|paper]``: the main job (sweep, analysis, report)."""
from __future__ import annotations


def add_parser(subparsers):
    p = subparsers.add_parser(
        "study",
        help="run the built-in study (sweep + analysis + report); start here",
        description=(
            "Run a built-in rockfall study: the preset's sweep (data/sweeps/<preset>.toml) into "
            "DIR/runs, then the analysis (breakage.csv, fits.json, figures/, report.md) into DIR. "
            "'quick' finishes in under 15 minutes on 2 cores; 'paper' is the paper's Table 4 grid "
            "for three lithologies. Run again on the same DIR, only what is missing is redone."),
    )
    p.add_argument("--out", metavar="DIR", default="results/study", help="study directory (default: results/study)")
    p.add_argument("--preset", choices=("quick", "paper"), default="quick", help="which study (default: quick)")
    p.add_argument("--retry-failed", action="store_true", help="also re-run points that failed before")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="local workers (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None, help="run the sweep on a Dask scheduler")
    p.add_argument("--dask-local", type=int, metavar="N", default=None, help="run the sweep on a Dask LocalCluster")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)
    return p


def main(args) -> int:
    from ..sweep.executors import make_executor
    from ..studies.study import run_study

    executor = make_executor(workers=args.workers, scheduler=args.scheduler, dask_local=args.dask_local)
    res = run_study(args.out, preset=args.preset, executor=executor, retry_failed=args.retry_failed,
                    progress=not args.no_progress)
    for line in res.lines:
        print(line)
    ok = not res.sweep_result.failed and res.analysis_error is None
    return 0 if ok else 1
