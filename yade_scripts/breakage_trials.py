"""Run breakage trials of the minimal test scenes in one YADE process; write a JSON report.

Usage: ``yade -x -n -j1 yade_scripts/breakage_trials.py spec.json`` with spec keys:
``scene`` ("drop_weight" or "block_drop"), ``trials``, ``seed``, ``lithology``,
``breakage`` (params["breakage"] overrides), ``scene_kwargs`` (arguments of the
builder in breakage_testscene), ``max_steps``, ``after_break_steps``, ``out``
(report path), ``out_dir`` (run directory for the callback's files; trial k
writes under ``out_dir/trial_k``).

Several trials per process avoid YADE's start-up cost; every trial rebuilds the
scene after ``O.reset()`` and gets its own generator default_rng([seed, k]).
"""
from __future__ import annotations

import builtins
import json
import math
import os
import sys
import time

# inside YADE, __file__ is YADE's own launcher: locate the repository from the script path (argv[0])
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

import numpy as np  # noqa: E402

from yade_scripts import breakage_testscene as ts  # noqa: E402
from yade_scripts.breakage_callback import BreakageCallback  # noqa: E402
from yade_scripts.breakage_energy import kinetic_energy_j  # noqa: E402
from yade_scripts.registry import RockRegistry  # noqa: E402


def _finite_state(O, registry):
    for i in registry.ids():
        st = O.bodies[i].state
        for v in (st.pos, st.vel, st.angVel):
            if not all(math.isfinite(x) for x in v):
                return False
    return True


def run_trial(spec: dict, k: int) -> dict:
    from yade import O

    O.reset()
    params = ts.base_params(spec.get("lithology", "limestone"), spec.get("breakage"))
    reg = RockRegistry()
    kw = dict(spec.get("scene_kwargs", {}))
    scene = spec.get("scene", "drop_weight")
    if scene == "drop_weight":
        ids = ts.build_drop_weight(O, reg, params, runner_period=params["breakage"]["period_steps"], **kw)
    elif scene == "block_drop":
        ids = ts.build_block_drop(O, reg, params, runner_period=params["breakage"]["period_steps"],
                                  seed=spec.get("shape_seed", 0), **kw)
    else:
        raise ValueError(f"scene must be 'drop_weight' or 'block_drop', got {scene!r}")
    out_dir = os.path.join(spec.get("out_dir", "."), f"trial_{k}")
    cb = BreakageCallback(O, params, reg, rng=np.random.default_rng([int(spec.get("seed", 1)), k]), out_dir=out_dir)
    builtins.breakage = cb
    ke0 = kinetic_energy_j(O)
    v_impact = max(O.bodies[i].state.vel.norm() for i in range(len(O.bodies)) if O.bodies[i] is not None)
    max_steps = int(spec.get("max_steps", 20000))
    chunk = int(spec.get("chunk", 100))
    after = int(spec.get("after_break_steps", 0))
    stop_on_event = bool(spec.get("stop_on_first_event", True))
    broke_at = None
    max_speed = 0.0
    finite = True
    t0 = time.time()
    # step singly until the rock first touches something: its speed then is the impact speed
    rock = O.bodies[ids["rock"]]
    while O.iter < max_steps and not any(i.isReal for i in rock.intrs()):
        O.run(1, True)
    v_touch = float(rock.state.vel.norm())
    while O.iter < max_steps:
        O.run(chunk, True)
        finite = _finite_state(O, reg)
        if not finite:
            break
        max_speed = max([max_speed] + [O.bodies[i].state.vel.norm() for i in reg.ids()])
        if cb.ledger.ledger and broke_at is None:
            broke_at = O.iter
        if broke_at is not None and O.iter - broke_at >= after:
            break
        if stop_on_event and broke_at is None and any(e["body_id"] == ids["rock"] for e in cb.ledger.events):
            ev = [e for e in cb.ledger.events if e["body_id"] == ids["rock"]]
            if ev[0]["e_cum_j_per_kg"] > 0.05 * ev[0]["e_min_j_per_kg"] and not ev[0]["broke"]:
                break
    cb.finish()
    return dict(trial=k, steps=int(O.iter), wall_s=time.time() - t0, finite=finite, ke0_j=ke0,
                v_impact_m_per_s=v_impact, v_first_touch_m_per_s=v_touch, max_rock_speed_m_per_s=max_speed,
                events=cb.ledger.events, ledger=cb.ledger.ledger, summary=cb.summary(),
                registry=[_body_record(O, reg, i) for i in reg.ids()])


def _body_record(O, reg, i) -> dict:
    """One rock body: ids, masses (registry and YADE), representation, principal inertia (YADE),
    and for a clump the principal inertia of its cell at its mass and the cell centroid's offset."""
    info, st = reg[i], O.bodies[i].state
    rec = dict(id=i, parent_id=info.parent_id, generation=info.generation, mass_kg=float(st.mass),
               registry_mass_kg=info.mass_kg, representation=info.representation,
               inertia_kg_m2=sorted(float(st.inertia[k]) for k in range(3)))
    local = info.extra.get("local_vertices")
    if local is not None:
        from yade_scripts.clump_geometry import mass_properties
        vol, c, g = mass_properties(np.array(local))
        ine = (np.trace(g) * np.eye(3) - g) * (info.mass_kg / vol)
        rec.update(cell_inertia_kg_m2=sorted(np.linalg.eigvalsh(ine).tolist()),
                   cell_centroid_offset_m=float(np.linalg.norm(c)), cell_volume_m3=float(vol),
                   n_contact_spheres=len(info.extra["members"]))
    return rec


def run_spec(spec: dict) -> list:
    return [run_trial(spec, k) for k in range(int(spec.get("trials", 1)))]


def main(argv):
    """Run the spec file argv[1]; a spec with ``cases`` (a list of overrides) runs each case in turn."""
    with open(argv[1]) as fh:
        spec = json.load(fh)
    if "cases" in spec:
        out = {"spec": spec, "cases": []}
        for k, over in enumerate(spec["cases"]):
            sub = {key: val for key, val in spec.items() if key != "cases"}
            sub.update(over)
            sub["out_dir"] = os.path.join(spec.get("out_dir", "."), f"case_{k}")
            out["cases"].append({"case": over, "trials": run_spec(sub)})
    else:
        out = {"spec": spec, "trials": run_spec(spec)}
    tmp = spec["out"] + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(out, fh, default=float)
    os.replace(tmp, spec["out"])


if __name__ == "__main__" or "yade" in sys.modules:
    main(sys.argv)
