"""The paper grid's cost and error: its default fidelity against the old polyhedral one, at the grid's corners.

    .venv/bin/python bench/bench_paper_grid.py --out DIR [--workers 2] [--seeds 1] [--timeout-s 14400]

Corners of Table 4 (data/paper_grid.toml): D in {0.5, 4} m x h in {1, 200} m x the stiffest
and the softest lithology (hs_sandstone, E = 52 GPa; ls_sandstone, 19.9 GPa), breakage on,
each at two fidelities, run side by side (``--workers`` YADE processes at a time, old and
new of a corner next to each other):

* **old**: :data:`OLD_FIDELITY`, the defaults before the speed work: polyhedral fragments,
  time step 0.3 of the P-wave step with the overlap bound at the impact speed, every run to
  rest or to 2 D / v_impact;
* **new**: the ``[fidelity]`` of ``data/sweeps/paper.toml`` over the scene's current
  defaults, i.e. what ``rockfrag study --preset paper`` runs.

Printed per corner: wall time and CPU time of each run (whole ``rockfrag`` run: YADE start,
bed, stepping, outputs; CPU from inside YADE), steps, why it ended; the new default's
error against the old (same seed, so same block and draws until they diverge): E1 (largest
specific stressing energy of the intact block, J/kg, relative), Br, fines fraction of the
block's mass and largest fragment's mass fraction (absolute differences). Then the
projected wall time of the whole preset (288 runs on 2 cores): the new fidelity also runs
at D = 0.5 m and h = 4, 25 and 100 m (:data:`PROJECTION_HEIGHTS_M`), and the CPU time per run
is interpolated in log h between the heights measured, per lithology (the scene is
self-similar in D; limestone, 20 GPa, taken as ls_sandstone), summed over the grid and its
seeds and divided by 2 workers (:func:`project_grid_s`).

Runs are kept in DIR/<old|new>/<corner>_s<seed>/ and reused when complete with the same
inputs (``--fresh`` re-runs them); the table says which were run in this invocation. The
machine is shared: CPU seconds are the cost to compare, wall seconds depend on the load.

An old run at h = 1 m takes 2 D / v_impact = 0.23 s (D = 0.5 m) to 1.8 s (D = 4 m) of
simulated time, about 141,000 steps, an hour or more of CPU each here. ``--old-cap-s-per-m
C`` ends the old runs at C x D seconds of simulated time instead (when earlier): their
wall time, CPU time and steps are then projected to the full run by the ratio of its
steps (the cost per step after the impact is that of the bed), marked "p", and the errors
are taken against the cut run (the impact and any breakage are long over by then: check
its end against the new run's).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.analysis.run_measures import measure  # noqa: E402
from workflows.run.rundir import read_run_json  # noqa: E402
from workflows.run.runner import run_scene  # noqa: E402
from workflows.scene.specs import RockfallSpec  # noqa: E402

#: the fidelity of the paper preset before the speed work (then the scene's defaults)
OLD_FIDELITY = {"breakage_enabled": True, "fragment_representation": "polyhedron", "end_criterion": "max_time",
                "timestep_safety": 0.3, "timestep_overlap_speed": "impact", "fragment_volume_tol": 1e-3,
                "bed_size_ratio": 10.0, "bed_extent_factor": 3.0, "bed_depth_factor": 1.0,
                "bed_far_field": "omitted", "breakage_period_steps": 1, "overlap_per_step_fraction": 0.002,
                # settings the old fidelity does not use, pinned so that its runs stay the same runs
                "polyhedron_above_fraction": 0.3, "small_fragment_representation": "sphere", "clump_max_spheres": 5,
                "end_rest_speed_fraction": 0.02, "end_checks": 2, "end_energy_factor": 10.0, "end_peak_fraction": 0.5,
                "collider_verlet_dist": -0.5}
LITHOLOGIES = ("hs_sandstone", "ls_sandstone")     # stiffest and softest of data/materials.toml
SIZES_M = (0.5, 4.0)
HEIGHTS_M = (1.0, 200.0)
#: heights inside the grid run at D = 0.5 m with the new fidelity only, for the projection
PROJECTION_HEIGHTS_M = (4.0, 25.0, 100.0)


def new_fidelity() -> dict:
    """The [fidelity] table of data/sweeps/paper.toml (what the paper preset runs)."""
    with open(REPO / "data" / "sweeps" / "paper.toml", "rb") as fh:
        return dict(tomllib.load(fh).get("fidelity", {}))


def corner_name(lith, D, h, seed) -> str:
    return f"{lith}_D{D:g}_h{h:g}_s{seed}"


def run_one(fid_name: str, fidelity: dict, lith, D, h, seed, out: Path, timeout_s, fresh: bool,
            old_cap_s_per_m: float | None = None, run: bool = True) -> dict | None:
    """Run one corner (or reuse its completed run) and return its row; ``run=False``: only read
    a completed run with the same inputs (None if there is none)."""
    spec = RockfallSpec(lith, D, h, seed, **fidelity)
    full_max_time = spec.to_params()["max_time_s"]
    if fid_name == "old" and old_cap_s_per_m:      # simulated time cut (module doc): cost projected to the full run
        spec = spec.replace(max_time_s=min(full_max_time, old_cap_s_per_m * D))
    run_dir = out / fid_name / corner_name(lith, D, h, seed)
    info = read_run_json(run_dir) or {}
    done = info.get("spec") or {}
    want = spec.to_dict()
    # a run made before a setting existed is the same run if that setting is pinned to the old behaviour
    same = all(done.get(k) == v for k, v in want.items() if k in done) and all(
        k in done or (fid_name == "old" and k in OLD_FIDELITY) for k in want)
    reused = info.get("status") == "completed" and same and not fresh
    if not reused:
        if not run:
            return None
        res = run_scene(spec, run_dir, force=True, timeout_s=timeout_s)
        info = res.info
    row = {"fidelity": fid_name, "lithology": lith, "D_m": D, "h_m": h, "seed": seed, "run_dir": str(run_dir),
           "status": info.get("status"), "message": info.get("message", ""), "reused": reused,
           "wall_s": info.get("wall_s"), "cpu_s": info.get("cpu_s"), "steps": info.get("steps"),
           "sim_time_s": info.get("sim_time_s"), "end_reason": (info.get("summary") or {}).get("end_reason"),
           "full_max_time_s": full_max_time, "max_time_s": spec.to_params()["max_time_s"]}
    # a run cut short of the old default end: its cost scaled by the steps the full run would take
    cut = (row["end_reason"] == "max_time" and row["max_time_s"] < full_max_time)
    row["projected"] = bool(cut)
    if cut and info.get("dt_s") and info.get("steps"):
        f = (full_max_time / info["dt_s"]) / info["steps"]
        row["wall_s"], row["cpu_s"] = [x * f if x else x for x in (row["wall_s"], row["cpu_s"])]
        row["steps"] = int(full_max_time / info["dt_s"])
    if row["status"] == "completed":
        m = measure(run_dir)
        b = json.loads((run_dir / "breakage.json").read_text()) if (run_dir / "breakage.json").is_file() else {}
        row.update(E1_j_per_kg=m["e_event_j_per_kg"], Br=m["Br"], largest_fraction=m["largest_fragment_fraction"],
                   fines_fraction=(b["fines_mass_kg"] / b["initial_rock_mass_kg"]) if b else math.nan)
    return row


def _f(x, spec=".3g"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def project_grid_s(rows: list[dict], workers: int = 2) -> float | None:
    """Wall time (s) of the whole paper preset from the new fidelity's CPU time per run (module doc).

    The scene is self-similar in D (bed, block, time step and contact durations all scale
    with D; E1 is the same at D = 0.5 and 4 m): the cost depends on h and the lithology.
    Per lithology (limestone, 20 GPa, as ls_sandstone), log CPU is interpolated piecewise
    linearly in log h between the heights measured (medians over D and seeds).
    """
    import numpy as np

    with open(REPO / "data" / "paper_grid.toml", "rb") as fh:
        grid = tomllib.load(fh)
    with open(REPO / "data" / "sweeps" / "paper.toml", "rb") as fh:
        n_seeds = int(tomllib.load(fh)["replicates"]["count"])
    total = 0.0
    for lith in grid["lithologies"]:
        ref = lith if lith in LITHOLOGIES else "ls_sandstone"
        c = {}
        for r in rows:
            if r["fidelity"] == "new" and r["lithology"] == ref and r["status"] == "completed" and r["cpu_s"]:
                c.setdefault(r["h_m"], []).append(r["cpu_s"])
        if len(c) < 2:
            return None
        hs = sorted(c)
        lh, lc = np.log(hs), np.log([float(np.median(c[h])) for h in hs])
        for h in grid["height_m"]:
            total += n_seeds * len(grid["block_size_m"]) * float(np.exp(np.interp(math.log(h), lh, lc)))
    return total / workers


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="directory of the runs (reused when complete)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--timeout-s", type=float, default=14400.0, help="wall-time limit of one run")
    ap.add_argument("--only", choices=("old", "new"), help="run one fidelity only (the table shows what exists)")
    ap.add_argument("--fresh", action="store_true", help="re-run completed runs too")
    ap.add_argument("--report-only", action="store_true", help="run nothing: the table of the runs present")
    ap.add_argument("--old-cap-s-per-m", type=float, default=None,
                    help="end the old runs at this many seconds of simulated time per metre of D (if before "
                         "2 D / v_impact) and project their cost to the full run from their steps")
    a = ap.parse_args(argv)
    out = Path(a.out).resolve()
    fids = {"old": OLD_FIDELITY, "new": new_fidelity()}
    tasks = [(name, fids[name], lith, D, h, s) for lith in LITHOLOGIES for D in SIZES_M for h in HEIGHTS_M
             for s in a.seeds for name in ("new", "old") if a.only in (None, name) and not a.report_only]
    if a.only in (None, "new") and not a.report_only:
        tasks += [("new", fids["new"], lith, SIZES_M[0], h, s) for lith in LITHOLOGIES for h in PROJECTION_HEIGHTS_M
                  for s in a.seeds]
    t0 = time.time()
    with ThreadPoolExecutor(max_workers=a.workers) as pool:
        rows = list(pool.map(lambda t: run_one(*t, out, a.timeout_s, a.fresh, a.old_cap_s_per_m), tasks))
    for other in [f for f in ("new", "old") if a.report_only or (a.only and f != a.only)]:
        for lith in LITHOLOGIES:       # completed runs of what was not run now, for the table (never run here)
            for D in SIZES_M:
                for h in HEIGHTS_M + (PROJECTION_HEIGHTS_M if other == "new" and D == SIZES_M[0] else ()):
                    for s in a.seeds:
                        row = run_one(other, fids[other], lith, D, h, s, out, a.timeout_s, False,
                                      a.old_cap_s_per_m, run=False)
                        if row is not None:
                            rows.append(row)
    (out / "bench_paper_grid.json").write_text(json.dumps({"rows": rows, "old_fidelity": OLD_FIDELITY,
                                                            "new_fidelity": fids["new"]}, indent=1, default=str))
    print(f"new fidelity (data/sweeps/paper.toml over the scene defaults): {fids['new']}")
    print(f"old fidelity: {OLD_FIDELITY}\n")
    print("corner                         | old: wall s  cpu s   steps  end      | new: wall s  cpu s  steps  end"
          "         | cpu old/new | E1 rel err |  dBr   | d fines | d largest")
    by = {(r["fidelity"], r["lithology"], r["D_m"], r["h_m"], r["seed"]): r for r in rows}
    for lith in LITHOLOGIES:
        for D in SIZES_M:
            for h in sorted(HEIGHTS_M + (PROJECTION_HEIGHTS_M if D == SIZES_M[0] else ())):
                for s in a.seeds:
                    o, n = by.get(("old", lith, D, h, s), {}), by.get(("new", lith, D, h, s), {})
                    ok = o.get("status") == "completed" and n.get("status") == "completed"
                    ratio = o["cpu_s"] / n["cpu_s"] if ok and o.get("cpu_s") and n.get("cpu_s") else None
                    e1 = (n["E1_j_per_kg"] / o["E1_j_per_kg"] - 1.0) if ok and o.get("E1_j_per_kg") else None
                    diff = {k: (n[k] - o[k]) if ok else None for k in ("Br", "fines_fraction", "largest_fraction")}

                    def cell(r):
                        if not r:
                            return "not run".ljust(34)
                        if r["status"] != "completed":
                            return f"{r['status']}: {r['message'][:26]}".ljust(34)
                        mark = ("p" if r.get("projected") else "") + ("*" if r["reused"] else "")
                        return (f"{_f(r['wall_s'], '8.0f')}{mark:1} {_f(r['cpu_s'], '7.0f')} {_f(r['steps'], '7d')} "
                                f"{(r['end_reason'] or '')[:11]:11}")
                    print(f"{corner_name(lith, D, h, s):30} | {cell(o)} | {cell(n)} | {_f(ratio, '11.1f')} | "
                          f"{_f(e1, '+10.1%')} | {_f(diff['Br'], '+6.3f')} | {_f(diff['fines_fraction'], '+7.3f')} | "
                          f"{_f(diff['largest_fraction'], '+9.3f')}")
    print("(* reused: completed in an earlier invocation with the same inputs; p: cut at --old-cap-s-per-m x D of "
          "simulated time, wall, CPU and steps projected to the full 2 D / v_impact; errors against the cut run; "
          "wall s depends on the machine's load)")
    for name in ("new", "old"):
        cpu = [r["cpu_s"] for r in rows if r["fidelity"] == name and r["status"] == "completed" and r.get("cpu_s")]
        if cpu:
            print(f"{name}: median CPU per corner run {sorted(cpu)[len(cpu) // 2]:.0f} s over {len(cpu)} runs")
    proj = project_grid_s(rows, workers=2)
    if proj is not None:
        print(f"projected paper preset (288 runs, new fidelity, 2 workers): {proj / 3600:.2f} h "
              f"({proj / 288 * 2:.0f} s of CPU per run on average; target 2.5 h)")
    print(f"bench wall time: {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
