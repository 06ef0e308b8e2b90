"""Does the number that decides breakage converge? ``rockfrag convergence``.

Every numerical setting of the rockfall scene is varied alone, from the scene's default, over a
ladder of values ending at the finest one, at points spanning the grid's energies (below, near
and above a lithology's threshold), with the same seeds at every value: a run and the finest
value's run of its seed share the block, its orientation and the breakage draws
(``yade_scripts/draws.py``), so their difference is the setting's own effect.

Two tiers, by what a setting can change:

* ``impact``: the bed's extent, depth and boundary, the time step, the callback period. They act
  on E1, the intact block's impact energy (events.csv, the energy Pb and t10 are drawn on),
  which is decided during the impact: breakage is recorded, not applied
  (``breakage_record_only``), and the run ends when the impact is over (``end_criterion =
  "first_impact"``: once the block's first impact event has closed; cut at ``IMPACT_WINDOW_D_OVER_V`` D / v).
* ``outcome``: the fragment cut-off and the rest threshold. They act on what the breakage makes
  and where it goes: breakage on, the scene's own end (rest), and lineage draws
  (``breakage_draws = "lineage"``): with the one stream, a value that changes how many pieces a
  breakage makes changes every later strength, so the runs would be paired only up to it.

Verdict (issue 25): a value is converged at a point when the median over seeds of its paired E1
error against the finest value is within :data:`E1_TOLERANCE` and the mean paired error of the
resolved Br (``analysis.analyze.resolved_breakage``: Br over the simulated sizes, down to the one
fidelity's 0.1 D) within :data:`BR_TOLERANCE`; ``full_range_Br_converged`` says the same of the
full-range Br, which rests on the fines' record below the cut-off. The default of a setting is
converged when it is at every point.
Outputs in DIR: convergence.csv (one row per point, setting, value, seed; the columns of
``studies.accuracy.CSV_COLUMNS``), convergence.json (the verdicts and costs), convergence.md,
convergence_e1.png and convergence_br.png (error against the stepping loop's wall time); cost =
the stepping loop's CPU time against the finest value's (the machine is shared: CPU, not wall).
"""
from __future__ import annotations

import dataclasses
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..core.atomic_io import write_text_atomic
from ..core.physics import G_M_PER_S2
from ..present.accuracy_figures import figure
from ..scene.kinds import rockfall
from ..sweep.driver import run_sweep
from ..sweep.sweepfile import Sweep, SweepPoint
from .accuracy import RefScene, Setting, _clean, _pick, noise_floor, sweep_of, table

#: the convergence criteria of issue 25
E1_TOLERANCE = 0.10
BR_TOLERANCE = 0.05
#: longest impact window of the impact tier (simulated time, x D / v_impact)
IMPACT_WINDOW_D_OVER_V = 8.0   # 4 cut 2 and 3 D deep beds with 1-2 % of the block's energy left


@dataclass(frozen=True)
class Ladder:
    """A setting's values from coarse to fine (the last is the finest), its tier, and how a value
    becomes spec fields (``field``: the spec field; ``per_D``: the value is a multiple of D; ``extra``:
    fields every value also sets, e.g. the extent ladder under absorbing walls)."""

    name: str
    values: tuple
    tier: str
    field: str
    per_D: bool = False
    extra: tuple = ()      # (field, value) pairs every value of the ladder also sets
    sensitivity: bool = False   # a property of the ground, not a numerical setting: reported, not judged


#: the points: limestone D = 0.5 m below (6 m), near (50 m) and above (200 m) its threshold on the
#: scene's default bed (E1 / Emin about 0.1, 1.4 and 5 there)
SCENES = (RefScene("limestone_D0.5_h6", "limestone", 0.5, 6.0),
          RefScene("limestone_D0.5_h50", "limestone", 0.5, 50.0),
          RefScene("limestone_D0.5_h200", "limestone", 0.5, 200.0))

# the extent as copies of the settled bed, an odd number of them so that the block lands where it
# lands on one (the middle of the centre copy, not on the seam between copies): 3, 9, 15 D wide
LADDERS = (Ladder("bed_extent", (1, 3, 5), "impact", "bed_tiles"),
           Ladder("bed_depth_factor", (0.5, 1.0, 2.0, 3.0), "impact", "bed_depth_factor"),
           # the coarser base under the bed's 1 D: none (a rigid floor) to 3 D
           Ladder("bed_base_depth_factor", (0.0, 1.0, 2.0, 3.0), "impact", "bed_base_depth_factor"),
           Ladder("bed_far_field", ("omitted", "absorbing"), "impact", "bed_far_field"),
           Ladder("bed_extent_absorbing", (1, 3, 5), "impact", "bed_tiles", extra=(("bed_far_field", "absorbing"),)),
           Ladder("bed_depth_absorbing", (0.5, 1.0, 2.0, 3.0), "impact", "bed_depth_factor",
                  extra=(("bed_far_field", "absorbing"),)),
           # the ground's grain: the paper's D/10 (a property of the bed, not converged but reported)
           Ladder("bed_size_ratio", (4.0, 5.0, 10.0), "impact", "bed_size_ratio", sensitivity=True),
           Ladder("timestep_safety", (0.6, 0.3, 0.15), "impact", "timestep_safety"),
           Ladder("breakage_period_steps", (5, 2, 1), "impact", "breakage_period_steps"),
           Ladder("min_fragment_fraction", (0.2, 0.1, 0.05), "outcome", "min_fragment_size_m", per_D=True),
           Ladder("end_rest_speed_fraction", (0.2, 0.1, 0.05), "outcome", "end_rest_speed_fraction"))


@dataclass(frozen=True)
class ConvergenceStudy:
    name: str
    scenes: tuple
    ladders: tuple
    seeds: tuple
    base: dict                 # spec fields every point has (the fidelity under study: the defaults)
    timeout_s: float = 7200.0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def full_study() -> ConvergenceStudy:
    """Every ladder at the three points, three seeds each, at the scene's defaults."""
    return ConvergenceStudy("full", SCENES, LADDERS, (1, 2, 3), {})


def quick_study() -> ConvergenceStudy:
    """A small bed (D/4, 2 D x 0.5 D on a 2 D base of D/2 grains: off the base's filter rule, for cost) at
    one point, two seeds, the impact tier: the tests' study."""
    base = {"bed_size_ratio": 4.0, "bed_extent_factor": 2.0, "bed_depth_factor": 0.5, "bed_base_grain_factor": 2.0}
    ladders = (Ladder("bed_extent", (1, 3), "impact", "bed_tiles"),
               Ladder("bed_far_field", ("omitted", "absorbing"), "impact", "bed_far_field"),
               Ladder("timestep_safety", (0.6, 0.3), "impact", "timestep_safety"))
    return ConvergenceStudy("quick", (RefScene("limestone_D0.5_h50", "limestone", 0.5, 50.0),), ladders, (1, 2), base,
                            timeout_s=900.0)


def default_value(ladder: Ladder, scene: RefScene, base: dict):
    """The value the scene takes for this setting when the study does not set it."""
    spec = rockfall.RockfallSpec(lithology=scene.lithology, block_size_m=scene.block_size_m,
                                 height_m=scene.height_m, **base, **dict(ladder.extra))
    if ladder.field == "min_fragment_size_m":   # None: 0.1 of the rock's size (workflows/scene/spec_base.py)
        return round(spec.to_params()["fidelity"]["min_fragment_size_m"] / scene.block_size_m, 12)
    return getattr(spec, ladder.field)


def point_fields(study: ConvergenceStudy, ladder: Ladder, value, scene: RefScene, default) -> dict:
    """Spec fields of one value of one setting at one point (``default``: :func:`default_value` there)."""
    f = {**study.base, **dict(ladder.extra)}
    if ladder.extra or value != default:   # the default's runs are shared by every ladder
        f[ladder.field] = float(value) * scene.block_size_m if ladder.per_D else value
    if ladder.field == "min_fragment_size_m" and f.get("bed_base_grain_factor") is None:
        # the base's grain follows the cut-off by the filter rule (fidelity.base_grain_factor): held at the
        # default's, so the ladder varies the cut-off alone (measured: 0.2 D on the D/4 ground took a D/2 base
        # and moved E1 by 0 to -4 % over three seeds, which left one block unbroken; docs/convergence.md)
        f["bed_base_grain_factor"] = rockfall.RockfallSpec(
            lithology=scene.lithology, block_size_m=scene.block_size_m, height_m=scene.height_m,
            **study.base).resolved_base_grain_factor()
    f["vtk_frames"] = 0
    f["breakage_enabled"] = True
    if ladder.tier == "impact":
        v = math.sqrt(2.0 * G_M_PER_S2 * scene.height_m)
        f.update(breakage_record_only=True, end_criterion="first_impact",
                 max_time_s=IMPACT_WINDOW_D_OVER_V * scene.block_size_m / v)
    else:   # each piece's strength and breakage draws keyed by its place in its family: paired past a breakage the value changes
        f["breakage_draws"] = "lineage"
    return f


def settings(study: ConvergenceStudy, engine: str | None = None) -> list[Setting]:
    """Every (point, setting, value, seed) with its sweep point; ``is_reference`` marks the default value."""
    out = []
    for sc in study.scenes:
        for ld in study.ladders:
            dflt = default_value(ld, sc, study.base)
            for val in ld.values:
                fid = {**point_fields(study, ld, val, sc, dflt), **({"engine": engine} if engine else {})}
                for seed in study.seeds:
                    axes = {"block_size_m": sc.block_size_m, "height_m": sc.height_m}
                    pt = SweepPoint(rockfall.NAME, sc.lithology, axes, seed, fid, study.timeout_s).named()
                    out.append(Setting(sc, ld.name, val, val == dflt, val == ld.values[-1], seed, pt))
    return out


def as_sweep(study: ConvergenceStudy, sets: list[Setting]) -> Sweep:
    """The distinct points, the impact tier first (cheap), then by ladder value from coarse to fine."""
    tier = {ld.name: i for i, ld in enumerate(sorted(study.ladders, key=lambda ld: ld.tier != "impact"))}
    return sweep_of(sorted(sets, key=lambda s: (tier[s.knob], s.seed)), f"convergence-{study.name}", study.timeout_s,
                    "numerical convergence of rockfrag convergence (workflows/studies/convergence.py)")


def verdicts(df: pd.DataFrame, sensitivity: frozenset = frozenset()) -> dict:
    """Per setting and value, per point: median paired E1 error, mean paired Br error, cost against
    the finest value, and whether they are within the tolerances (``sensitivity``: the settings
    that are properties of the ground: their numbers are given, their verdict says "sensitivity")."""
    out = {}
    ok = df[df["status"] == "completed"]
    for kb, g in df.groupby("knob", sort=False):
        vals = {}
        for val, gv in g.groupby("value", sort=False):
            per = {}
            for sc, gs in gv.groupby("scene", sort=False):
                done = gs[gs["status"] == "completed"]
                fin = ok[(ok["knob"] == kb) & (ok["scene"] == sc) & ok["is_finest"]]
                e = done["e_event_paired_rel_error"].dropna()
                b = done["Br_paired_error"].dropna()
                br = done["Br_resolved_paired_error"].dropna()
                e_med = float(e.median()) if len(e) else math.nan
                b_mean = float(b.mean()) if len(b) else math.nan
                br_mean = float(br.mean()) if len(br) else math.nan
                cost = float(done["cpu_s"].mean() / fin["cpu_s"].mean()) if len(done) and len(fin) else math.nan
                e_ok = len(done) == len(gs) and abs(e_med) <= E1_TOLERANCE
                per[sc] = {"e1_paired_median_rel_error": e_med, "Br_paired_mean_error": b_mean,
                           "Br_resolved_paired_mean_error": br_mean,
                           "e1_j_per_kg": float(done["e_event_j_per_kg"].median()) if len(done) else math.nan,
                           "cost_vs_finest": cost, "cpu_s": float(done["cpu_s"].mean()) if len(done) else math.nan,
                           "n_completed": int(len(done)), "n": int(len(gs)),
                           # the verdict on the resolved Br (what the run simulated); the full-range
                           # Br, which rests on the fines' record below the cut-off, has its own
                           "converged": bool(e_ok and (not len(br) or abs(br_mean) <= BR_TOLERANCE)),
                           "full_range_Br_converged": bool(e_ok and (not len(b) or abs(b_mean) <= BR_TOLERANCE))}
            vals[val] = {"is_default": bool(gv["is_reference"].iloc[0]), "is_finest": bool(gv["is_finest"].iloc[0]),
                         "sensitivity": kb in sensitivity,
                         "points": per, "converged": all(p["converged"] for p in per.values())}
        out[kb] = vals
    return out


def default_lines(v: dict) -> list[str]:
    """One line per setting: is its default converged, and by how much does it move."""
    lines = []
    for kb, vals in v.items():
        d = next((k for k, x in vals.items() if x["is_default"]), None)
        if d is None:
            lines.append(f"{kb}: the default is not on the ladder")
            continue
        x = vals[d]
        if x.get("sensitivity"):
            coarse = next(iter(vals))
            errs = ", ".join(f"{sc} E1 {100 * p['e1_paired_median_rel_error']:+.1f} %"
                             for sc, p in vals[coarse]["points"].items())
            lines.append(f"{kb} = {d} (default): a property of the ground; {coarse} instead moves {errs}")
            continue
        errs = ", ".join(f"{sc} E1 {100 * p['e1_paired_median_rel_error']:+.1f} %" for sc, p in x["points"].items())
        word = "converged" if x["converged"] else "NOT converged"
        lines.append(f"{kb} = {d} (default): {word} against the finest value ({errs})")
    return lines


def markdown(df: pd.DataFrame, doc: dict) -> str:
    """The verdict table: setting, value, per point E1 error / Br error / cost."""
    scenes = list(dict.fromkeys(df["scene"]))
    head = ("| setting | value | " + " | ".join(f"{sc}: E1 err, Br err (resolved; full range), cost" for sc in scenes)
            + " | converged |")
    L = [f"# Convergence ({doc['study']['name']})", "", head, "|" + "---|" * (len(scenes) + 3)]
    # the impact tier records breakage without applying it: its Br is 0 by construction, not a measure
    impact = {ld["name"] for ld in doc["study"].get("ladders", ()) if ld.get("tier") == "impact"}
    for kb, vals in doc["settings"].items():
        for val, x in vals.items():
            tag = " (default)" if x["is_default"] else (" (finest)" if x["is_finest"] else "")
            cells = []
            for sc in scenes:
                p = x["points"].get(sc)
                if p is None:
                    cells.append("n/a")
                    continue
                br = ("no breakage applied" if kb in impact else
                      f"{p['Br_resolved_paired_mean_error']:+.3f}; {p['Br_paired_mean_error']:+.3f}")
                cells.append(f"{100 * p['e1_paired_median_rel_error']:+.1f} %, {br}, x{p['cost_vs_finest']:.2f}")
            L.append(f"| {kb} | {val}{tag} | " + " | ".join(cells) + f" | {'yes' if x['converged'] else 'no'} |")
    L += ["", *[f"- {line}" for line in doc["defaults"]], ""]
    return "\n".join(L).replace("nan", "n/a")


def analyse(out: Path, study: ConvergenceStudy, sets: list[Setting]) -> dict:
    df = table(None, sets, out / "sweep")
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    write_text_atomic(out / "convergence.csv", buf.getvalue())
    v = verdicts(df, frozenset(ld.name for ld in study.ladders if ld.sensitivity))
    doc = {"study": study.to_dict(), "tolerances": {"e1_rel": E1_TOLERANCE, "Br": BR_TOLERANCE},
           "settings": v, "defaults": default_lines(v), "n_runs": int(df["run_dir"].nunique()),
           "n_failed": int(df.drop_duplicates("run_dir")["status"].ne("completed").sum())}
    write_text_atomic(out / "convergence.json", json.dumps(_clean(doc), indent=2, default=str) + "\n")
    floors = noise_floor(df)
    figure(df, floors, out / "convergence_e1.png", metric="e_event")
    figure(df, floors, out / "convergence_br.png", metric="Br")
    write_text_atomic(out / "convergence.md", markdown(df, doc))
    return doc


def restrict(study: ConvergenceStudy, scenes=None, ladders=None, seeds=None) -> ConvergenceStudy:
    """Only the named points / settings, the first ``seeds`` seeds (ValueError on unknown names)."""
    sc = _pick(study.scenes, scenes, "point") if scenes else study.scenes
    ld = _pick(study.ladders, ladders, "setting") if ladders else study.ladders
    sd = tuple(range(1, int(seeds) + 1)) if seeds else study.seeds
    return dataclasses.replace(study, scenes=sc, ladders=ld, seeds=sd)


def on_ground(study: ConvergenceStudy, bed_size_ratio: float) -> ConvergenceStudy:
    """The study on a ground of grain D / ``bed_size_ratio`` at every point (the ground's own ladder kept)."""
    from ..scene import bounds
    bounds.check_finite("--ground-grain", bed_size_ratio)
    bounds.check("bed_size_ratio", bed_size_ratio, what="--ground-grain")
    return dataclasses.replace(study, name=f"{study.name}-ground-D/{bed_size_ratio:g}",
                               base={**study.base, "bed_size_ratio": float(bed_size_ratio)})


def run_convergence(out_dir, study: ConvergenceStudy | None = None, executor=None, retry_failed: bool = False,
                    progress: bool = True, engine: str | None = None) -> dict:
    """Run ``study`` (default :func:`full_study`) into ``out_dir/sweep`` and write its tables and figures."""
    study = study or full_study()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sets = settings(study, engine)
    run_sweep(as_sweep(study, sets), out / "sweep", executor=executor, retry_failed=retry_failed, progress=progress)
    return analyse(out, study, sets)


__all__ = ["E1_TOLERANCE", "BR_TOLERANCE", "Ladder", "ConvergenceStudy", "full_study", "quick_study", "settings", "on_ground",
           "verdicts", "run_convergence", "restrict"]
