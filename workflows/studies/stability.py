"""Stability of the rockfall scene on stiff and extreme cases: ``rockfrag stability``.

Each case is a rockfall run with breakage, watched every step by
``yade_scripts/stability_monitor.py`` (a monitor hook of the generated ``scene.py``,
configured by the run directory's ``stability.json``); the cases run through the sweep
driver into ``DIR/runs/<case>``. Per case and check, one row of ``stability.csv``:
case, check, value, bound, passed, status, message.

Checks and their bounds (docs/stability.md):

* ``run_completed``: the run completed (a guard or crash makes it failed);
* ``finite``: no NaN/inf in any dynamic body's position or velocity;
* ``max_rock_speed``: fastest rock body <= v_impact + g t_end (the block's own speed plus
  what free fall can add over the run: no fragment faster than the impact velocity);
* ``max_overlap``: largest penetration / smaller body's size <= :data:`OVERLAP_BOUND`;
* ``energy``: (kinetic + elastic) / (initial + gravity work) <= :data:`ENERGY_BOUND`;
* ``mass_closure``: |bodies + fines - initial| / initial <= 1e-9 (breakage.json);
* ``replacement_energy``: per breakage, (kinetic + elastic after) / (before) <= 1.01;
* ``dt_resolves_smallest_body``: the final dt <= safety x P-wave step of the smallest
  rock body (the time step followed the fragments down);
* for the deliberately unstable case, ``guard_stopped``: the run was stopped by a guard
  naming its check and recorded failed (passed means: it was).

A run that fails has no valid result: its checks are reported with the values the
monitor had measured when it stopped, and passed = False.
"""
from __future__ import annotations

import csv
import io
import json
import math
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..core.atomic_io import write_text_atomic
from ..core.physics import G_M_PER_S2
from ..run.rundir import read_run_json
from ..scene import kind as kinds
from ..scene.kinds import rockfall
from ..scene.kinds.rockfall import RockfallSpec
from ..sweep import state as st
from ..sweep.driver import run_sweep
from ..sweep.executors import LocalExecutor
from ..sweep.sweepfile import Sweep, SweepPoint

#: largest penetration depth per contact, as a fraction of the smaller body's size
OVERLAP_BOUND = 0.05
#: (kinetic + elastic) may exceed (initial + gravity work) by at most 2% (the sphere-polyhedron
#: friction of YADE is not conservative by a few percent: docs/scenes.md)
ENERGY_BOUND = 1.02
MASS_BOUND = 1e-9
REPLACEMENT_ENERGY_BOUND = 1.01
#: guards inside YADE (blow-up, not accuracy): they stop the run
GUARD = {"guard_overlap_fraction": 0.25, "guard_energy_ratio": 1.5, "energy_period_steps": 10}
#: bed of the stability runs (cheaper than the default bed; the contacts are the same)
STABILITY_BED = dict(bed_size_ratio=5.0, bed_extent_factor=2.5, bed_depth_factor=0.5)
#: minimum simulated fragment size of the stability runs, fraction of D (few polyhedral fragments:
#: each pair of touching polyhedra costs a CGAL intersection per step); the min_fragments case
#: goes down to the spec's default 0.1 D
STABILITY_MIN_FRAGMENT_FRACTION = 0.3

CSV_COLUMNS = ["case", "check", "value", "bound", "passed", "status", "message"]


@dataclass(frozen=True)
class StabilityCase:
    name: str
    spec: RockfallSpec
    safety_override: float | None = None   # beyond the spec's range: deliberately unstable
    expect_stable: bool = True
    note: str = ""

    def config(self) -> dict:
        v = self.spec.impact_velocity_m_per_s()
        cfg = dict(GUARD)
        cfg.update(safety_override=self.safety_override,
                   guard_speed_m_per_s=2.0 * (v + G_M_PER_S2 * self.max_time_s()) + 1.0)
        return cfg

    def max_time_s(self) -> float:
        return float(self.spec.max_time_s)


def _impact_window_s(D_m: float, h_m: float, fraction: float = 0.5) -> float:
    """Simulated time of a stability run: the block travels ``fraction`` of its size at the impact speed."""
    v = math.sqrt(2.0 * G_M_PER_S2 * h_m)
    return max(fraction * D_m / v, 2e-3)


def _rf(lith, D, h, seed=1, window=0.5, **kw) -> RockfallSpec:
    base = dict(STABILITY_BED, breakage_enabled=True, vtk_frames=0, max_time_s=_impact_window_s(D, h, window),
                min_fragment_size_m=STABILITY_MIN_FRAGMENT_FRACTION * D)
    base.update(kw)
    return RockfallSpec(lith, D, h, seed, **base).validate()


def default_cases(quick: bool = False) -> list[StabilityCase]:
    """The corners of the paper's space (docs/stability.md); ``quick``: the cheapest subset."""
    cases = [
        StabilityCase("hs_sandstone_D0.5_h200", _rf("hs_sandstone", 0.5, 200.0),
                      note="stiffest lithology (52 GPa), small block, highest fall"),
        StabilityCase("hs_sandstone_D4_h200", _rf("hs_sandstone", 4.0, 200.0),
                      note="stiffest lithology, largest block, highest fall"),
        StabilityCase("limestone_D4_h1", _rf("limestone", 4.0, 1.0), note="largest block, lowest fall"),
        StabilityCase("min_fragments_limestone_D1_h50", _rf("limestone", 1.0, 50.0, window=0.25, min_fragment_size_m=0.1),
                      note="fragments down to the spec's default minimum size (0.1 D), just after breakage"),
        StabilityCase("dt_edge_limestone_D1_h10", _rf("limestone", 1.0, 10.0, timestep_safety=1.0,
                                                             overlap_per_step_fraction=0.1),
                      note="time-step safety 1.0 (the largest the spec accepts) and the overlap bound relaxed to "
                           "its maximum 0.1, so the P-wave term sets dt"),
        StabilityCase("unstable_dt_limestone_D1_h10", _rf("limestone", 1.0, 10.0, overlap_per_step_fraction=0.1),
                      safety_override=5.0,
                      expect_stable=False,
                      note="deliberately unstable: safety 5 (about 2x the critical step), must be stopped by a guard"),
    ]
    if quick:
        keep = {"hs_sandstone_D0.5_h200", "dt_edge_limestone_D1_h10", "unstable_dt_limestone_D1_h10"}
        cases = [c for c in cases if c.name in keep]
    return cases


# --------------------------------------------------------------------------- running
#: the monitor's config file in a case's run directory, and its results (written inside YADE)
CONFIG_FILE = "stability.json"
CASE_FILE = "stability_case.json"


def case_point(case: StabilityCase, timeout_s: float) -> SweepPoint:
    """The sweep point of a case: its spec, named after the case, with the stability monitor hooked in."""
    fields_ = case.spec.to_dict()
    kind = kinds.get(fields_.pop("scene"))
    lith, seed = fields_.pop("lithology"), fields_.pop("seed")
    axes = {a: fields_.pop(a) for a in kind.axes}
    monitor = {"module": "stability_monitor", "config_file": CONFIG_FILE, "config": case.config()}
    return SweepPoint(kind.name, lith, axes, seed, fields_, timeout_s, monitors=(monitor,)).named(case.name)


def _identity(case: StabilityCase) -> dict:
    return {"spec": case.spec.to_dict(), "config": case.config()}


def _reusable(case: StabilityCase, run_dir: Path) -> bool:
    """The case's run directory holds an ended run of these very inputs."""
    try:
        old = json.loads((run_dir / CASE_FILE).read_text())
    except (OSError, ValueError):
        return False
    return old.get("identity") == _identity(case) and old.get("status") in ("completed", "failed")


def run_cases(cases: list, out_dir, workers: int = 2, timeout_s: float = 1800.0, force: bool = False,
              stream=None) -> dict:
    """Run the cases through the sweep driver into ``out_dir/runs/<case>``; {case name: outcome}.

    A case already run with the same inputs (``stability_case.json``) is not run again unless
    ``force``; outcome keys: case, status, message, run_dir, wall_s, identity.
    """
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    out = Path(out_dir).resolve()
    for c in cases:
        run_dir = st.runs_dir(out) / c.name
        if run_dir.exists() and (force or not _reusable(c, run_dir)):
            shutil.rmtree(run_dir)
    sweep = Sweep(name="stability", kind=rockfall.NAME, lithologies=sorted({c.spec.lithology for c in cases}),
                  grid={}, seeds=sorted({c.spec.seed for c in cases}), timeout_s=timeout_s,
                  description="stability cases of rockfrag stability (workflows/studies/stability.py)")
    sweep._points = [case_point(c, timeout_s) for c in cases]
    res = run_sweep(sweep, out, executor=LocalExecutor(workers), progress=False, stream=stream or sys.stderr)
    failed = dict(res.failed)
    outcomes = {}
    for c in cases:
        run_dir = st.runs_dir(out) / c.name
        info = read_run_json(run_dir) or {}
        status = "completed" if c.name in res.completed else ("failed" if c.name in failed else "running")
        o = {"case": c.name, "status": status, "message": info.get("message") or failed.get(c.name, ""),
             "run_dir": str(run_dir), "wall_s": info.get("wall_s"), "identity": _identity(c)}
        if status != "running":
            write_text_atomic(run_dir / CASE_FILE, json.dumps(o, indent=2, default=str) + "\n")
        outcomes[c.name] = o
    return outcomes


def run_case(case: StabilityCase, out_dir, timeout_s: float = 1800.0, force: bool = False) -> dict:
    """Run one case into ``out_dir/runs/<case>``; its outcome (see :func:`run_cases`)."""
    return run_cases([case], out_dir, workers=1, timeout_s=timeout_s, force=force)[case.name]


# --------------------------------------------------------------------------- checks
def _read_json(p: Path) -> dict:
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def evaluate(case: StabilityCase, outcome: dict) -> list[dict]:
    """Rows of stability.csv for one case (see the module doc)."""
    run_dir = Path(outcome["run_dir"])
    status, message = outcome["status"], outcome.get("message", "")
    ok_run = status == "completed"
    mon = _read_json(run_dir / "stability_monitor.json")
    info = read_run_json(run_dir) or {}
    brk = _read_json(run_dir / "breakage.json")
    v = case.spec.impact_velocity_m_per_s()
    t_end = float(mon.get("time_s") or info.get("sim_time_s") or case.max_time_s())
    rows = []

    def add(check, value, bound, passed):
        rows.append({"case": case.name, "check": check, "value": value, "bound": bound,
                     "passed": bool(passed and ok_run) if check != "guard_stopped" else bool(passed),
                     "status": status, "message": message})

    if not case.expect_stable:
        stopped = status == "failed" and "SceneFailure: guard " in message
        add("guard_stopped", message, "failed, message 'SceneFailure: guard <check>: ...'", stopped)
        fake = (run_dir / "completed.json").exists()
        add("no_valid_looking_result", "completed.json present" if fake else "no completed.json", "absent",
            not fake)
        rows[-1]["passed"] = not fake
        return rows
    add("run_completed", status, "completed", ok_run)
    add("finite", bool(mon.get("finite", False)), True, mon.get("finite", False))
    sp, sp_bound = mon.get("max_rock_speed_m_per_s", math.nan), v + G_M_PER_S2 * t_end
    add("max_rock_speed", sp, sp_bound, sp <= sp_bound)
    ov = mon.get("max_overlap_fraction", math.nan)
    add("max_overlap", ov, OVERLAP_BOUND, ov <= OVERLAP_BOUND)
    er = mon.get("max_energy_ratio", math.nan)
    add("energy", er, ENERGY_BOUND, er <= ENERGY_BOUND)
    mr = brk.get("mass_rel_error", math.nan)
    add("mass_closure", abs(mr) if mr == mr else mr, MASS_BOUND, abs(mr) <= MASS_BOUND)
    led = run_dir / "ledger.csv"
    worst = math.nan
    if led.is_file():
        df = pd.read_csv(led)
        if len(df):
            # energy after / before a replacement (ledger.energy_check: kinetic + potential + elastic, fines in)
            before = df["parent_kinetic_j"] + df["parent_elastic_j"]
            worst = float((1.0 + df["energy_change_j"] / before).max())
        else:
            worst = 0.0
    add("replacement_energy", worst, REPLACEMENT_ENERGY_BOUND, worst <= REPLACEMENT_ENERGY_BOUND or worst == 0.0)
    frag = run_dir / "fragments.csv"
    ratio = math.nan
    sizes = pd.read_csv(frag)["d_eq_m"] if frag.is_file() else pd.Series(dtype=float)
    if len(sizes) and info.get("dt_s"):
        mat = case.spec.to_params()["material"]
        pwave = 0.5 * float(sizes.min()) * math.sqrt(mat["density_kg_per_m3"] / mat["young_pa"])
        ratio = float(info["dt_s"]) / (case.spec.timestep_safety * pwave)
        add("dt_resolves_smallest_body", ratio, 1.0, ratio <= 1.0 + 1e-9)
    elif frag.is_file() and ok_run:   # every rock body went to the fines: no body left to resolve
        add("dt_resolves_smallest_body", "n/a: no rock body left (all fines)", 1.0, True)
    else:
        add("dt_resolves_smallest_body", ratio, 1.0, False)
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    write_text_atomic(Path(path), buf.getvalue())


@dataclass
class StabilityResult:
    out_dir: Path
    rows: list = field(default_factory=list)
    outcomes: list = field(default_factory=list)

    @property
    def all_passed(self) -> bool:
        return all(r["passed"] for r in self.rows)


def run_stability(out_dir, cases: list[StabilityCase] | None = None, workers: int = 2, timeout_s: float = 1800.0,
                  force: bool = False, progress=print) -> StabilityResult:
    """Run the cases (``workers`` YADE processes at a time), write stability.csv and stability.json."""
    cases = cases if cases is not None else default_cases()
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    outcomes = run_cases(cases, out, workers, timeout_s, force)
    if progress:
        for c in cases:
            o = outcomes[c.name]
            progress(f"stability: {c.name}: {o['status']} {o.get('message', '')} ({o.get('wall_s') or 0:.0f} s)")
    rows = []
    for c in cases:
        rows += evaluate(c, outcomes[c.name])
    write_csv(out / "stability.csv", rows)
    summary = {"cases": [{"case": c.name, "note": c.note, "spec": c.spec.to_dict(), "config": c.config(),
                          "status": outcomes[c.name]["status"], "message": outcomes[c.name].get("message"),
                          "wall_s": outcomes[c.name].get("wall_s")} for c in cases],
               "bounds": {"overlap_fraction": OVERLAP_BOUND, "energy_ratio": ENERGY_BOUND, "mass_rel": MASS_BOUND,
                          "replacement_energy_ratio": REPLACEMENT_ENERGY_BOUND},
               "all_passed": all(r["passed"] for r in rows)}
    write_text_atomic(out / "stability.json", json.dumps(summary, indent=2, default=str) + "\n")
    return StabilityResult(out, rows, [outcomes[c.name] for c in cases])
