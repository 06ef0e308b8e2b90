"""Many drop-weight trials in ONE YADE process (runs inside YADE; stdlib + numpy + yade).

``rockfrag calibrate`` writes, into a chunk directory, ``campaign.json``::

    {"trials": [{"key": "limestone_d0.05_l2_t07", "params": {...}}, ...]}

(each ``params`` exactly the ``params.json`` of a single drop-weight run,
``DropWeightSpec.to_params()``), ``scene_template.py`` (the generated single-run
``scene.py`` of those trials, ``workflows.scene.scriptgen.scene_script``; it does not
depend on the velocity or the seed) and ``campaign.py``, and runs
``yade -j1 -x -n campaign.py`` there. For each trial, :func:`run_trial` makes
``trials/<key>/`` with that trial's ``params.json`` and ``scene.py``, resets the
scene (``O.reset()``) and runs the very code of ``scene.py`` (its ``main()``) in
that directory. So a trial IS a single run (``yade -x -n scene.py`` in its
directory re-runs it alone) and writes the single run's files there
(fragments.csv, energy.csv, ledger.csv, events.csv, fines.csv, breakage.json,
completed.json); only the YADE start-up is shared.

Outputs in the chunk directory (rewritten atomically after every trial, so a
killed campaign resumes at the first missing trial):

* ``trial_results.csv``: one row per trial (:data:`RESULT_COLUMNS`);
* ``trial_fragments.csv``: key, volume_m3, generation of every rock body at the end;
* ``trial_fines.csv``: key, class_upper_m, mass_kg (the callback's fines records);
* ``campaign_done.json`` when every trial is done (with the wall times);
* ``running_trial.txt`` / ``crashes.json``: the trial in progress, and how often a
  trial took the process down (YADE itself crashing); the host relaunches a
  crashed chunk, and a trial that crashed :data:`MAX_CRASHES` times is recorded
  as failed.
"""
from __future__ import annotations

import csv
import io
import json
import os
import time

from yade import O

from . import runtime

#: a trial that crashed the YADE process this many times is recorded as failed and skipped
MAX_CRASHES = 2

RESULT_COLUMNS = ["key", "seed", "velocity_m_per_s", "broke", "n_breakage_events", "event_specific_energy_j_per_kg",
                  "n_stressing_events", "t10", "n_fragments", "initial_mass_kg", "fines_mass_kg",
                  "largest_fragment_mass_kg", "mass_rel_error", "end_reason", "steps", "sim_time_s", "wall_s",
                  "t10_stressing"]


def _write_csv(path: str, columns, rows) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else (repr(float(r[k])) if isinstance(r.get(k), float) else r[k]))
                    for k in columns})
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(buf.getvalue())
    os.replace(tmp, path)


def _read_csv(path: str) -> list:
    if not os.path.exists(path):
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _write_text(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _clear_previous_trial(ns: dict) -> None:
    """Drop the previous trial's engines, bodies and Python objects before O.reset().

    Seen: ``malloc(): unaligned fastbin chunk detected`` aborts a few steps into a
    later trial of a chunk; releasing the old scene's Python-side objects (the
    PyRunner callables that hold bodies and interactions) before the reset is a
    precaution. The host relaunches a crashed chunk anyway (it resumes).
    """
    import gc

    O.pause()
    O.engines = []
    for name in ("rock_contacts", "breakage"):
        ns.pop(name, None)
    O.interactions.clear()
    O.bodies.clear()
    gc.collect()


def run_trial(key: str, params: dict, scene_text: str, trial_dir: str) -> tuple:
    """Run one trial as its own scene.py in ``trial_dir``; returns (result row, fragments, fines)."""
    import __main__

    t0 = time.time()
    os.makedirs(trial_dir, exist_ok=True)
    _write_text(os.path.join(trial_dir, "params.json"), json.dumps(params, indent=2, sort_keys=True) + "\n")
    _write_text(os.path.join(trial_dir, "scene.py"), scene_text)
    body = scene_text.rsplit("runtime.execute(main)", 1)[0]   # define main() without running it
    cwd = os.getcwd()
    os.chdir(trial_dir)
    try:
        for stale in ("completed.json", "failed.json"):
            if os.path.exists(stale):
                os.remove(stale)
        ns = __main__.__dict__   # PyRunner commands are evaluated in __main__, as in scene.py
        _clear_previous_trial(ns)
        O.reset()
        exec(compile(body, os.path.join(trial_dir, "scene.py"), "exec"), ns)
        ns["main"]()
    finally:
        os.chdir(cwd)
    return collect_trial(key, params, trial_dir, time.time() - t0)


def collect_trial(key: str, params: dict, trial_dir: str, wall_s: float) -> tuple:
    """The result row, fragments and fines of a finished trial, from its directory."""
    with open(os.path.join(trial_dir, "completed.json")) as fh:
        done = json.load(fh)
    frag_rows = _read_csv(os.path.join(trial_dir, "fragments.csv"))
    ledger = _read_csv(os.path.join(trial_dir, "ledger.csv"))
    events = _read_csv(os.path.join(trial_dir, "events.csv"))
    fines = _read_csv(os.path.join(trial_dir, "fines.csv"))
    summary = {}
    bj = os.path.join(trial_dir, "breakage.json")
    if os.path.exists(bj):
        with open(bj) as fh:
            summary = json.load(fh)
    families = _read_csv(os.path.join(trial_dir, "families.csv")) if os.path.exists(
        os.path.join(trial_dir, "families.csv")) else []
    masses = [float(r["mass_kg"]) for r in frag_rows]
    gen0 = [float(e["specific_energy_j_per_kg"]) for e in events if int(float(e["generation"])) == 0]
    first = sorted(ledger, key=lambda r: float(r["time_s"]))[0] if ledger else None
    m0 = float(summary.get("initial_rock_mass_kg", sum(masses)))
    row = {
        "key": key, "seed": params["seed"], "velocity_m_per_s": params["impact_velocity_m_per_s"],
        "broke": int(bool(ledger)), "n_breakage_events": len(ledger),
        "event_specific_energy_j_per_kg": max(gen0) if gen0 else None,
        "n_stressing_events": len(events),
        "t10": float(first["t10"]) if first is not None else None,
        "n_fragments": len(frag_rows), "initial_mass_kg": m0,
        "fines_mass_kg": float(summary.get("fines_mass_kg", 0.0)),
        "largest_fragment_mass_kg": max(masses) if masses else 0.0,
        "mass_rel_error": float(summary.get("mass_rel_error", 0.0)),
        "end_reason": (done.get("summary") or {}).get("end_reason"), "steps": done.get("steps"),
        "sim_time_s": done.get("sim_time_s"), "wall_s": wall_s,
        # Eq. 9's t10 of the particle's whole stressing: its family's target (the default t10 rule,
        # yade_scripts/breakage/refining.py), else that of its breakage (a whole event under "impact")
        "t10_stressing": (float(families[0]["family_target_t10"]) if families else
                          (float(first["t10"]) if first is not None else None)),
    }
    frags = [{"key": key, "volume_m3": r["volume_m3"], "generation": r["generation"]} for r in frag_rows]
    fines_rows = [{"key": key, "class_upper_m": f["class_upper_m"], "mass_kg": f["mass_kg"]} for f in fines]
    return row, frags, fines_rows


def main(config_path: str = "campaign.json") -> None:
    t_wall0 = time.time()
    with open(config_path) as fh:
        cfg = json.load(fh)
    with open("scene_template.py") as fh:
        scene_text = fh.read()
    results = _read_csv("trial_results.csv")
    frags = _read_csv("trial_fragments.csv")
    fines = _read_csv("trial_fines.csv")
    done = {r["key"] for r in results}
    frags = [r for r in frags if r["key"] in done]   # drop rows of a trial killed before its result row
    fines = [r for r in fines if r["key"] in done]
    # rows of a trial killed half-way cannot be in the files (written after each whole trial)
    # a trial that killed the process (a crash inside YADE) left its key in running_trial.txt:
    # count it; after MAX_CRASHES it is recorded as failed instead of being run again
    crashes = {}
    if os.path.exists("crashes.json"):
        with open("crashes.json") as fh:
            crashes = json.load(fh)
    if os.path.exists("running_trial.txt"):
        with open("running_trial.txt") as fh:
            k_crash = fh.read().strip()
        if k_crash and k_crash not in done:
            crashes[k_crash] = crashes.get(k_crash, 0) + 1
            _write_text("crashes.json", json.dumps(crashes, indent=1))
    for t in cfg["trials"]:
        if t["key"] not in done and crashes.get(t["key"], 0) >= MAX_CRASHES:
            results.append({"key": t["key"], "seed": t["params"]["seed"],
                            "velocity_m_per_s": t["params"]["impact_velocity_m_per_s"],
                            "end_reason": f"failed: YADE crashed {crashes[t['key']]} times in this trial "
                                          f"(see log.txt)", "wall_s": 0.0})
            done.add(t["key"])
    _write_csv("trial_results.csv", RESULT_COLUMNS, results)
    todo = [t for t in cfg["trials"] if t["key"] not in done]
    print(f"rockfrag-progress: campaign: {len(cfg['trials'])} trials, {len(done)} done before, {len(todo)} to run",
          flush=True)
    for k, t in enumerate(todo):
        tdir = os.path.join(os.getcwd(), "trials", t["key"])
        t_start = time.time()
        _write_text("running_trial.txt", t["key"])
        try:
            row, fr, fi = run_trial(t["key"], t["params"], scene_text, tdir)
        except Exception as exc:  # noqa: BLE001 - one bad trial must not stop the campaign
            import traceback
            tb = traceback.format_exc()
            print(tb, flush=True)
            _write_text(os.path.join(tdir, "failed.json"), json.dumps({"status": "failed", "error": str(exc),
                                                                      "traceback": tb}, indent=2))
            row = {"key": t["key"], "seed": t["params"]["seed"], "velocity_m_per_s": t["params"]["impact_velocity_m_per_s"],
                   "end_reason": f"failed: {type(exc).__name__}: {exc}"[:300], "wall_s": time.time() - t_start}
            fr, fi = [], []
        results.append(row)
        frags.extend(fr)
        fines.extend(fi)
        # fragments and fines first, results last: a key in trial_results.csv means its rows are complete
        _write_csv("trial_fragments.csv", ["key", "volume_m3", "generation"], frags)
        _write_csv("trial_fines.csv", ["key", "class_upper_m", "mass_kg"], fines)
        _write_csv("trial_results.csv", RESULT_COLUMNS, results)
        print(f"rockfrag-progress: trial {k + 1}/{len(todo)} {t['key']} broke={row.get('broke')} "
              f"n_fragments={row.get('n_fragments')} wall_s={row['wall_s']:.1f}", flush=True)
    _write_text("running_trial.txt", "")
    out = {"status": "completed", "trials": len(cfg["trials"]), "run_now": len(todo), "crashes": crashes,
           "wall_s": time.time() - t_wall0, "versions": runtime.versions()}
    tmp = f"campaign_done.json.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(out, fh, indent=2)
    os.replace(tmp, "campaign_done.json")
