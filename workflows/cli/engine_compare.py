"""``rockfrag engine-compare --yade DIR --liggghts DIR --out DIR``: the same points in two engines.

Reads the completed rockfall runs under each --yade and --liggghts path (sweep directories or run
directories, as ``rockfrag analyze``), measures each (workflows/analysis/engine_compare.py: the
block's first event energy E1, its rebound, whether it broke, Br, fines, the largest fragment,
the cost per body-step) and joins them on lithology, D, h and seed. Writes DIR/engines_runs.csv
(one row per run), DIR/engines_pairs.csv (one row per point and seed both ran, both engines and
their difference; ``either_cut`` marks a pair with a run its time guard cut, left out of what
follows), DIR/engines_points.csv (medians per point) and DIR/engines_compare.json (the summary it
prints). docs/engines.md shows the commands and the numbers.
"""
from __future__ import annotations

import json

from .command import command_parser


def add_parser(subparsers):
    p = command_parser(subparsers, "engine-compare", __doc__, main,
                       "the same rockfall points run in YADE and in LIGGGHTS, side by side")
    p.add_argument("--yade", nargs="+", required=True, metavar="DIR", help="sweep or run directories run in YADE")
    p.add_argument("--liggghts", nargs="+", required=True, metavar="DIR", help="the same points run in LIGGGHTS")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    return p


def _runs(paths, engine: str, flag: str):
    from ..analysis.analyze import find_run_dirs
    from ..run.rundir import read_run_json

    # cut runs too: marked in the pairs and left out of every median (workflows/analysis/engine_compare.py)
    dirs = [d for d in find_run_dirs(paths) if (read_run_json(d) or {}).get("status") in ("completed", "cut")]
    if not dirs:
        raise ValueError(f"{flag}: no completed run under {', '.join(map(str, paths))}")
    wrong = [d for d in dirs if (read_run_json(d) or {}).get("engine", "yade") != engine]
    if wrong:
        raise ValueError(f"{flag}: {wrong[0]} was run in {(read_run_json(wrong[0]) or {}).get('engine', 'yade')}, "
                         f"not {engine}")
    return dirs


def main(args) -> int:
    from pathlib import Path

    from ..core.atomic_io import write_json_atomic, write_text_atomic
    from ..analysis.engine_compare import compare, measure_runs, point_table, summary

    a = measure_runs(_runs(args.yade, "yade", "--yade"))
    b = measure_runs(_runs(args.liggghts, "liggghts", "--liggghts"))
    pairs = compare(a, b)
    if not len(pairs):
        raise ValueError("no point and seed was run in both engines")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "engines_runs.csv", __import__("pandas").concat([a, b]).to_csv(index=False))
    write_text_atomic(out / "engines_pairs.csv", pairs.to_csv(index=False))
    write_text_atomic(out / "engines_points.csv", point_table(pairs).to_csv(index=False))
    s = summary(pairs)
    write_json_atomic(out / "engines_compare.json", s)
    print(json.dumps(s, indent=1))
    print(f"wrote {out / 'engines_pairs.csv'}, engines_points.csv, engines_runs.csv, engines_compare.json")
    return 0
