"""Numerical drop-weight campaign (``rockfrag calibrate``): plan, aggregate, compare, plot.

The campaign follows the paper's calibration (its Fig. 4, after Jimenez-Herrera
et al. 2018 and Tavares et al. 2020): an 88 mm steel ball hits one rock
particle lying on a fixed steel anvil at impact velocities from 1 to 2.5 m/s;
15 trials per level by default, each trial a fresh seeded particle shape.

Energy levels: ``n_levels`` velocities evenly spaced over [1, 2.5] m/s plus
the velocity at which the ball carries 3 J (the paper's size-distribution
energy; 1.464 m/s for a 2.80 kg steel ball), unless it is already a level.
The **nominal specific energy** of a level is the drop-weight convention
E = (ball kinetic energy) / (particle mass) (J/kg); the paper's Pb(E) axis.
Every particle has the volume of a sphere of its size d (the shapes are
scaled to it), so E is the same for every trial of a level. The specific
energy the breakage callback actually measured in the first stressing event
of each trial is reported beside it: the model's Pb is evaluated at both.

Per trial (``trials.csv``): broke (any breakage event), the first event's
measured specific energy and t10 (model, paper Eq. 9), the t10 measured on
the final fragments (mass fraction finer than d/10, fines included), number
of fragments (rock bodies at the end), fines and largest-fragment fractions.
Per level (``pb_curve.csv``): trials, breaks, Pb with its Wilson 95% interval,
and the model's Pb (paper Eqs. 6-8 via ``breakage_plugin``).
The size distribution at 3 J (``psd_3J.csv``): mass passing x d for x on a
fixed grid of size ratios, mean and standard deviation over the broken
trials of the 3 J level, with the model curve (Eq. 10) at their mean t10.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

import breakage_plugin as bp

from ..analysis.calibration_fit import wilson_interval
from ..core.atomic_io import write_csv_atomic, write_text_atomic
from ..core.paths import REPO_ROOT
from ..core.physics import d_eq_from_volume
from ..present.calibration_figure import plot_calibration
from ..run.campaign import CAMPAIGN_DONE, run_chunk
from ..scene.scriptgen import campaign_script, scene_script
from ..scene.kinds.drop_weight import DropWeightSpec
from ..sweep.executors import LocalExecutor

__all__ = [
    "BALL_DIAMETER_M",
    "V_MIN_M_PER_S",
    "V_MAX_M_PER_S",
    "PSD_ENERGY_J",
    "DEFAULT_PARTICLE_SIZE_M",
    "ball_mass_kg",
    "velocity_for_ball_energy",
    "campaign_levels",
    "particle_mass_kg",
    "nominal_specific_energy",
    "trial_seed",
    "PSD_SIZE_RATIOS",
    "passing_at_ratios",
    "TRIAL_COLUMNS",
    "PB_COLUMNS",
    "pb_curve",
    "psd_at_energy",
]

BALL_DIAMETER_M = 0.088
V_MIN_M_PER_S = 1.0
V_MAX_M_PER_S = 2.5
PSD_ENERGY_J = 3.0
#: default particle size (m): a 45-53 mm drop-weight size class, the same for every lithology
#: (with Table 3 and the nominal energy the model's Pb then spans a transition for all three)
DEFAULT_PARTICLE_SIZE_M = 0.05
DEFAULT_LEVELS = 4
DEFAULT_TRIALS = 15
#: campaign fidelity: simulated time limit of a trial (s; the ball's contact lasts about 1 ms) and the
#: smallest simulated fragment as a fraction of d (smaller ones are fines); see docs/calibration.md
DEFAULT_TRIAL_MAX_TIME_S = 0.005
DEFAULT_MIN_FRAGMENT_FRACTION = 0.2
#: size ratios x = size / d of the reported size distribution (the t_n sieves and 1)
PSD_SIZE_RATIOS = np.array([1 / 75, 1 / 50, 1 / 25, 1 / 10, 1 / 4, 1 / 2, 1 / 1.5, 1 / 1.2, 1.0])


def ball_mass_kg(diameter_m: float = BALL_DIAMETER_M) -> float:
    """Mass of the steel ball (density of ``steel`` in data/materials.toml)."""
    rho = bp.load_material("steel").density_kg_per_m3
    return rho * math.pi / 6.0 * diameter_m ** 3


def velocity_for_ball_energy(energy_j: float, diameter_m: float = BALL_DIAMETER_M) -> float:
    """Impact velocity (m/s) at which the ball's kinetic energy is ``energy_j``."""
    return math.sqrt(2.0 * energy_j / ball_mass_kg(diameter_m))


def campaign_levels(n_levels: int = DEFAULT_LEVELS, include_psd_energy: bool = True) -> np.ndarray:
    """Impact velocities (m/s) of the energy levels, ascending (see the module docstring)."""
    if isinstance(n_levels, bool) or int(n_levels) != n_levels or n_levels < 1:
        raise ValueError(f"n_levels must be an integer >= 1, got {n_levels!r}")
    v = np.linspace(V_MIN_M_PER_S, V_MAX_M_PER_S, int(n_levels)) if n_levels > 1 else np.array([V_MIN_M_PER_S])
    if include_psd_energy:
        v3 = velocity_for_ball_energy(PSD_ENERGY_J)
        if not np.any(np.isclose(v, v3, rtol=1e-6)):
            v = np.sort(np.append(v, v3))
    return v


def particle_mass_kg(particle_size_m, material) -> np.ndarray:
    """Mass of a particle of equivalent diameter d (kg)."""
    mat = bp.as_material(material)
    return mat.density_kg_per_m3 * math.pi / 6.0 * np.asarray(particle_size_m, dtype=float) ** 3


def nominal_specific_energy(velocity_m_per_s, particle_size_m, material) -> np.ndarray:
    """Drop-weight specific energy (J/kg): ball kinetic energy / particle mass."""
    k = 0.5 * ball_mass_kg() * np.asarray(velocity_m_per_s, dtype=float) ** 2
    return k / particle_mass_kg(particle_size_m, material)


def trial_seed(base_seed: int, lithology: str, size_index: int, level_index: int, trial: int) -> int:
    """A distinct, reproducible seed for every trial (stable across runs and machines)."""
    lith = sum((i + 1) * ord(c) for i, c in enumerate(lithology)) % 997
    return int(base_seed) * 1_000_003 + lith * 100_000 + size_index * 10_000 + level_index * 1000 + trial


# --------------------------------------------------------------------------- per-trial sizes
def passing_at_ratios(fragment_volumes_m3, fines_class_upper_m, fines_mass_kg, density_kg_per_m3: float,
                      parent_size_m: float, ratios=PSD_SIZE_RATIOS) -> np.ndarray:
    """Mass fraction of one trial's products finer than x d, for x in ``ratios``.

    Fragments by their equivalent diameter; fines at their class's upper size
    (sieve convention, as in ``workflows.analysis.distributions``). Strictly finer: a body
    of exactly x d does not pass x d; an unbroken particle passes nothing below d.
    """
    vol = np.asarray(fragment_volumes_m3, dtype=float)
    sizes = d_eq_from_volume(vol)
    masses = vol * float(density_kg_per_m3)
    fs = np.asarray(fines_class_upper_m, dtype=float)
    fm = np.asarray(fines_mass_kg, dtype=float)
    total = masses.sum() + fm.sum()
    if total <= 0:
        raise ValueError("passing_at_ratios: no mass in the trial's products")
    cut = np.asarray(ratios, dtype=float) * float(parent_size_m) * (1 + 1e-9)
    frag = np.array([masses[sizes < c * (1 - 2e-9)].sum() for c in cut])
    fines = np.array([fm[fs <= c].sum() for c in cut])
    return (frag + fines) / total


# --------------------------------------------------------------------------- aggregation
TRIAL_COLUMNS = [
    "lithology", "particle_size_m", "level", "velocity_m_per_s", "ball_energy_j", "specific_energy_j_per_kg",
    "trial", "seed", "broke", "n_breakage_events", "event_specific_energy_j_per_kg", "t10",
    "t10_measured", "n_fragments", "fines_fraction", "largest_fragment_fraction", "emin_scaling", "t10_stressing",
]

PB_COLUMNS = [
    "lithology", "particle_size_m", "level", "velocity_m_per_s", "ball_energy_j", "specific_energy_j_per_kg",
    "trials", "breaks", "pb", "pb_lo95", "pb_hi95", "pb_model", "mean_event_specific_energy_j_per_kg",
    "pb_model_at_event_energy", "emin_scaling",
    "t10_measured_mean", "t10_measured_lo95", "t10_measured_hi95", "t10_stressing_mean", "t10_within_band",
]


def pb_curve(trials: pd.DataFrame, emin_scaling: str = "vogel_peukert", materials: dict | None = None) -> pd.DataFrame:
    """Per (lithology, particle size, level): counts, Pb with Wilson 95% interval, model Pb.

    ``pb_model``: paper Eqs. 6-8 at the level's nominal specific energy;
    ``pb_model_at_event_energy``: the mean over trials of the model Pb at each
    trial's measured first-event energy (NaN where no event was recorded).
    ``materials`` maps lithology -> Material (default: data/materials.toml).
    """
    missing = [c for c in ("lithology", "particle_size_m", "level", "velocity_m_per_s",
                           "specific_energy_j_per_kg", "broke") if c not in trials.columns]
    if missing:
        raise ValueError(f"trials table lacks column(s) {missing}")
    rows = []
    for (lith, d, level), g in trials.groupby(["lithology", "particle_size_m", "level"], sort=True):
        mat = (materials or {}).get(lith) or bp.load_material(lith)
        n = int(len(g))
        k = int(g["broke"].astype(bool).sum())
        lo, hi = wilson_interval([k], [n])
        e = float(g["specific_energy_j_per_kg"].mean())
        ee = g["event_specific_energy_j_per_kg"].to_numpy(dtype=float) if "event_specific_energy_j_per_kg" in g \
            else np.full(n, np.nan)
        ok = np.isfinite(ee)
        pb_ev = float(np.mean(bp.breakage_probability(ee[ok], np.full(ok.sum(), d), mat, emin_scaling=emin_scaling))) \
            if ok.any() else math.nan
        rows.append({
            "lithology": lith, "particle_size_m": float(d), "level": int(level),
            "velocity_m_per_s": float(g["velocity_m_per_s"].mean()),
            "ball_energy_j": 0.5 * ball_mass_kg() * float(g["velocity_m_per_s"].mean()) ** 2,
            "specific_energy_j_per_kg": e, "trials": n, "breaks": k, "pb": k / n,
            "pb_lo95": float(lo[0]), "pb_hi95": float(hi[0]),
            "pb_model": float(bp.breakage_probability(e, float(d), mat, emin_scaling=emin_scaling)),
            "mean_event_specific_energy_j_per_kg": float(np.mean(ee[ok])) if ok.any() else math.nan,
            "pb_model_at_event_energy": pb_ev, "emin_scaling": emin_scaling,
            **_t10_band(g),
        })
    return pd.DataFrame(rows, columns=PB_COLUMNS)


def _t10_band(g: pd.DataFrame) -> dict:
    """The level's broken trials: mean t10 measured on their products with its 95 % interval (mean
    +- 1.96 standard errors), the mean of Eq. 9's t10 of each trial's whole stressing (Table 3's curve
    at the energy the particle received), and whether that lies inside the interval."""
    b = g[g["broke"].astype(bool)] if "t10_measured" in g else g.iloc[0:0]
    t = b["t10_measured"].to_numpy(dtype=float) if len(b) else np.empty(0)
    s = b["t10_stressing"].to_numpy(dtype=float) if "t10_stressing" in b else np.full(len(t), np.nan)
    if len(t) < 2 or not np.isfinite(s).any():
        return {"t10_measured_mean": float(t.mean()) if len(t) else math.nan, "t10_measured_lo95": math.nan,
                "t10_measured_hi95": math.nan, "t10_stressing_mean": float(np.nanmean(s)) if np.isfinite(s).any()
                else math.nan, "t10_within_band": None}
    m, half = float(t.mean()), 1.96 * float(t.std(ddof=1)) / math.sqrt(len(t))
    curve = float(np.nanmean(s))
    return {"t10_measured_mean": m, "t10_measured_lo95": m - half, "t10_measured_hi95": m + half,
            "t10_stressing_mean": curve, "t10_within_band": bool(m - half <= curve <= m + half)}


def psd_at_energy(trials: pd.DataFrame, passing: dict, energy_j: float = PSD_ENERGY_J,
                  materials: dict | None = None) -> pd.DataFrame:
    """Size distribution of the broken trials at the level closest to ``energy_j`` (ball energy).

    ``passing`` maps (lithology, particle_size_m, level, trial) -> array of the
    passing fractions at :data:`PSD_SIZE_RATIOS`. Returns one row per
    (lithology, particle size, ratio): mean, std, min, max over broken trials,
    the number of trials used, their mean model t10, and the model curve
    (``breakage_plugin.progeny_passing`` at that mean t10).
    """
    rows = []
    for (lith, d), g in trials.groupby(["lithology", "particle_size_m"], sort=True):
        e_ball = 0.5 * ball_mass_kg() * g["velocity_m_per_s"] ** 2
        lvl = int(g.loc[(e_ball - energy_j).abs().idxmin(), "level"])
        sel = g[(g["level"] == lvl) & g["broke"].astype(bool)]
        mat = (materials or {}).get(lith) or bp.load_material(lith)
        curves = [passing[(lith, d, lvl, int(t))] for t in sel["trial"] if (lith, d, lvl, int(t)) in passing]
        arr = np.array(curves) if curves else np.full((0, len(PSD_SIZE_RATIOS)), np.nan)
        t10m = float(np.nanmean(sel["t10"])) if len(sel) and np.isfinite(sel["t10"]).any() else math.nan
        model = np.asarray(bp.progeny_passing(PSD_SIZE_RATIOS, t10m, mat)) if math.isfinite(t10m) \
            else np.full(len(PSD_SIZE_RATIOS), np.nan)
        for j, x in enumerate(PSD_SIZE_RATIOS):
            col = arr[:, j] if len(arr) else np.array([np.nan])
            rows.append({
                "lithology": lith, "particle_size_m": float(d), "level": lvl,
                "ball_energy_j": float(0.5 * ball_mass_kg() * g.loc[g["level"] == lvl, "velocity_m_per_s"].mean() ** 2),
                "size_ratio": float(x), "size_m": float(x * d), "n_trials": int(len(arr)),
                "passing_mean": float(np.mean(col)) if len(arr) else math.nan,
                "passing_std": float(np.std(col, ddof=1)) if len(arr) > 1 else math.nan,
                "passing_min": float(np.min(col)) if len(arr) else math.nan,
                "passing_max": float(np.max(col)) if len(arr) else math.nan,
                "t10_model_mean": t10m, "passing_model": float(model[j]),
            })
    return pd.DataFrame(rows)


@dataclass
class CampaignPlan:
    """Every trial of a campaign: one row per trial (before running)."""

    lithologies: list
    particle_sizes_m: list
    velocities_m_per_s: np.ndarray
    trials: int
    base_seed: int

    def table(self) -> pd.DataFrame:
        rows = []
        for lith in self.lithologies:
            mat = bp.load_material(lith)
            for si, d in enumerate(self.particle_sizes_m):
                for li, v in enumerate(self.velocities_m_per_s):
                    for t in range(self.trials):
                        rows.append({
                            "lithology": lith, "particle_size_m": float(d), "level": li,
                            "velocity_m_per_s": float(v), "ball_energy_j": 0.5 * ball_mass_kg() * float(v) ** 2,
                            "specific_energy_j_per_kg": float(nominal_specific_energy(v, d, mat)),
                            "trial": t, "seed": trial_seed(self.base_seed, lith, si, li, t),
                        })
        return pd.DataFrame(rows)


# --------------------------------------------------------------------------- running the campaign
def trial_key(lithology: str, particle_size_m: float, level: int, trial: int) -> str:
    return f"{lithology}_d{particle_size_m:g}_l{level}_t{trial:02d}"


def trial_specs(plan: pd.DataFrame, emin_scaling: str = "vogel_peukert", fragment_representation: str = "sphere",
                max_time_s: float | None = DEFAULT_TRIAL_MAX_TIME_S,
                min_fragment_fraction: float | None = DEFAULT_MIN_FRAGMENT_FRACTION, **spec_kw) -> list:
    """One validated ``DropWeightSpec`` per row of ``plan`` (breakage enabled), in plan order.

    ``min_fragment_fraction`` sets ``min_fragment_size_m`` = fraction x d (None: the scene's default).
    """
    specs = []
    for r in plan.itertuples(index=False):
        kw = dict(spec_kw)
        if min_fragment_fraction is not None:
            kw["min_fragment_size_m"] = float(min_fragment_fraction) * float(r.particle_size_m)
        spec = DropWeightSpec(lithology=r.lithology, particle_size_m=float(r.particle_size_m),
                              velocity_m_per_s=float(r.velocity_m_per_s), seed=int(r.seed), breakage_enabled=True,
                              size_law=emin_scaling, fragment_representation=fragment_representation,
                              vtk_frames=0, max_time_s=max_time_s, **kw)
        specs.append(spec.validate())
    return specs


def _chunks(plan: pd.DataFrame, workers: int, max_chunk: int) -> list:
    """Split the plan into chunks (lists of row indices): per (lithology, size), levels interleaved."""
    out = []
    for _, g in plan.groupby(["lithology", "particle_size_m"], sort=False):
        idx = list(g.sort_values(["trial", "level"]).index)  # interleave levels: balanced cost
        n = max(workers, math.ceil(len(idx) / max_chunk))
        n = min(n, len(idx))
        out += [idx[j::n] for j in range(n)]
    return out


@dataclass
class CalibrationResult:
    out_dir: Path
    n_trials: int
    n_done: int
    chunks: list
    wall_s: float
    files: list
    t10_band: list = field(default_factory=list)   # per level: (lithology, E nominal, measured mean, lo, hi, Eq. 9, inside)

    @property
    def ok(self) -> bool:
        return self.n_done == self.n_trials and all(c["ok"] for c in self.chunks)

    def summary_lines(self) -> list:
        lines = [f"calibration campaign: {self.n_done}/{self.n_trials} trials done in {self.wall_s:.0f} s "
                 f"({len(self.chunks)} YADE processes run now)"]
        for c in self.chunks:
            if not c["ok"]:
                lines.append(f"  FAILED chunk {c['chunk']}: {c['message']}")
        for lith, e, m, lo, hi, curve, inside in self.t10_band:
            lines.append(f"  {lith} at {e:.3g} J/kg: t10 of the products {m:.3f} [{lo:.3f}, {hi:.3f}], Eq. 9 at the "
                         f"whole stressing's energy {curve:.3f}: {'inside' if inside else 'OUTSIDE'} the 95 % band")
        lines += [f"  wrote {f}" for f in self.files]
        return lines


def run_campaign_trials(plan: pd.DataFrame, out_dir, workers: int | None = None, timeout_s: float | None = 3600.0,
                        force: bool = False, max_chunk: int = 40, emin_scaling: str = "vogel_peukert",
                        fragment_representation: str = "sphere", repo_root=None, **spec_kw) -> tuple:
    """Run every trial of ``plan`` in chunks, several trials per YADE process; resumes.

    Returns (results DataFrame joined to the plan, fragments, fines, chunk outcomes).
    A chunk directory (``out_dir/campaign/<chunk>``) whose campaign.json differs
    from the new one is refused unless ``force`` (then it is cleared). The chunks run side by
    side on the sweep layer's local executor (``workers`` YADE processes), each through
    ``run.campaign.run_chunk`` (relaunched after a crash, killed when hung).
    """
    repo_root = Path(repo_root) if repo_root else REPO_ROOT
    workers = workers or os.cpu_count() or 1
    specs = trial_specs(plan, emin_scaling=emin_scaling, fragment_representation=fragment_representation, **spec_kw)
    plan = plan.copy()
    plan["key"] = [trial_key(r.lithology, r.particle_size_m, r.level, r.trial) for r in plan.itertuples()]
    base = Path(out_dir) / "campaign"
    chunk_dirs, todo = [], []
    for j, idx in enumerate(_chunks(plan, workers, max_chunk)):
        first = plan.loc[idx[0]]
        cdir = base / f"{first['lithology']}_d{first['particle_size_m']:g}_c{j:02d}"
        trials = []
        scene = None
        for i in idx:
            params = specs[plan.index.get_loc(i)].to_params(repo_root)
            text_i = scene_script(params, repo_root)
            if scene is not None and text_i != scene:
                raise RuntimeError(f"trials of chunk {cdir.name} need different scene scripts")
            scene = text_i
            trials.append({"key": plan.at[i, "key"], "params": params})
        cfg = {"trials": trials}
        text = json.dumps(cfg, indent=1, sort_keys=True)
        cpath = cdir / "campaign.json"
        if cpath.is_file() and cpath.read_text() != text:
            if not force:
                raise ValueError(f"{cdir} holds a campaign with other inputs; use --force or another --out")
            shutil.rmtree(cdir)
        elif force and cdir.exists():
            shutil.rmtree(cdir)
        cdir.mkdir(parents=True, exist_ok=True)
        if not cpath.is_file():
            write_text_atomic(cpath, text)
        write_text_atomic(cdir / "scene_template.py", scene)
        write_text_atomic(cdir / "campaign.py", campaign_script(repo_root))
        chunk_dirs.append(cdir)
        if not (cdir / CAMPAIGN_DONE).is_file():
            todo.append({"name": cdir.name, "chunk_dir": str(cdir), "timeout_s": timeout_s})
    outcomes = list(LocalExecutor(workers).run(todo, str(base), run_chunk)) if todo else []
    res, frs, fis = [], [], []
    for c in chunk_dirs:
        for name, acc in (("trial_results.csv", res), ("trial_fragments.csv", frs), ("trial_fines.csv", fis)):
            p = c / name
            if p.is_file() and p.stat().st_size > 0:
                acc.append(pd.read_csv(p))
    results = pd.concat(res, ignore_index=True) if res else pd.DataFrame(columns=["key"])
    frags = pd.concat(frs, ignore_index=True) if frs else pd.DataFrame(columns=["key", "volume_m3", "generation"])
    fines = pd.concat(fis, ignore_index=True) if fis else pd.DataFrame(columns=["key", "class_upper_m", "mass_kg"])
    return plan, results, frags, fines, outcomes


def assemble_trials(plan: pd.DataFrame, results: pd.DataFrame, frags: pd.DataFrame, fines: pd.DataFrame,
                    emin_scaling: str) -> tuple:
    """``trials.csv`` rows (:data:`TRIAL_COLUMNS`, done trials only) and the per-trial passing curves.

    Trials whose run failed inside the campaign (``end_reason`` "failed: ...") are left out.
    """
    if len(results) and "end_reason" in results:
        results = results[~results["end_reason"].astype(str).str.startswith("failed")]
    merged = plan.merge(results.drop(columns=[c for c in ("seed", "velocity_m_per_s") if c in results]),
                        on="key", how="inner")
    fr_by = {k: g for k, g in frags.groupby("key")}
    fi_by = {k: g for k, g in fines.groupby("key")} if len(fines) else {}
    rows, passing = [], {}
    for r in merged.itertuples(index=False):
        mat = bp.load_material(r.lithology)
        fr = fr_by.get(r.key)
        vol = fr["volume_m3"].to_numpy(float) if fr is not None else np.empty(0)
        fi = fi_by.get(r.key)
        fs = fi["class_upper_m"].to_numpy(float) if fi is not None else np.empty(0)
        fm = fi["mass_kg"].to_numpy(float) if fi is not None else np.empty(0)
        curve = passing_at_ratios(vol, fs, fm, mat.density_kg_per_m3, r.particle_size_m)
        key = (r.lithology, float(r.particle_size_m), int(r.level), int(r.trial))
        passing[key] = curve
        t10m = float(passing_at_ratios(vol, fs, fm, mat.density_kg_per_m3, r.particle_size_m, ratios=[0.1])[0])
        m0 = float(r.initial_mass_kg)
        rows.append({
            "lithology": r.lithology, "particle_size_m": float(r.particle_size_m), "level": int(r.level),
            "velocity_m_per_s": float(r.velocity_m_per_s), "ball_energy_j": float(r.ball_energy_j),
            "specific_energy_j_per_kg": float(r.specific_energy_j_per_kg), "trial": int(r.trial), "seed": int(r.seed),
            "broke": bool(r.broke), "n_breakage_events": int(r.n_breakage_events),
            "event_specific_energy_j_per_kg": float(r.event_specific_energy_j_per_kg)
            if pd.notna(r.event_specific_energy_j_per_kg) else math.nan,
            "t10": float(r.t10) if pd.notna(r.t10) else math.nan, "t10_measured": t10m,
            "n_fragments": int(r.n_fragments), "fines_fraction": float(r.fines_mass_kg) / m0,
            "largest_fragment_fraction": float(r.largest_fragment_mass_kg) / m0, "emin_scaling": emin_scaling,
            "t10_stressing": float(r.t10_stressing) if "t10_stressing" in merged and pd.notna(r.t10_stressing)
            else math.nan,
        })
    return pd.DataFrame(rows, columns=TRIAL_COLUMNS), passing


def run_calibration(lithologies, out_dir, particle_sizes_m=(DEFAULT_PARTICLE_SIZE_M,), trials: int = DEFAULT_TRIALS,
                    levels: int = DEFAULT_LEVELS, base_seed: int = 1, emin_scaling: str = "vogel_peukert",
                    workers: int | None = None, timeout_s: float | None = 3600.0, force: bool = False,
                    reference: pd.DataFrame | None = None, fragment_representation: str = "sphere",
                    max_chunk: int = 40, **spec_kw) -> CalibrationResult:
    """The whole campaign: run (resuming), then trials.csv, pb_curve.csv, psd_3J.csv, the figure."""
    t0 = time.monotonic()
    out_dir = Path(out_dir)
    plan = CampaignPlan(list(lithologies), [float(d) for d in particle_sizes_m], campaign_levels(levels),
                        int(trials), int(base_seed)).table()
    plan, results, frags, fines, outcomes = run_campaign_trials(
        plan, out_dir, workers=workers, timeout_s=timeout_s, force=force, max_chunk=max_chunk,
        emin_scaling=emin_scaling, fragment_representation=fragment_representation, **spec_kw)
    tr, passing = assemble_trials(plan, results, frags, fines, emin_scaling)
    files = []
    note = (f"rockfrag calibrate: numerical drop-weight campaign ({fragment_representation} fragments, "
            f"Emin scaling {emin_scaling}); specific_energy_j_per_kg = ball kinetic energy / particle mass")
    files.append(write_csv_atomic(tr, out_dir / "trials.csv", note))
    if len(tr):
        pb = pb_curve(tr, emin_scaling=emin_scaling)
        files.append(write_csv_atomic(pb, out_dir / "pb_curve.csv", note + "; Pb interval: Wilson 95%; t10 band: mean "
                                      "+- 1.96 standard errors of the broken trials' products"))
        psd = psd_at_energy(tr, passing)
        files.append(write_csv_atomic(psd, out_dir / "psd_3J.csv", note + "; broken trials of the level nearest 3 J"))
        files += plot_calibration(pb, psd, out_dir / "calibration", reference=reference, emin_scaling=emin_scaling,
                                  psd_energy_j=PSD_ENERGY_J)
    wall = time.monotonic() - t0
    n_failed = int(results["end_reason"].astype(str).str.startswith("failed").sum()) if len(results) else 0
    summary = {"trials_planned": int(len(plan)), "trials_done": int(len(tr)), "trials_failed": n_failed,
               "wall_s_this_call": wall,
               "yade_processes_run_now": len(outcomes), "chunks": outcomes,
               "trial_wall_s_median": float(results["wall_s"].median()) if len(results) else None,
               "lithologies": list(lithologies), "particle_sizes_m": [float(d) for d in particle_sizes_m],
               "velocities_m_per_s": [float(v) for v in campaign_levels(levels)], "trials_per_level": int(trials),
               "fragment_representation": fragment_representation, "emin_scaling": emin_scaling,
               "trial_settings": {"max_time_s": spec_kw.get("max_time_s", DEFAULT_TRIAL_MAX_TIME_S),
                                  "min_fragment_fraction": spec_kw.get("min_fragment_fraction",
                                                                       DEFAULT_MIN_FRAGMENT_FRACTION),
                                  **{k: v for k, v in spec_kw.items()
                                     if k not in ("max_time_s", "min_fragment_fraction")}}}
    write_text_atomic(out_dir / "campaign_summary.json", json.dumps(summary, indent=2, default=float) + "\n")
    files.append(out_dir / "campaign_summary.json")
    band = [] if not len(tr) else [
        (r.lithology, r.specific_energy_j_per_kg, r.t10_measured_mean, r.t10_measured_lo95, r.t10_measured_hi95,
         r.t10_stressing_mean, r.t10_within_band) for r in pb.itertuples() if r.t10_within_band is not None]
    return CalibrationResult(out_dir, int(len(plan)), int(len(tr)), outcomes, wall, files, band)
