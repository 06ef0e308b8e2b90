"""Error against run time of the rockfall scene's fidelity knobs: ``rockfrag accuracy``.

A fidelity ladder on reference scenes: every knob is varied alone from a reference
setting (the other knobs stay at the reference), and the reference itself is run with
several seeds; the spread of Br over those replicates is the noise floor (the model
is stochastic: block shape and breakage draws follow the seed). The runs go through
the sweep driver (``workflows.sweep.driver.run_sweep``: parallel, resumable, one run
directory per point named by the hash of its parameters, so a setting shared by two
ladders is run once).

Outputs in DIR: ``accuracy.csv`` (one row per scene, knob, value, replicate; columns
:data:`CSV_COLUMNS`), ``accuracy.json`` (ladders, noise floors, per-knob errors and
costs, the recommended setting), ``accuracy.png`` (|Br error| against wall time per
knob, noise floor drawn), ``accuracy.md`` (the same as tables to read). Errors are against the finest setting of the knob: Br
error = Br - mean Br of the finest setting (absolute, Br is a fraction), d50 error
relative. Cost = the stepping loop's wall time (run.json ``loop.loop_wall_s``: bed
settling, YADE start-up and output writing excluded).
"""
from __future__ import annotations

import dataclasses
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.run_measures import measure
from ..analysis.noise import MIN_NOISE_BR, NOISE_Z, noise_band
from ..core.atomic_io import write_text_atomic
from ..core.physics import G_M_PER_S2
from ..present.accuracy_figures import figure, markdown
from ..run.rundir import read_run_json
from ..scene.kinds import rockfall
from ..sweep.driver import run_sweep
from ..sweep.sweepfile import Sweep, SweepPoint

CSV_COLUMNS = ["scene", "lithology", "D_m", "h_m", "knob", "value", "is_reference", "is_finest", "seed", "status",
               "Br", "d50_m", "n_fragments", "largest_fragment_fraction", "mass_closure_rel", "energy_closure_rel",
               "steps", "wall_s", "cpu_s", "e_event_j_per_kg", "e_min_j_per_kg", "Br_error", "d50_rel_error",
               "e_event_rel_error", "Br_paired_error", "e_event_paired_rel_error", "Br_resolved",
               "Br_resolved_paired_error", "run_dir", "message"]


@dataclass(frozen=True)
class RefScene:
    name: str
    lithology: str
    block_size_m: float
    height_m: float


#: the reference scenes of the accuracy study (docs/accuracy.md)
SCENES = (RefScene("limestone_D1_h10", "limestone", 1.0, 10.0),
          RefScene("hs_sandstone_D0.5_h100", "hs_sandstone", 0.5, 100.0),
          RefScene("ls_sandstone_D2_h4", "ls_sandstone", 2.0, 4.0))


@dataclass(frozen=True)
class Knob:
    """One fidelity knob: its ladder of values, the reference value and the finest value.

    Values are in the knob's own unit: ``min_fragment_fraction`` is min_fragment_size_m / D;
    ``bed_far_field`` "fixed" keeps a wider bed (extent + 2 D) whose spheres beyond the
    reference extent are fixed, "omitted" cuts it off behind rigid walls.
    """

    name: str
    values: tuple
    reference: object
    finest: object


@dataclass(frozen=True)
class Study:
    name: str
    scenes: tuple
    knobs: tuple
    reference: dict          # spec fields of the reference setting (besides the knobs' own)
    seeds_reference: tuple   # replicates at the reference setting (noise floor)
    seeds_other: tuple       # replicates at every other setting
    window_fraction: float | None = 0.5   # run for this x D / v_impact (None: the scene's own end)
    timeout_s: float = 1800.0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


REFERENCE_QUICK = dict(timestep_safety=0.3, bed_size_ratio=4.0, bed_extent_factor=2.0, bed_depth_factor=0.5,
                       bed_far_field="omitted", min_fragment_fraction=0.3, breakage_period_steps=100,
                       fragment_representation="polyhedron")
REFERENCE_FULL = dict(timestep_safety=0.3, bed_size_ratio=10.0, bed_extent_factor=3.0, bed_depth_factor=1.0,
                      bed_far_field="omitted", min_fragment_fraction=0.2, breakage_period_steps=1,
                      fragment_representation="polyhedron")


def quick_study() -> Study:
    """The ``--quick`` ladder: a cheap reference, one finer (or coarser) value per knob."""
    knobs = (Knob("timestep_safety", (0.3, 0.15), 0.3, 0.15),
             Knob("bed_size_ratio", (4.0, 6.0), 4.0, 6.0),
             Knob("bed_extent_factor", (2.0, 3.0), 2.0, 3.0),
             Knob("bed_depth_factor", (0.5, 1.0), 0.5, 1.0),
             Knob("bed_far_field", ("omitted", "fixed"), "omitted", "fixed"),
             Knob("min_fragment_fraction", (0.3, 0.2), 0.3, 0.2),
             Knob("breakage_period_steps", (100, 20), 100, 20),
             Knob("fragment_representation", ("sphere", "polyhedron"), "polyhedron", "polyhedron"))
    return Study("quick", SCENES, knobs, dict(REFERENCE_QUICK), (1, 2, 3), (1,), 0.5, 900.0)


def full_study() -> Study:
    """The full ladder at the scene's default bed (D/10, 3 D x 1 D): bed particles
    D/5, D/10, D/15, extent 2/3/5 D, depth 0.5/1/2 D, far field, minimum fragment 0.3/0.2/0.1 D,
    callback period 20/5/1 steps, safety 0.6/0.3/0.15, sphere, clump or polyhedral fragments,
    the time step's overlap bound at the current or the impact speed, the run's end when the
    impact is over or at the window's end.

    Three seeds at the reference (the noise floor), one at every other value, and the impact
    window 0.5 D / v_impact (where the block breaks: Br is decided there), as in the quick
    ladder: three seeds everywhere and the scene's own end cost about a day here
    (docs/accuracy.md). The reference's minimum fragment size is 0.2 D, not the scene default
    0.1 D, which is the ladder's finest value (a run with 0.1 D fragments costs 5 to 10 times more
    after the breakage: every touching pair of polyhedra is a CGAL intersection per step).
    """
    knobs = (Knob("timestep_safety", (0.6, 0.3, 0.15), 0.3, 0.15),
             Knob("bed_size_ratio", (5.0, 10.0, 15.0), 10.0, 15.0),
             Knob("bed_extent_factor", (2.0, 3.0, 5.0), 3.0, 5.0),
             Knob("bed_depth_factor", (0.5, 1.0, 2.0), 1.0, 2.0),
             Knob("bed_far_field", ("omitted", "fixed"), "omitted", "fixed"),
             Knob("min_fragment_fraction", (0.3, 0.2, 0.1), 0.2, 0.1),
             Knob("breakage_period_steps", (20, 5, 1), 1, 1),
             Knob("fragment_representation", ("sphere", "clump", "polyhedron"), "polyhedron", "polyhedron"),
             Knob("timestep_overlap_speed", ("current", "impact"), "impact", "impact"),
             Knob("end_criterion", ("impact_over", "max_time"), "max_time", "max_time"))
    return Study("full", SCENES, knobs, dict(REFERENCE_FULL), (1, 2, 3), (1,), 0.5, 1800.0)


# --------------------------------------------------------------------------- points
def setting_fields(setting: dict, scene: RefScene, window_fraction) -> dict:
    """Spec fields (workflows.scene.specs.RockfallSpec) of a knob setting for a scene."""
    s = dict(setting)
    D = scene.block_size_m
    f = {k: s[k] for k in ("timestep_safety", "bed_size_ratio", "bed_extent_factor", "bed_depth_factor",
                           "breakage_period_steps", "fragment_representation")}
    # the speed levers (docs/sweeps.md), at the values the ladders were first run with unless a knob varies them
    for k, old in (("end_criterion", "max_time"), ("timestep_overlap_speed", "impact"), ("collider_verlet_dist", -0.5)):
        f[k] = s.get(k, old)
    f["min_fragment_size_m"] = float(s["min_fragment_fraction"]) * D
    f["bed_far_field"] = s["bed_far_field"]
    if s["bed_far_field"] == "fixed":
        f["bed_free_zone_factor"] = float(s["bed_extent_factor"])
        f["bed_extent_factor"] = float(s["bed_extent_factor"]) + 2.0
    f["breakage_enabled"] = True
    f["vtk_frames"] = 0
    if window_fraction is not None:
        v = math.sqrt(2.0 * G_M_PER_S2 * scene.height_m)
        f["max_time_s"] = max(window_fraction * D / v, 2e-3)
    return f


@dataclass
class Setting:
    scene: RefScene
    knob: str
    value: object
    is_reference: bool
    is_finest: bool
    seed: int
    point: SweepPoint


def settings(study: Study, engine: str | None = None) -> list[Setting]:
    """Every (scene, knob, value, seed) of the study, with its sweep point (run by ``engine``, default the spec's)."""
    out = []
    for sc in study.scenes:
        for kb in study.knobs:
            for val in kb.values:
                setting = dict(study.reference)
                setting[kb.name] = val
                is_ref = val == kb.reference
                seeds = study.seeds_reference if is_ref else study.seeds_other
                fid = {**setting_fields(setting, sc, study.window_fraction), **({"engine": engine} if engine else {})}
                for seed in seeds:
                    axes = {"block_size_m": sc.block_size_m, "height_m": sc.height_m}
                    pt = SweepPoint(rockfall.NAME, sc.lithology, axes, seed, fid, study.timeout_s).named()
                    out.append(Setting(sc, kb.name, val, is_ref, val == kb.finest, seed, pt))
    return out


def _cost(s: Setting) -> float:
    """Relative cost of a setting (ordering only): bed spheres x steps, x4 per halving of the
    minimum fragment size (more polyhedral fragments in contact after the breakage)."""
    f = s.point.fidelity
    D = s.scene.block_size_m
    r = float(f["bed_size_ratio"])
    spheres = float(f["bed_extent_factor"]) ** 2 * float(f["bed_depth_factor"]) * r ** 3
    steps = r / float(f["timestep_safety"])   # dt ~ safety D / r over a window ~ D: steps ~ r / safety
    frag = 4.0 ** math.log2(0.3 * D / float(f["min_fragment_size_m"]))
    return spheres * steps * frag


def as_sweep(study: Study, sets: list[Setting]) -> Sweep:
    """A Sweep whose points are the study's distinct points (shared settings run once)."""
    # references first (the noise floor), then the rest from cheap to expensive, so that an
    # interrupted study has the most points
    order = sorted(sets, key=lambda s: (not s.is_reference, _cost(s)))
    return sweep_of(order, f"accuracy-{study.name}", study.timeout_s,
                    "fidelity ladder of rockfrag accuracy (workflows/studies/accuracy.py)")


def sweep_of(ordered: list[Setting], name: str, timeout_s: float, description: str) -> Sweep:
    """A Sweep of the distinct points of ``ordered`` settings, in that order (a shared point runs once)."""
    uniq = {}
    for s in ordered:
        uniq.setdefault(s.point.name, s.point)
    sw = Sweep(name=name, kind=rockfall.NAME, lithologies=sorted({s.scene.lithology for s in ordered}),
               grid={}, seeds=sorted({s.seed for s in ordered}), fidelity={}, timeout_s=timeout_s,
               description=description)
    sw._points = list(uniq.values())
    return sw


# --------------------------------------------------------------------------- the table
def table(study: Study, sets: list[Setting], sweep_dir: Path) -> pd.DataFrame:
    """accuracy.csv as a DataFrame (errors against each knob's finest setting)."""
    rows, cache = [], {}
    for s in sets:
        rd = Path(sweep_dir) / "runs" / s.point.name
        info = read_run_json(rd) or {}
        status = info.get("status", "missing")
        rec = {"scene": s.scene.name, "lithology": s.scene.lithology, "D_m": s.scene.block_size_m,
               "h_m": s.scene.height_m, "knob": s.knob, "value": s.value, "is_reference": s.is_reference,
               "is_finest": s.is_finest, "seed": s.seed, "status": status, "run_dir": str(rd),
               "message": info.get("message", "")}
        if status == "completed":
            if s.point.name not in cache:
                try:
                    cache[s.point.name] = measure(rd)
                except (ValueError, KeyError, OSError) as exc:
                    cache[s.point.name] = {"status": "invalid", "message": f"{type(exc).__name__}: {exc}"}
            m = dict(cache[s.point.name])
            if "status" in m:
                rec.update(status=m.pop("status"), message=m.pop("message"))
            rec.update(m)
        rows.append(rec)
    df = pd.DataFrame(rows)
    for c in CSV_COLUMNS:
        if c not in df:
            df[c] = np.nan
    df["value"] = df["value"].astype(str)
    ok = df["status"] == "completed"
    for (sc, kb), g in df.groupby(["scene", "knob"]):
        fin = g[g["is_finest"] & ok.loc[g.index]]
        br_f, d50_f, e_f = fin["Br"].mean(), fin["d50_m"].mean(), fin["e_event_j_per_kg"].mean()
        df.loc[g.index, "Br_error"] = g["Br"] - br_f
        df.loc[g.index, "d50_rel_error"] = g["d50_m"] / d50_f - 1.0
        df.loc[g.index, "e_event_rel_error"] = g["e_event_j_per_kg"] / e_f - 1.0
        # paired with the finest value's run of the same seed (same block shape and orientation,
        # same breakage draws): the knob's own effect, without the seed-to-seed spread
        by_seed = fin.drop_duplicates("seed").set_index("seed")
        common = g["seed"].isin(by_seed.index)
        idx = g.index[common]
        seeds = g.loc[idx, "seed"]
        for c in ("Br", "Br_resolved"):
            df.loc[idx, f"{c}_paired_error"] = g.loc[idx, c].to_numpy() - by_seed.loc[seeds, c].to_numpy()
        df.loc[idx, "e_event_paired_rel_error"] = (g.loc[idx, "e_event_j_per_kg"].to_numpy()
                                                   / by_seed.loc[seeds, "e_event_j_per_kg"].to_numpy() - 1.0)
    return df[CSV_COLUMNS]


def noise_floor(df: pd.DataFrame) -> dict:
    """Per scene: standard deviation (ddof 1) of Br and of d50 over the reference replicates."""
    out = {}
    ref = df[df["is_reference"] & (df["status"] == "completed")].drop_duplicates("run_dir")
    for sc, g in ref.groupby("scene"):
        out[sc] = {"n": int(len(g)), "Br_mean": float(g["Br"].mean()),
                   "Br_std": float(g["Br"].std(ddof=1)) if len(g) > 1 else float("nan"),
                   "d50_mean_m": float(g["d50_m"].mean()),
                   "d50_rel_std": float(g["d50_m"].std(ddof=1) / g["d50_m"].mean()) if len(g) > 1 else float("nan"),
                   "wall_s_mean": float(g["wall_s"].mean())}
        if "e_event_j_per_kg" in g:
            e = g["e_event_j_per_kg"].dropna()
            out[sc].update(e_event_mean_j_per_kg=float(e.mean()) if len(e) else float("nan"),
                           e_event_rel_std=float(e.std(ddof=1) / e.mean()) if len(e) > 1 else float("nan"),
                           e_min_j_per_kg=float(g["e_min_j_per_kg"].mean()))
    return out


def _nanmean(xs) -> float:
    xs = [x for x in xs if x == x]
    return float(np.mean(xs)) if xs else float("nan")


def knob_summary(df: pd.DataFrame, floors: dict) -> dict:
    """Per knob and value: mean Br error (worst scene), cost against the finest, acceptability."""
    out = {}
    for kb, g in df.groupby("knob", sort=False):
        vals = {}
        for val, gv in g.groupby("value", sort=False):
            per_scene = {}
            for sc, gs in gv.groupby("scene"):
                okr = gs[gs["status"] == "completed"]
                fin = g[(g["scene"] == sc) & g["is_finest"] & (g["status"] == "completed")]
                sigma = floors.get(sc, {}).get("Br_std", float("nan"))
                floor = noise_band(sigma, len(okr), len(fin))
                err = float(okr["Br"].mean() - fin["Br"].mean()) if len(okr) and len(fin) else float("nan")
                cost = float(okr["wall_s"].mean() / fin["wall_s"].mean()) if len(okr) and len(fin) else float("nan")
                e_err, e_band = float("nan"), float("nan")
                if "e_event_j_per_kg" in okr and len(okr) and len(fin):
                    e_err = float(okr["e_event_j_per_kg"].mean() / fin["e_event_j_per_kg"].mean() - 1.0)
                    e_sig = floors.get(sc, {}).get("e_event_rel_std", float("nan"))
                    e_band = noise_band(e_sig, len(okr), len(fin), min_sigma=0.0) if e_sig == e_sig \
                        else float("nan")
                paired = {c: float(okr[c].mean()) if c in okr and okr[c].notna().any() else float("nan")
                          for c in ("Br_paired_error", "e_event_paired_rel_error")}
                per_scene[sc] = {**paired, "e_event_rel_error": e_err, "noise_band_e_event_rel": e_band,
                                 "e_event_within_noise": bool(abs(e_err) <= e_band) if e_err == e_err and
                                 e_band == e_band else False,
                                 "Br_error": err, "d50_rel_error": float(okr["d50_rel_error"].mean()) if len(okr)
                                 else float("nan"), "wall_s": float(okr["wall_s"].mean()) if len(okr) else float("nan"),
                                 "cost_vs_finest": cost, "noise_band_Br": floor,
                                 "within_noise": bool(abs(err) <= floor) if err == err and floor == floor
                                 else False,
                                 "n_completed": int(len(okr)), "n": int(len(gs)),
                                 "failed_messages": sorted(set(gs.loc[gs["status"] != "completed", "message"]))}
            vals[val] = {"is_finest": bool(gv["is_finest"].iloc[0]), "is_reference": bool(gv["is_reference"].iloc[0]),
                         "scenes": per_scene,
                         "worst_abs_Br_error": max((abs(p["Br_error"]) for p in per_scene.values()
                                                    if p["Br_error"] == p["Br_error"]), default=float("nan")),
                         "mean_cost_vs_finest": _nanmean([p["cost_vs_finest"] for p in per_scene.values()]),
                         "worst_abs_e_event_rel_error": max((abs(p["e_event_rel_error"]) for p in per_scene.values()
                                                             if p["e_event_rel_error"] == p["e_event_rel_error"]),
                                                            default=float("nan")),
                         "acceptable": all(p["within_noise"] and p["n_completed"] == p["n"]
                                           for p in per_scene.values()),
                         "acceptable_by_e_event": all(p["e_event_within_noise"] and p["n_completed"] == p["n"]
                                                      for p in per_scene.values())}
        out[kb] = vals
    return out


def _measured(p: dict) -> bool:
    """In one scene: every run of the value completed and its error against the finest is known."""
    return p["n_completed"] == p["n"] and p["Br_error"] == p["Br_error"]


def _measured_everywhere(v: dict) -> bool:
    return all(_measured(p) for p in v["scenes"].values())


def recommend(summary: dict, criterion: str = "acceptable") -> dict:
    """Per knob: the cheapest value that is acceptable everywhere (else the finest).

    ``criterion``: "acceptable" (Br within its band, the default rule) or "acceptable_by_e_event"
    (the first block's event energy within its band: stricter where Br is 0 or saturated)."""
    rec = {}
    for kb, vals in summary.items():
        cands = [(v["mean_cost_vs_finest"], k) for k, v in vals.items() if v.get(criterion) or v["is_finest"]]
        cands = [c for c in cands if c[0] == c[0]]
        if not cands:
            rec[kb] = {"value": None, "why": "no value completed in every scene"}
            continue
        cost, val = min(cands)
        v = vals[val]
        why = "finest" if v["is_finest"] else "cheapest value within the noise floor in every scene"
        missing = sorted(k for k, w in vals.items() if not _measured_everywhere(w))
        if missing:
            why += f" (not measured in every scene: {', '.join(missing)})"
        rec[kb] = {"value": val, "worst_abs_Br_error": v["worst_abs_Br_error"], "cost_vs_finest": cost, "why": why}
    return rec


def bed_parts(summary: dict) -> list[str]:
    """Plain statements on which parts of the bed can go without changing Br beyond the noise floor."""
    lines = []
    for kb, what in (("bed_far_field", "the far-field bed (omitted instead of fixed)"),
                     ("bed_extent_factor", "bed extent"), ("bed_depth_factor", "bed depth")):
        if kb not in summary:
            continue
        for val, v in summary[kb].items():
            if v["is_finest"]:
                continue
            measured = [sc for sc, p in v["scenes"].items() if _measured(p)]
            if not measured:
                lines.append(f"{kb} = {val} instead of the finest: not measured (a run of it or of the finest "
                             "value is missing or failed)")
                continue
            if len(measured) < len(v["scenes"]):
                lines.append(f"{kb} = {val} instead of the finest: measured in {', '.join(measured)} only: "
                             + ", ".join(f"{sc} dBr = {v['scenes'][sc]['Br_error']:.4f} (band "
                                         f"{v['scenes'][sc]['noise_band_Br']:.4f}), E1 paired "
                                         f"{100 * v['scenes'][sc]['e_event_paired_rel_error']:+.0f}%"
                                         for sc in measured))
                continue
            verdict = ("is within the noise: the finer bed is not needed" if v["acceptable"]
                       else "changes Br beyond the noise")
            e_verdict = ("within" if v.get("acceptable_by_e_event") else "beyond") + " its noise"
            lines.append(f"{kb} = {val} instead of the finest: {what} {verdict} "
                         f"(worst |dBr| = {v['worst_abs_Br_error']:.4f}; first-block event energy "
                         f"{e_verdict}, worst {100 * v.get('worst_abs_e_event_rel_error', math.nan):.0f}%; "
                         f"cost x{v['mean_cost_vs_finest']:.2f})")
    return lines


# --------------------------------------------------------------------------- driver
def _clean(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return _clean(o.item())
    return o


@dataclass
class AccuracyResult:
    out_dir: Path
    table: pd.DataFrame
    summary: dict = field(default_factory=dict)
    sweep_result: object = None


def run_accuracy(out_dir, study: Study | None = None, executor=None, retry_failed: bool = False,
                 progress: bool = True, engine: str | None = None) -> AccuracyResult:
    """Run ``study`` (default :func:`quick_study`) through the sweep driver into ``out_dir/sweep``
    and write accuracy.csv, accuracy.json and accuracy.png into ``out_dir``."""
    study = study or quick_study()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sets = settings(study, engine)
    sw = as_sweep(study, sets)
    res = run_sweep(sw, out / "sweep", executor=executor, retry_failed=retry_failed, progress=progress)
    return analyse(out, study, sets, res)


def analyse(out: Path, study: Study, sets: list[Setting], sweep_result=None) -> AccuracyResult:
    df = table(study, sets, out / "sweep")
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    write_text_atomic(out / "accuracy.csv", buf.getvalue())
    floors = noise_floor(df)
    summ = knob_summary(df, floors)
    rec = recommend(summ)
    rec_e = recommend(summ, "acceptable_by_e_event")
    ref_cost = {sc: f["wall_s_mean"] for sc, f in floors.items()}
    doc = {"study": study.to_dict(), "noise_floor": floors, "knobs": summ, "recommended": rec,
           "recommended_spec_fields": {k: v["value"] for k, v in rec.items()},
           "recommended_by_e_event": rec_e,
           "bed_parts": bed_parts(summ), "reference_wall_s": ref_cost,
           "n_runs": int(df["run_dir"].nunique()),
           "n_failed": int(df.drop_duplicates("run_dir")["status"].ne("completed").sum()),
           "notes": ["Br error = mean Br of the setting - mean Br of the knob's finest setting (absolute)",
                     "noise floor = std of Br over the reference replicates (at least %.3f)" % MIN_NOISE_BR,
                     "within the noise: |Br error| <= %.2f x floor x sqrt(1/n + 1/n_finest) (95%% band of a "
                     "difference of means)" % NOISE_Z,
                     "min_fragment_fraction is min_fragment_size_m / D",
                     "wall_s = the stepping loop's wall time (run.json loop.loop_wall_s), 2 shared cores"]}
    write_text_atomic(out / "accuracy.json", json.dumps(_clean(doc), indent=2, default=str) + "\n")
    figure(df, floors, out / "accuracy.png")
    figure(df, floors, out / "accuracy_event_energy.png", metric="e_event")
    write_text_atomic(out / "accuracy.md", markdown(df, doc))
    return AccuracyResult(out, df, doc, sweep_result)


def _pick(items, names, what: str) -> tuple:
    """The ``items`` called ``names`` (by ``.name``), in that order; ValueError naming the first unknown one."""
    known = {x.name: x for x in items}
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"{what} must be one of {', '.join(known)}, got {bad[0]!r}")
    return tuple(known[n] for n in names)


def restrict(study: Study, scenes=None, knobs=None, seeds_reference=None) -> Study:
    """A smaller study: only the named scenes / knobs, fewer reference replicates (ValueError on unknown names)."""
    sc = _pick(study.scenes, scenes, "scene") if scenes else study.scenes
    kb = _pick(study.knobs, knobs, "knob") if knobs else study.knobs
    seeds = study.seeds_reference
    if seeds_reference is not None:
        if not isinstance(seeds_reference, int) or seeds_reference < 2:
            raise ValueError(f"seeds_reference must be an integer >= 2 (a spread needs two), got {seeds_reference!r}")
        seeds = tuple(range(1, seeds_reference + 1))
    return dataclasses.replace(study, scenes=sc, knobs=kb, seeds_reference=seeds)
