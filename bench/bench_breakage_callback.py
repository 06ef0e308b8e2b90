"""Cost of the breakage callback, measured side by side in one YADE process.

    .venv/bin/python bench/bench_breakage_callback.py [--repeats 5] [--steps 500]

1. Overhead where nothing breaks: a 0.5 m limestone block resting on a layer of
   72 rock spheres on a fixed slab (tests/yade/fixtures/breakage_testscene.py), the
   callback's PyRunner alternately switched off (``dead``) and on, and, as a
   control, an empty ``PyRunner(command="pass")`` at the same period, ``--steps``
   steps each, ``--repeats`` times in alternating order; prints the median wall
   time per step and the median ratios for callback periods 1, 10 and 100
   (target <= 1.05).
2. One replacement into about 60 fragments, as polyhedra, spheres and clumps: the
   same block at 30 m/s onto the spheres (minimum fragment size 0.05 m gives
   ~60 fragments), stepped to its first breakage; prints the wall time of the
   replacement (sampling, Laguerre cells, clipping, body creation, the callback's
   replace_wall_s, written to breakage.json), and of the whole callback work it causes (that,
   plus the ledger's before/after energies and the time-step update: the
   replacing call and the next, less two ordinary calls), in units of the DEM
   step of the same scene just before the breakage, and the cost per step after it; and the
   cost of one open family's rest check over those fragments (``_at_rest``, refining.py), in
   steps after the breakage.

3. The replacements of a generated rockfall scene (0.5 m hs_sandstone block from 200 m,
   the scene's defaults, 2 ms of simulated time) in steps of that scene.

Steps are taken with ``O.step()``: ``O.run(n, True)`` waits about 40 ms per call in YADE
2023.02a whatever n, which made the 0.2 ms step of the scene of part 2 read as 8 ms in the
5-step chunks measured before (the "270 steps" for one replacement were 270 such chunks'
worth: about 9,000 real steps of that 74-body scene).

Wall times on a shared 2-core machine are noisy: the script alternates and quotes medians.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.run.launcher import launch, log_tail, yade_command, yade_env  # noqa: E402

YADE_SCRIPT = r'''
import sys, time, json, builtins, statistics
sys.path[:0] = [{repo!r}, {repo!r} + "/tests/yade/fixtures"]
import numpy as np
from yade import O
from yade.wrapper import PyRunner
import breakage_testscene as ts
from yade_scripts.breakage.callback import BreakageCallback
from yade_scripts.registry import RockRegistry

REPEATS, STEPS, OUT = {repeats}, {steps}, {out!r}
REPS = {reps!r}
res = {{}}

def steps(n):
    """n steps by O.step(): O.run(n, True) waits about 40 ms per call in YADE 2023.02a whatever n
    (docs/sweeps.md), which made a 0.36 ms step of the scene below read as 8 ms in 5-step chunks."""
    for _ in range(n):
        O.step()

def runner():
    return next(e for e in O.engines if isinstance(e, PyRunner) and e.label == "breakage_runner")

# ---- 1. overhead on a scene where nothing breaks
O.reset()
params = ts.base_params("limestone", {{"period_steps": 1}})
reg = RockRegistry()
ids = ts.build_block_drop(O, reg, params, block_size_m=0.5, speed_m_per_s=0.3, bed_sphere_ratio=0.2)
cb = BreakageCallback(O, params, reg, rng=np.random.default_rng([1, 1]), out_dir={tmp!r} + "/overhead")
builtins.breakage = cb
O.run(1500, True)                      # land and settle on the spheres
r = runner()
control = PyRunner(command="pass", iterPeriod=1, label="control_runner", dead=True)
O.engines = O.engines + [control]
for period in (1, 10, 100):
    r.iterPeriod = period
    control.iterPeriod = period
    on, off, ctl = [], [], []
    for k in range(REPEATS):
        order = ("on", "off", "ctl") if k % 2 == 0 else ("ctl", "off", "on")   # alternate the order
        for state in order:
            r.dead = state != "on"
            control.dead = state != "ctl"
            t0 = time.time(); steps(STEPS); w = (time.time() - t0) / STEPS
            {{"on": on, "off": off, "ctl": ctl}}[state].append(w)
    r.dead, control.dead = False, True
    res[f"period_{{period}}"] = {{"step_on_s": statistics.median(on), "step_off_s": statistics.median(off),
                               "step_pass_runner_s": statistics.median(ctl),
                               "ratio_on_off": statistics.median([a / b for a, b in zip(on, off)]),
                               "ratio_pass_runner_off": statistics.median([a / b for a, b in zip(ctl, off)])}}
res["overhead_breakages"] = len(cb.ledger.ledger)
res["overhead_bodies"] = len(O.bodies)

# ---- 2. one replacement into ~60 fragments, per fragment representation
for rep in REPS:
    O.reset()
    params = ts.base_params("limestone", {{"period_steps": 1, "min_fragment_size_m": 0.05, "representation": rep}})
    reg = RockRegistry()
    ids = ts.build_block_drop(O, reg, params, block_size_m=0.5, speed_m_per_s=30.0, seed=2, bed_sphere_ratio=0.2)
    cb = BreakageCallback(O, params, reg, rng=np.random.default_rng([1, 1]), out_dir={tmp!r} + "/replace_" + rep)
    calls = []                       # wall time of every callback call (the one that replaces, and the next)
    def timed(cb=cb, calls=calls):
        t0 = time.time(); cb(); calls.append((O.iter, len(cb.ledger.ledger), time.time() - t0))
    builtins.breakage = timed
    chunks = []
    while not cb.ledger.ledger and O.iter < 5000:
        t0 = time.time(); steps(5); chunks.append((time.time() - t0) / 5)
    row = cb.ledger.ledger[0]
    step_before = statistics.median(chunks[-8:-1])     # chunks in contact just before the breaking one
    t0 = time.time(); steps(50); step_after = (time.time() - t0) / 50
    members = [i for i in reg.ids()]            # the fragments: one open family's rest check (refining.py)
    cb.params.setdefault("end", {{"rest_speed_m_per_s": 0.05}})   # the test scene's params have no run end
    checks, reads = [], []
    for _ in range(200):       # side by side: the check, and reading every member's state (what it did before)
        t0 = time.time(); cb._at_rest(members, -1); checks.append(time.time() - t0)
        t0 = time.time(); _, v, _ = cb._rock_states(members); bool((np.linalg.norm(v, axis=1) < 0.05).all())
        reads.append(time.time() - t0)
    rest_check, read_all = statistics.median(checks), statistics.median(reads)
    k = next(i for i, c in enumerate(calls) if c[1] > 0)
    plain = statistics.median([c[2] for c in calls[max(0, k - 40):k]])
    whole = calls[k][2] + calls[k + 1][2] - 2 * plain   # the replacing call and the next (its energies), less two plain calls
    res["replacement_" + rep] = {{"n_fragments": row["n_fragments"], "replace_wall_s": cb.replace_wall_s,
                          "step_before_s": step_before, "replace_in_steps": cb.replace_wall_s / step_before,
                          "whole_replacement_s": whole, "whole_in_steps": whole / step_before,
                          "step_after_s": step_after, "step_after_over_before": step_after / step_before,
                          "rest_check_s": rest_check, "rest_check_in_steps": rest_check / step_after,
                          "rest_check_members": len(members), "read_all_s": read_all,
                          "read_all_in_steps": read_all / step_after,
                          "fines_mass_fraction": row["fines_mass_kg"] / row["parent_mass_kg"],
                          "max_density_factor": row["max_density_factor"]}}
with open(OUT, "w") as fh:
    json.dump(res, fh, indent=1)
'''


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--representations", nargs="+", default=["polyhedron", "sphere", "clump"],
                    choices=["polyhedron", "sphere", "clump"])
    ap.add_argument("--no-rockfall", dest="rockfall", action="store_false",
                    help="skip part 3 (the replacements of a generated rockfall scene, about a minute)")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.json"
        script = Path(tmp) / "bench_breakage.py"
        script.write_text(YADE_SCRIPT.format(repo=str(REPO), repeats=a.repeats, steps=a.steps, out=str(out), tmp=tmp,
                                             reps=tuple(a.representations)))
        run = launch(yade_command(script, 1), tmp, Path(tmp) / "log.txt", env=yade_env(1))
        if run.exit_code != 0 or not out.is_file():
            print(log_tail(Path(tmp) / "log.txt", 6000), file=sys.stderr)
            return 1
        res = json.loads(out.read_text())
    for p in ("period_1", "period_10", "period_100"):
        r = res[p]
        print(f"overhead, callback every {p.split('_')[1]:>3} steps: on {r['step_on_s'] * 1e3:.3f} ms/step, "
              f"off {r['step_off_s'] * 1e3:.3f} ms/step, ratio on/off (median) {r['ratio_on_off']:.3f} "
              f"(target <= 1.05); an empty PyRunner('pass') at that period: {r['ratio_pass_runner_off']:.3f}")
    print(f"  (scene: {res['overhead_bodies']} bodies, breakages during the overhead run: {res['overhead_breakages']})")
    for rep in a.representations:
        r = res["replacement_" + rep]
        print(f"one replacement into {r['n_fragments']} {rep} fragments: {r['replace_wall_s']:.2f} s = "
              f"{r['replace_in_steps']:.0f} DEM steps of the scene before it ({r['step_before_s'] * 1e3:.2f} ms/step) "
              f"for the fragments (sampling, cells, clipping, bodies); with the ledger's energies and the time "
              f"step: {r['whole_replacement_s']:.2f} s = {r['whole_in_steps']:.0f} steps; after it a step costs "
              f"{r['step_after_over_before']:.2f} x as much; fines {r['fines_mass_fraction']:.0%} of the mass; "
              f"largest density factor {r['max_density_factor']:.2f}")
        print(f"  a family's rest check over its {r['rest_check_members']} pieces (refining.py _at_rest, once per "
              f"callback call while the family is open): {r['rest_check_s'] * 1e6:.0f} us = "
              f"{r['rest_check_in_steps']:.4f} of a step after the breakage (median of 200); reading every "
              f"piece's state instead: {r['read_all_s'] * 1e6:.0f} us = {r['read_all_in_steps']:.4f} of a step")
    if a.rockfall:
        rockfall_replacement(a)
    return 0


def rockfall_replacement(a):
    """3. The replacements of a generated rockfall scene (breakage on, the scene's defaults: the
    default D/10 bed of about 9,000 spheres), in steps of that scene: a 0.5 m hs_sandstone block
    from 200 m, 2 ms of simulated time (its first breakage, into some 100 fragments, and the
    first re-breakages); the mean step is the loop's wall time without the replacements."""
    import pandas as pd

    from workflows.run.rundir import read_run_json
    from workflows.run.runner import run_scene
    from workflows.scene.specs import RockfallSpec

    spec = RockfallSpec("hs_sandstone", 0.5, 200.0, 1, breakage_enabled=True, max_time_s=0.002, vtk_frames=0)
    with tempfile.TemporaryDirectory() as tmp:
        res = run_scene(spec, Path(tmp) / "run", timeout_s=3600)
        if res.status != "completed":
            print(f"rockfall run failed: {res.message}", file=sys.stderr)
            return
        info = read_run_json(res.run_dir)
        led = pd.read_csv(res.run_dir / "ledger.csv")
        led["replace_wall_s"] = json.loads((res.run_dir / "breakage.json").read_text())["replace_wall_s_each"]
    loop = info["loop"]
    step = (loop["loop_wall_s"] - led["replace_wall_s"].sum()) / loop["loop_steps"]
    first = led.iloc[0]
    print(f"rockfall scene ({loop['n_bodies']} bodies, {loop['loop_steps']} steps, {step * 1e3:.2f} ms a step without "
          f"the replacements): the block's replacement into {int(first['n_fragments'])} fragments {first['replace_wall_s']:.2f} s "
          f"= {first['replace_wall_s'] / step:.0f} steps; all {len(led)} replacements (median "
          f"{led['n_fragments'].median():.0f} fragments) {led['replace_wall_s'].sum():.2f} s = "
          f"{led['replace_wall_s'].sum() / step:.0f} steps, median {led['replace_wall_s'].median() / step:.1f} steps each")


if __name__ == "__main__":
    sys.exit(main())
