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

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

import breakage_plugin as bp

from .calibration_fit import wilson_interval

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
    "plot_calibration",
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
    (sieve convention, as in ``workflows.distributions``). Strictly finer: a body
    of exactly x d does not pass x d; an unbroken particle passes nothing below d.
    """
    vol = np.asarray(fragment_volumes_m3, dtype=float)
    sizes = np.cbrt(6.0 * vol / math.pi)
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
    "t10_measured", "n_fragments", "fines_fraction", "largest_fragment_fraction", "emin_scaling",
]

PB_COLUMNS = [
    "lithology", "particle_size_m", "level", "velocity_m_per_s", "ball_energy_j", "specific_energy_j_per_kg",
    "trials", "breaks", "pb", "pb_lo95", "pb_hi95", "pb_model", "mean_event_specific_energy_j_per_kg",
    "pb_model_at_event_energy", "emin_scaling",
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
        })
    return pd.DataFrame(rows, columns=PB_COLUMNS)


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


def atomic_write_csv(df: pd.DataFrame, path, header_comment: str | None = None) -> Path:
    """Write a DataFrame as CSV through a temporary file and os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            if header_comment:
                for line in header_comment.splitlines():
                    fh.write(f"# {line}\n")
            df.to_csv(fh, index=False, float_format="%.6g")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


# --------------------------------------------------------------------------- figure
def plot_calibration(pb: pd.DataFrame, psd: pd.DataFrame, out_base, reference: pd.DataFrame | None = None,
                     emin_scaling: str = "vogel_peukert") -> list:
    """The calibration figure (like the paper's Fig. 4), ``out_base``.png and .svg.

    Panel a: Pb against nominal specific energy per lithology (markers with
    Wilson 95% bars) and the model curve (paper Eqs. 6-8) per lithology and
    particle size; reference data (if given: columns specific_energy_j_per_kg,
    trials, breaks) as open squares. Panel b: the mass passing against size
    ratio at the 3 J level: mean over broken trials, a band min-max, and the
    model curve (Eq. 10 at the trials' mean t10).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    groups = list(pb.groupby(["lithology", "particle_size_m"], sort=True))
    for i, ((lith, d), g) in enumerate(groups):
        c = colors[i % len(colors)]
        mat = bp.load_material(lith)
        e = g["specific_energy_j_per_kg"].to_numpy()
        yerr = np.vstack([g["pb"] - g["pb_lo95"], g["pb_hi95"] - g["pb"]])
        ax.errorbar(e, g["pb"], yerr=yerr, fmt="o", color=c, capsize=3,
                    label=f"{lith}, d = {d * 1000:g} mm: simulated (Wilson 95%)")
        ee = np.geomspace(max(e.min() / 3, 1e-3), e.max() * 2, 300)
        ax.plot(ee, bp.breakage_probability(ee, np.full(ee.shape, d), mat, emin_scaling=emin_scaling), "-",
                color=c, lw=1.2, label=f"{lith}, d = {d * 1000:g} mm: model Eqs. 6-8")
    if reference is not None and len(reference):
        ax.plot(reference["specific_energy_j_per_kg"], reference["breaks"] / reference["trials"], "ks",
                mfc="none", ms=7, label="reference data (user file)")
    ax.set_xscale("log")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("specific impact energy E (J/kg), ball energy / particle mass")
    ax.set_ylabel("breakage probability Pb (–)")
    ax.set_title(f"a  Pb against specific energy (Emin scaling: {emin_scaling})", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    for i, ((lith, d), g) in enumerate(psd.groupby(["lithology", "particle_size_m"], sort=True)):
        c = colors[i % len(colors)]
        x = g["size_m"].to_numpy() * 1000
        if np.isfinite(g["passing_mean"]).any():
            bx.fill_between(x, g["passing_min"], g["passing_max"], color=c, alpha=0.15)
            bx.plot(x, g["passing_mean"], "o-", color=c, ms=4,
                    label=f"{lith}, d = {d * 1000:g} mm: mean of {int(g['n_trials'].iloc[0])} broken trials "
                          f"(band: min-max)")
            bx.plot(x, g["passing_model"], "--", color=c, lw=1,
                    label=f"{lith}: model Eq. 10 at mean t10 = {g['t10_model_mean'].iloc[0]:.3f}")
        else:
            bx.plot([], [], "o", color=c, label=f"{lith}, d = {d * 1000:g} mm: no trial broke at this level")
    e3 = psd["ball_energy_j"].iloc[0] if len(psd) else PSD_ENERGY_J
    bx.set_xscale("log")
    bx.set_ylim(-0.02, 1.02)
    bx.set_xlabel("size (mm)")
    bx.set_ylabel("cumulative mass passing (–)")
    bx.set_title(f"b  fragment size distribution at {e3:.2f} J (ball energy)", fontsize=10)
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    out_base = Path(out_base)
    out_base.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "svg"):
        p = out_base.with_suffix(f".{ext}")
        tmp = p.with_name(f".{p.stem}.tmp.{ext}")
        fig.savefig(tmp, dpi=150)
        os.replace(tmp, p)
        paths.append(p)
    plt.close(fig)
    return paths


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
