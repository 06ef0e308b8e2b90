"""What following the fragments to rest costs: a preset's points at the old and the new defaults, side by side.

    .venv/bin/python bench/bench_defaults_cost.py [--preset quick|paper] [--points 6] [--out DIR]

Old defaults (until issue 24): a body breaks when its impact event is over (``event_rule``
"impact"), t10 from the overshoot beyond its strength (``t10_rule`` "beyond_strength"), the run
ends as soon as no body can break again (``end_criterion`` "impact_over"). New defaults: break
during the loading once the strength is reached ("impact_within"), t10 of the whole stressing
("stressing"), the run ends when every rock body is at rest or handed on beyond the bed ("rest"),
cut at its time guard otherwise. Each of ``--points`` points of the preset, taken evenly over its
list (lithology, D, h, seed order), runs once under each, one process at a time, alternating
(old, new, old, new, ...: the machine's load drifts alike on both). Printed per point: the
step loop's CPU time (completed.json ``loop_cpu_s``), steps, simulated time, how the run ended;
then the median and the sum of the new/old CPU ratio and the preset's projected CPU time
(sum over the sample scaled to the preset's points). Writes DIR/bench_defaults_cost.json.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.run.runner import run_scene  # noqa: E402
from workflows.studies.study import load_preset  # noqa: E402

OLD = {"event_rule": "impact", "t10_rule": "beyond_strength", "end_criterion": "impact_over"}
NEW = {}   # the spec's defaults


def _one(point, overrides: dict, out: Path) -> dict:
    kw = point.spec_kwargs()
    kw.update(overrides)
    spec = type(point.make_spec())(**kw)
    res = run_scene(spec, out, timeout_s=point.timeout_s, progress=None)
    done = json.loads((out / "run.json").read_text())
    s = done.get("summary") or {}
    return {"status": res.status, "cpu_s": float((done.get("loop") or {}).get("loop_cpu_s") or done.get("cpu_s") or 0.0),
            "steps": int(done.get("steps") or 0), "sim_time_s": float(done.get("sim_time_s") or 0.0),
            "end_reason": s.get("end_reason"), "n_breakages": sum(1 for _ in open(out / "ledger.csv")) - 1
            if (out / "ledger.csv").is_file() else 0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="quick", choices=("quick", "paper"))
    ap.add_argument("--points", type=int, default=6, help="points of the preset to run (evenly spaced)")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    if a.points < 1:
        ap.error(f"--points must be >= 1, got {a.points}")
    points = load_preset(a.preset).points()
    # evenly over the list, ends included (a stride would pick one height and seed only: the list is
    # lithology x D x h x seed)
    k = min(a.points, len(points))
    sample = [points[round(i * (len(points) - 1) / max(k - 1, 1))] for i in range(k)]
    out = a.out or Path(tempfile.mkdtemp(prefix="bench_defaults_"))
    rows = []
    for p in sample:
        row = {"point": p.name}
        for tag, over in (("old", OLD), ("new", NEW)):
            row[tag] = _one(p, over, out / tag / p.name)
            r = row[tag]
            print(f"{p.name:45s} {tag}: {r['cpu_s']:8.1f} s CPU, {r['steps']:8d} steps, {r['sim_time_s']:.3g} s simulated, "
                  f"{r['status']} ({r['end_reason']}), {r['n_breakages']} breakages", flush=True)
        rows.append(row)
    ratios = [r["new"]["cpu_s"] / r["old"]["cpu_s"] for r in rows if r["old"]["cpu_s"] > 0]
    old_sum, new_sum = sum(r["old"]["cpu_s"] for r in rows), sum(r["new"]["cpu_s"] for r in rows)
    scale = len(points) / len(rows)
    summary = {"preset": a.preset, "n_points_preset": len(points), "n_sampled": len(rows),
               "median_ratio_new_over_old": statistics.median(ratios) if ratios else None,
               "sum_ratio_new_over_old": new_sum / old_sum if old_sum else None,
               "projected_preset_cpu_s_old": old_sum * scale, "projected_preset_cpu_s_new": new_sum * scale,
               "n_cut_new": sum(r["new"]["status"] == "cut" for r in rows), "rows": rows}
    print(f"\n{a.preset}: {len(rows)} of {len(points)} points; CPU new/old: median {summary['median_ratio_new_over_old']:.3g}, "
          f"sum {summary['sum_ratio_new_over_old']:.3g}; projected preset CPU: old {summary['projected_preset_cpu_s_old']:.0f} s, "
          f"new {summary['projected_preset_cpu_s_new']:.0f} s; cut at new defaults: {summary['n_cut_new']}")
    (out / "bench_defaults_cost.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"written: {out / 'bench_defaults_cost.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
