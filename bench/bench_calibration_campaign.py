"""Start-up gain of the drop-weight campaign: N trials in ONE YADE process against N processes.

    .venv/bin/python bench/bench_calibration_campaign.py [--trials 6] [--repeats 3] [--velocity 1.0]

Both sides run the same N trials (limestone, d = 50 mm, seeds 1..N, breakage
enabled, sphere fragments), one after the other on one core:

* ``campaign``: ``workflows.studies.calibration.run_campaign_trials`` with one worker and
  all N trials in one chunk (``yade -x -n campaign.py``: one start-up, then
  ``O.reset()`` + the scene.py code per trial);
* ``separate``: ``workflows.run.runner.run_scene`` per trial (one ``yade -x -n scene.py``
  per trial: N start-ups, plus the single run's VTK and energy.csv writers).

The sides alternate ``--repeats`` times; the script prints the median wall time of
each and the ratio separate / campaign (the gain), and the per-trial start-up
overhead implied, (separate - campaign) / N. 2 noisy shared cores: medians.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.studies import calibration as cal  # noqa: E402
from workflows.run.runner import run_scene  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--velocity", type=float, default=1.0, help="impact velocity, m/s (1.0: Pb ~ 0.5)")
    args = ap.parse_args()
    plan = cal.CampaignPlan(["limestone"], [0.05], np.array([args.velocity]), args.trials, 1).table()
    specs = cal.trial_specs(plan)
    camp, sep = [], []
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        for rep in range(args.repeats):
            t0 = time.perf_counter()
            _, res, _, _, out = cal.run_campaign_trials(plan, Path(tmp) / f"camp{rep}", workers=1,
                                                        max_chunk=args.trials, timeout_s=3600)
            camp.append(time.perf_counter() - t0)
            assert len(out) == 1 and out[0]["ok"] and len(res) == args.trials, out
            t0 = time.perf_counter()
            for i, spec in enumerate(specs):
                r = run_scene(spec, Path(tmp) / f"sep{rep}_{i}", timeout_s=3600)
                assert r.status == "completed", r.message
            sep.append(time.perf_counter() - t0)
            print(f"repeat {rep + 1}: campaign {camp[-1]:.1f} s, separate {sep[-1]:.1f} s", flush=True)
    mc, ms = statistics.median(camp), statistics.median(sep)
    print(f"{args.trials} trials at {args.velocity} m/s, medians of {args.repeats}: one process {mc:.1f} s, "
          f"{args.trials} processes {ms:.1f} s; gain (separate / campaign) = {ms / mc:.2f}; "
          f"start-up saved per trial = {(ms - mc) / args.trials:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
