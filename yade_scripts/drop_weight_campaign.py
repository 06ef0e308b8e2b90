"""Many drop-weight trials in ONE YADE process (runs inside YADE; stdlib + numpy + yade).

``rockfrag calibrate`` writes ``campaign.json`` into a chunk directory and runs
``yade -j1 -x -n campaign.py`` there; ``campaign.py`` calls :func:`main`.
``campaign.json``::

    {"functors": {"bound": [...], "ig2": [...], "ip2": [...], "law2": [...]},
     "trials": [{"key": "limestone_d0.05_l2_t07", "params": {...}}, ...]}

where each ``params`` is exactly the ``params.json`` of a single drop-weight run
(``DropWeightSpec.to_params()``) and ``functors`` is
``workflows.scriptgen.functors(params)``. Each trial is built in a fresh scene
(``O.reset()``) by the same builders, contact law, time step, guards, monitor
and breakage callback, in the same order and with the same random streams
(``default_rng([seed, 0])`` for the shape, ``[seed, 1]`` for breakage) as the
generated single-run ``scene.py``, so a trial reproduces ``rockfrag run
drop-weight`` with the same spec; only the writers of the single run (VTK,
energy.csv) are left out.

Outputs in the chunk directory (rewritten atomically after every trial, so a
killed campaign resumes at the first missing trial):

* ``trial_results.csv``: one row per trial (:data:`RESULT_COLUMNS`);
* ``trial_fragments.csv``: key, volume_m3, generation of every rock body at the end;
* ``trial_fines.csv``: key, class_upper_m, mass_kg (the callback's fines records);
* ``trials/<key>/``: the callback's own ledger.csv, events.csv, fines.csv, breakage.json;
* ``campaign_done.json`` when every trial is done (with the wall times).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import time

import numpy
import yade
from yade import O
from yade import wrapper as W

from . import contact, drop_weight, runtime, timestep
from .breakage_callback import BreakageCallback
from .registry import RockRegistry

RESULT_COLUMNS = ["key", "seed", "velocity_m_per_s", "broke", "n_breakage_events", "event_specific_energy_j_per_kg",
                  "n_stressing_events", "t10", "n_fragments", "initial_mass_kg", "fines_mass_kg",
                  "largest_fragment_mass_kg", "mass_rel_error", "end_reason", "steps", "sim_time_s", "wall_s"]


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


def run_trial(params: dict, functors: dict, trial_dir: str) -> tuple:
    """One drop-weight trial in a fresh scene; returns (result row, fragments, fines)."""
    t0 = time.time()
    O.reset()
    yade.log.setLevel("Polyhedra_support.cpp", yade.log.ERROR)
    rng = numpy.random.default_rng([params["seed"], 0])  # stream 0: shapes (as scene.py)
    registry = RockRegistry()
    drop_weight.add_anvil(params)
    rock_id = drop_weight.add_particle(params, registry, rng)
    ball = params["impactor"] == "ball"
    ball_id = drop_weight.add_ball(params, rock_id) if ball else None
    rock_contacts = contact.RockContactLaw(params, registry)
    # PyRunner commands are evaluated in __main__ (the campaign.py script)
    import __main__
    __main__._campaign_rock_contacts = rock_contacts

    def make(names):
        return [getattr(W, n)() for n in names]

    O.engines = [
        W.ForceResetter(),
        W.InsertionSortCollider(make(functors["bound"])),
        W.InteractionLoop(make(functors["ig2"]), make(functors["ip2"]), make(functors["law2"])),
        W.PyRunner(command="_campaign_rock_contacts()", iterPeriod=1, label="rock_contact_runner"),
        W.NewtonIntegrator(gravity=(0.0, 0.0, -params["gravity_m_per_s2"]), damping=0.0),
    ]
    breakage = None
    if params["breakage"]["enabled"]:
        os.makedirs(trial_dir, exist_ok=True)
        breakage = BreakageCallback(O, params, registry, rng=numpy.random.default_rng([params["seed"], 1]),
                                    out_dir=trial_dir)
        __main__._campaign_breakage = breakage
        O.engines = O.engines + [W.PyRunner(command="_campaign_breakage()",
                                            iterPeriod=params["breakage"]["period_steps"], label="breakage_runner")]
    O.trackEnergy = True
    timestep.set_timestep(O, params, registry)
    monitor = drop_weight.DropWeightMonitor(params, impactor_id=ball_id if ball else rock_id)
    period = params["output"]["record_period_steps"]
    m0 = math.fsum(O.bodies[i].state.mass for i in registry.ids())
    while True:
        O.run(period, True)
        runtime.check_state(O, registry, params)
        if monitor.update():
            break
    ledger, events, fines = [], [], []
    summary = {}
    if breakage is not None:
        breakage.finish()
        ledger, events, fines = breakage.ledger.ledger, breakage.ledger.events, breakage.ledger.fines
        summary = breakage.summary()
    key = params["_trial_key"]
    frags = [{"key": key, "volume_m3": registry[i].volume_m3, "generation": registry[i].generation}
             for i in registry.ids()]
    masses = [O.bodies[i].state.mass for i in registry.ids()]
    gen0 = [e for e in events if int(e.get("generation", 0)) == 0]
    first = sorted(ledger, key=lambda r: float(r["time_s"]))[0] if ledger else None
    row = {
        "key": key, "seed": params["seed"], "velocity_m_per_s": params["impact_velocity_m_per_s"],
        "broke": int(bool(ledger)), "n_breakage_events": len(ledger),
        "event_specific_energy_j_per_kg": max((float(e["specific_energy_j_per_kg"]) for e in gen0), default=None),
        "n_stressing_events": len(events),
        "t10": float(first["t10"]) if first is not None else None,
        "n_fragments": len(registry), "initial_mass_kg": m0,
        "fines_mass_kg": float(summary.get("fines_mass_kg", 0.0)),
        "largest_fragment_mass_kg": max(masses) if masses else 0.0,
        "mass_rel_error": float(summary.get("mass_rel_error", 0.0)),
        "end_reason": monitor.summary.get("end_reason"), "steps": O.iter, "sim_time_s": O.time,
        "wall_s": time.time() - t0,
    }
    fines_rows = [{"key": key, "class_upper_m": f["class_upper_m"], "mass_kg": f["mass_kg"]} for f in fines]
    return row, frags, fines_rows


def main(config_path: str = "campaign.json") -> None:
    t_wall0 = time.time()
    with open(config_path) as fh:
        cfg = json.load(fh)
    results = _read_csv("trial_results.csv")
    frags = _read_csv("trial_fragments.csv")
    fines = _read_csv("trial_fines.csv")
    done = {r["key"] for r in results}
    frags = [r for r in frags if r["key"] in done]   # drop rows of a trial killed before its result row
    fines = [r for r in fines if r["key"] in done]
    # rows of a trial killed half-way cannot be in the files (written after each whole trial)
    todo = [t for t in cfg["trials"] if t["key"] not in done]
    print(f"rockfrag-progress: campaign: {len(cfg['trials'])} trials, {len(done)} done before, {len(todo)} to run",
          flush=True)
    for k, t in enumerate(todo):
        params = dict(t["params"])
        params["_trial_key"] = t["key"]
        row, fr, fi = run_trial(params, cfg["functors"], os.path.join("trials", t["key"]))
        results.append(row)
        frags.extend(fr)
        fines.extend(fi)
        # fragments and fines first, results last: a key in trial_results.csv means its rows are complete
        _write_csv("trial_fragments.csv", ["key", "volume_m3", "generation"], frags)
        _write_csv("trial_fines.csv", ["key", "class_upper_m", "mass_kg"], fines)
        _write_csv("trial_results.csv", RESULT_COLUMNS, results)
        print(f"rockfrag-progress: trial {k + 1}/{len(todo)} {t['key']} broke={row['broke']} "
              f"n_fragments={row['n_fragments']} wall_s={row['wall_s']:.1f}", flush=True)
    out = {"status": "completed", "trials": len(cfg["trials"]), "run_now": len(todo),
           "wall_s": time.time() - t_wall0, "versions": runtime.versions()}
    tmp = f"campaign_done.json.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(out, fh, indent=2)
    os.replace(tmp, "campaign_done.json")
