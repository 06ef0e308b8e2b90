"""Analysis of run directories into tables: breakage.csv and fits.json.

``tabulate(paths, out_dir)`` takes run directories (holding ``params.json``) or parents
containing them, skips runs whose ``run.json`` does not say ``completed`` (with a warning
line), and for every run computes F0, Fc (fragments plus fines) and Fu on one log-size
grid, then Br, Bp (paper Eq. 12), eta and l = h/D; then the saturation fits per lithology,
the master curve (Eq. 13) across lithologies, the Weibull fits of Br per lithology
(Eqs. 14-17) and m against the specific impact energy g h. Figures and report are the
``present`` layer's (``present.analysis_outputs.analyze`` does both steps).

The initial distribution F0 of a run is its block (or drop-weight particle): one body,
sized from ``params.json`` (``initial_volume_m3`` / ``block_volume_m3`` /
``particle_volume_m3``) when recorded, else from ``breakage.json``'s
``initial_rock_mass_kg`` and the density, else from mass conservation (fragments plus
fines); ``mass_balance_rel`` in breakage.csv says how well fragments plus fines add up.
The fall height is ``height_m``; a drop-weight run without one uses the equivalent height
v^2 / (2 g) of its impact velocity.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from breakage_plugin import load_material
from breakage_plugin.criterion import rock_material
from breakage_plugin.size_law import as_size_law

from ..core.atomic_io import write_text_atomic
from ..core.nodes import check_length, kind_of
from ..core.physics import G_M_PER_S2, d_eq_from_volume
from ..scene.fidelity import DEFAULT_FIDELITY
from ..run.rundir import KEPT_STATUSES, MASS_BALANCE_TOL, check_outputs, read_params, run_status
from . import fits as F
from .breakage_metrics import (length_ratio, normalised_breakage_index, potential_breakage, relative_breakage,
                               specific_impact_energy_j_per_kg)
from .distributions import (DEFAULT_D_MIN_RATIO, DEFAULT_FRACTAL_DIMENSION, DEFAULT_N_GRID, DEFAULT_ULTIMATE,
                            ULTIMATES, RunDistributions, run_distributions)
from .fate import FATE_COLUMNS, fate_row, fate_summary
from .reading import Inconsistent, density_from_params, read_fines, read_fragments
from .scaling_variable import fit_scaling_exponent, size_law_kappa

__all__ = ["AnalysisOptions", "AnalysisResult", "NothingAnalysed", "find_run_dirs", "analyze_run", "compute_fits", "tabulate",
           "BREAKAGE_COLUMNS"]

#: the smallest size of the resolved Br (``Br_resolved``), / dM: the one fidelity's fragment cut-off
RESOLVED_D_MIN_D = DEFAULT_FIDELITY.min_fragment_D

BREAKAGE_COLUMNS = ["lithology", "D_m", "h_m", "l", "Br", "Br_resolved", "Bp", "eta", "n_fragments", "largest_fragment_fraction",
                    "fines_fraction", "seed", "run_dir", "scene", "energy_j_per_kg", "d0_m", "d0_source",
                    "d_min_m", "fractal_dimension", "mass_balance_rel", "e_min_ref_j_per_kg", "size_factor",
                    "ultimate"] + FATE_COLUMNS


@dataclass(frozen=True)
class AnalysisOptions:
    """Settings of an analysis (recorded in fits.json)."""

    ultimate: str = DEFAULT_ULTIMATE                 # Fu: "hardin" (all finer than dm), "model" or "fractal"
    fractal_dimension: float = DEFAULT_FRACTAL_DIMENSION
    d_min_ratio: float = DEFAULT_D_MIN_RATIO
    d_min_m: float | None = None
    n_grid: int = DEFAULT_N_GRID
    n_boot: int = F.DEFAULT_N_BOOT
    seed: int = 0
    figures: bool = True

    def __post_init__(self):
        if self.ultimate not in ULTIMATES:
            raise ValueError(f"ultimate={self.ultimate!r} must be one of {ULTIMATES}")
        if not (math.isfinite(self.fractal_dimension) and 0 < self.fractal_dimension < 3):
            raise ValueError(f"fractal_dimension={self.fractal_dimension!r} must lie in (0, 3)")
        if not (math.isfinite(self.d_min_ratio) and 0 < self.d_min_ratio < 1):
            raise ValueError(f"d_min_ratio={self.d_min_ratio!r} must lie in (0, 1)")
        if self.d_min_m is not None and not (math.isfinite(self.d_min_m) and self.d_min_m > 0):
            raise ValueError(f"d_min_m={self.d_min_m!r} must be finite and > 0")
        if int(self.n_grid) != self.n_grid or self.n_grid < 2:
            raise ValueError(f"n_grid={self.n_grid!r} must be an integer >= 2")
        if int(self.n_boot) != self.n_boot or self.n_boot < 0:
            raise ValueError(f"n_boot={self.n_boot!r} must be a non-negative integer")


@dataclass
class AnalysisResult:
    out_dir: Path
    breakage: pd.DataFrame
    fits: dict
    report_path: Path | None
    figure_paths: list = field(default_factory=list)
    skipped: list = field(default_factory=list)  # (run_dir, reason)
    refused: list = field(default_factory=list)  # (run_dir, reason): completed runs whose outputs do not match their record
    distributions: list = field(default_factory=list, repr=False)  # (breakage row, RunDistributions) per run

    def headline(self) -> str:
        """One line with the master-curve constants (for the end of ``rockfrag study``)."""
        mc = self.fits.get("master_curve", {})
        if not mc.get("ok"):
            return f"master curve: fit not possible: {mc.get('reason', 'no data')}"
        k1, k2 = mc["params"]["k1"], mc["params"]["k2"]

        def ci(p):
            lo, hi = p["ci95"]
            return f" [{lo:.3g}, {hi:.3g}]" if lo is not None else ""
        return (f"master curve eta = k1 l^k2: k1 = {k1['value']:.3g}{ci(k1)}, k2 = {k2['value']:.3g}{ci(k2)}, "
                f"R^2 = {mc['r2']:.4f} (paper: k1 = 0.32, k2 = -0.15, R^2 > 0.9877)")


# --------------------------------------------------------------------------- helpers
def _warn(msg: str):
    print(f"warning: {msg}", file=sys.stderr)


def find_run_dirs(paths) -> list[Path]:
    """Run directories (holding ``params.json``) among ``paths`` and below them, sorted, unique.

    A path given through a symbolic link is followed; below a path, links to directories are
    followed too (each real directory once, so a link loop ends); a link to nothing or a loop met
    on the way is said in a warning, never skipped in silence. A given path that is a broken
    link, a loop or not a directory is refused."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    found = []
    for p in paths:
        p = Path(p)
        check_length(p, "path")
        kind = kind_of(p)
        if kind is None:
            raise ValueError(f"path {str(p)!r} does not exist")
        if kind in ("symbolic link to nothing", "symbolic link loop"):
            raise ValueError(f"path {str(p)!r} is a {kind} (give run directories or their parents)")
        if not kind.endswith("directory"):
            raise ValueError(f"path {str(p)!r} is not a directory (give run directories or their parents)")
        if (p / "params.json").is_file():
            found.append(p.resolve())
        else:
            found.extend(_walk_run_dirs(p))
    out = sorted(set(found))
    if not out:
        raise ValueError(f"no run directory (a directory with params.json) under {[str(p) for p in paths]}")
    return out


def _walk_run_dirs(top: Path) -> list[Path]:
    """Directories holding params.json below ``top``, following links to directories (each real
    directory once); broken links and loops are warned about."""
    out, seen, todo = [], set(), [top]
    while todo:
        d = todo.pop()
        try:
            st = d.stat()
        except OSError as exc:
            _warn(f"not searched for runs: {d}: {exc.strerror}")
            continue
        if (st.st_dev, st.st_ino) in seen:
            continue
        seen.add((st.st_dev, st.st_ino))
        if d != top and (d / "params.json").is_file():
            out.append(d.resolve())
        try:
            entries = sorted(d.iterdir())
        except OSError as exc:
            _warn(f"not searched for runs: {d}: {exc.strerror}")
            continue
        for e in entries:
            kind = kind_of(e)
            if kind in ("symbolic link to nothing", "symbolic link loop"):
                _warn(f"not followed: {e} is a {kind}")
            elif kind is not None and kind.endswith("directory"):
                todo.append(e)
    return out


def _lookup(params: dict, *keys):
    """First of ``keys`` found in params, else in its scene spec (``params['spec']``)."""
    for where in (params, params.get("spec")):
        if isinstance(where, dict):
            for k in keys:
                if where.get(k) is not None:
                    return where[k]
    return None


def _lithology(params: dict) -> str:
    lith = params.get("lithology")
    if lith is None and isinstance(params.get("material"), dict):
        lith = params["material"].get("name")
    return str(lith) if lith is not None else "unknown"


def _initial_volume(params, frag, fines_mass_kg, density, run_dir=None):
    v = _lookup(params, "initial_volume_m3", "block_volume_m3", "particle_volume_m3")
    if v is not None:
        return float(v), "params"
    bj = Path(run_dir) / "breakage.json" if run_dir is not None else None
    if bj is not None and bj.is_file() and density:
        try:
            m0 = json.loads(bj.read_text()).get("initial_rock_mass_kg")
        except json.JSONDecodeError:
            m0 = None
        if m0 is not None and float(m0) > 0:
            return float(m0) / density, "breakage.json initial_rock_mass_kg"
    vol = float(frag["volume_m3"].sum())
    if fines_mass_kg > 0:
        if not density:
            raise ValueError("fines present but no density in params.json: cannot size the initial block")
        vol += fines_mass_kg / density
    return vol, "mass conservation (fragments + fines)"


def _e_min_ref(params) -> float:
    """The lithology's minimum specific energy Emin,ref (J/kg, paper Table 3), NaN if unknown."""
    mat = params.get("material")
    if isinstance(mat, dict) and mat.get("e_min_ref_j_per_kg") is not None:
        return float(mat["e_min_ref_j_per_kg"])
    try:
        return float(load_material(_lithology(params)).e_min_ref_j_per_kg)
    except Exception:  # unknown lithology name: no Table 3 value
        return float("nan")


def _size_factor(params, D_m: float) -> float:
    """g(D) of the run's size law at the block's size (breakage_plugin/size_law.py; 1 at the
    lithology's dref): the factor on the specific energy in Pb, so that the law predicts the
    exponent of D in Br's scaling variable (scaling_variable.py). NaN without a size law."""
    b, mat = params.get("breakage"), params.get("material")
    if not isinstance(b, dict) or not isinstance(mat, dict) or b.get("size_law") is None or mat.get("d_ref_m") is None:
        return float("nan")
    try:
        return float(as_size_law(b["size_law"], rock_material(mat)).size_factor(D_m, float(mat["d_ref_m"])))
    except (TypeError, ValueError, KeyError):
        return float("nan")


# --------------------------------------------------------------------------- one run
def _display_path(run_dir, out_dir) -> str:
    """``run_dir`` relative to ``out_dir`` when it lies below it (so a study's breakage.csv does not
    depend on where the study directory is), else absolute."""
    run_dir = Path(run_dir).resolve()
    if out_dir is not None:
        try:
            return str(run_dir.relative_to(Path(out_dir).resolve()))
        except ValueError:
            pass
    return str(run_dir)


def _rock_material(params: dict):
    """The run's lithology with its breakage parameters: params.json's material, else data/materials.toml."""
    from breakage_plugin import Material

    m = params.get("material")
    if isinstance(m, dict) and m.get("t10_max") is not None and m.get("tn_alpha_beta"):
        return Material.from_dict(m)
    return load_material(_lithology(params))


def resolved_breakage(sizes: dict, d_max_m: float, n_grid: int = DEFAULT_N_GRID) -> float:
    """Br over the simulated sizes only, [RESOLVED_D_MIN_D dM, dM]: Eq. 12 with dm there and Hardin's Fu.

    ``sizes``: the fragments, initial bodies and fines as :func:`run_distributions` takes them;
    ``d_max_m``: dM of the run's full-range distribution. Below the one fidelity's fragment cut-off
    (0.1 D) the distribution is the fines' record: the progeny curve of the breakage that made them,
    never broken again. The full-range Br (dm = 1e-3 dM) rests on that record and moves with the
    cut-off (+0.09 per halving where every piece breaks again, docs/convergence.md, "The fragment
    cut-off"); this Br counts every mass below 0.1 D as passing, whatever its size there, so it
    depends only on what the run simulated.
    """
    dist = run_distributions(**sizes, d_min_m=RESOLVED_D_MIN_D * d_max_m, n_grid=n_grid, ultimate="hardin")
    return relative_breakage(dist.sizes_m, dist.F0, dist.Fc, dist.Fu)


def analyze_run(run_dir, options: AnalysisOptions = AnalysisOptions(), out_dir=None) -> tuple[dict, RunDistributions]:
    """Row of breakage.csv and the distributions (F0, Fc, Fu) of one run directory.

    F0 is the block (see the module docstring), or the IBSD when ``params.json`` lists
    ``initial_volumes_m3``. ``run_dir`` in the row is relative to ``out_dir`` when below it.
    """
    run_dir = Path(run_dir)
    params = read_params(run_dir)
    density = density_from_params(params)
    frag = read_fragments(run_dir)
    fines = read_fines(run_dir)
    if len(frag) == 0 and not float(fines["mass_kg"].sum()) > 0:
        raise ValueError(f"{run_dir}: fragments.csv has no rock body and fines.csv no fines")
    # a block ground entirely to fines (no body left) is a valid result: Fc is its fines alone
    mass = frag["mass_kg"].to_numpy(float)
    if np.any(~np.isfinite(mass)):
        if not density:
            raise ValueError(f"{run_dir}: fragment masses unknown and no density in params.json")
        mass = frag["volume_m3"].to_numpy(float) * density
    fines_mass = float(fines["mass_kg"].sum())
    ibsd = _lookup(params, "initial_volumes_m3")
    if ibsd is not None:  # several initial blocks (an IBSD): F0 is their distribution
        v_init = np.asarray(ibsd, dtype=float).ravel()
        if v_init.size == 0 or not (np.all(np.isfinite(v_init)) and np.all(v_init > 0)):
            raise ValueError(f"{run_dir}: params.json initial_volumes_m3 must be a non-empty list of volumes > 0")
        v0, v0_source = float(v_init.sum()), "params initial_volumes_m3 (IBSD)"
    else:
        v0, v0_source = _initial_volume(params, frag, fines_mass, density, run_dir)
        v_init = np.array([v0])
    d_init = d_eq_from_volume(v_init)
    d0 = float(d_init.max())
    m0 = v0 * density if density else float(mass.sum() + fines_mass)
    sizes = dict(fragment_sizes_m=frag["d_eq_m"].to_numpy(float), fragment_masses_kg=mass,
                 initial_sizes_m=d_init, initial_masses_kg=v_init / v0 * m0,
                 fines_sizes_m=fines["class_upper_m"].to_numpy(float), fines_masses_kg=fines["mass_kg"].to_numpy(float),
                 fines_lower_m=fines["class_lower_m"].to_numpy(float) if "class_lower_m" in fines else None)
    dist = run_distributions(**sizes, d_min_m=options.d_min_m, d_min_ratio=options.d_min_ratio,
                             fractal_dimension=options.fractal_dimension, n_grid=options.n_grid,
                             ultimate=options.ultimate,
                             material=_rock_material(params) if options.ultimate == "model" else None)
    br = relative_breakage(dist.sizes_m, dist.F0, dist.Fc, dist.Fu)
    bp = potential_breakage(dist.sizes_m, dist.F0, dist.Fu)
    br_resolved = resolved_breakage(sizes, dist.d_max_m, options.n_grid)
    D = _lookup(params, "rock_size_m", "block_size_m", "particle_size_m", "D_m")
    if D is None:  # no nominal size recorded: use the block's equivalent diameter
        D = d0
    D = float(D)
    h = _lookup(params, "height_m", "h_m", "drop_height_m")
    if h is None:
        v = _lookup(params, "velocity_m_per_s", "impact_velocity_m_per_s")
        if v is None:
            raise ValueError(f"{run_dir}: params.json has neither height_m nor velocity_m_per_s")
        h = float(v) ** 2 / (2.0 * G_M_PER_S2)
    h = float(h)
    total = float(mass.sum() + fines_mass)
    rel = (total - m0) / m0 if m0 > 0 else float("nan")
    if v0_source != "mass conservation (fragments + fines)" and not abs(rel) <= MASS_BALANCE_TOL:
        raise Inconsistent(f"{run_dir}: fragments.csv + fines.csv hold {total:.10g} kg, the run started with "
                           f"{m0:.10g} kg ({v0_source}): mass balance off by {rel:+.3g} (tolerance "
                           f"{MASS_BALANCE_TOL:g})")
    row = dict(lithology=_lithology(params), D_m=D, h_m=h, l=length_ratio(h, D), Br=br, Br_resolved=br_resolved, Bp=bp,
               eta=normalised_breakage_index(br, bp), n_fragments=int(len(frag)),
               largest_fragment_fraction=float(mass.max() / total) if mass.size else 0.0, fines_fraction=fines_mass / total,
               seed=_lookup(params, "seed"), run_dir=_display_path(run_dir, out_dir),
               scene=_lookup(params, "scene", "kind"),
               energy_j_per_kg=specific_impact_energy_j_per_kg(h), d0_m=d0, d0_source=v0_source,
               d_min_m=dist.d_min_m, fractal_dimension=dist.fractal_dimension,
               mass_balance_rel=rel,
               e_min_ref_j_per_kg=_e_min_ref(params), size_factor=_size_factor(params, D), ultimate=dist.ultimate)
    row.update(fate_row(run_dir, D, run_status(run_dir)))
    return row, dist


# --------------------------------------------------------------------------- fits
def compute_fits(breakage: pd.DataFrame, options: AnalysisOptions = AnalysisOptions()) -> dict:
    """Every fit of the analysis as a JSON-able dict (fits that cannot be made say why)."""
    nb, seed = options.n_boot, options.seed
    out = dict(settings=dict(ultimate=options.ultimate, fractal_dimension=options.fractal_dimension,
                             d_min_ratio=options.d_min_ratio,
                             d_min_m=options.d_min_m, n_grid=options.n_grid, n_boot=nb, seed=seed,
                             size_measure="equivalent-sphere diameter d_eq = (6V/pi)^(1/3)",
                             specific_energy=f"g h, g = {G_M_PER_S2:g} m/s2"),
               n_runs=int(len(breakage)), paper=F.PAPER,
               saturation={}, scaling_variable={}, weibull_linearised={}, weibull_mle={})
    liths = sorted(breakage["lithology"].unique()) if len(breakage) else []
    m_points = []
    for lith in liths:
        sub = breakage[breakage["lithology"] == lith]
        out["saturation"][lith] = F.try_fit(F.fit_saturation, sub["l"], sub["Br"], n_boot=nb, seed=seed)
        out["saturation"][lith]["paper"] = F.PAPER["saturation"]
        try:
            out["scaling_variable"][lith] = fit_scaling_exponent(sub["h_m"], sub["D_m"], sub["Br"], n_boot=nb, seed=seed)
        except ValueError as exc:
            out["scaling_variable"][lith] = {"ok": False, "reason": str(exc)}
        if "size_factor" in sub:
            out["scaling_variable"][lith]["kappa_size_law"] = size_law_kappa(sub["D_m"], sub["size_factor"])
        out["weibull_linearised"][lith] = F.try_fit(F.fit_weibull_linearised, sub["Br"], n_boot=nb, seed=seed)
        out["weibull_mle"][lith] = F.try_fit(F.fit_weibull_mle, sub["Br"], n_boot=nb, seed=seed)
        wl = out["weibull_linearised"][lith]
        if wl.get("ok"):
            m_points.append(dict(lithology=lith, energy_j_per_kg=float(sub["energy_j_per_kg"].mean()),
                                 e_min_ref_j_per_kg=float(sub["e_min_ref_j_per_kg"].iloc[0]),
                                 m=wl["params"]["m"]["value"], m_ci95=wl["params"]["m"]["ci95"]))
    pos = breakage[breakage["l"] > 0] if len(breakage) else breakage
    if len(breakage) and len(pos) < len(breakage):
        note = f"{len(breakage) - len(pos)} run(s) with l = 0 left out"
    else:
        note = None
    mc = F.try_fit(F.fit_power_law, pos["l"] if len(pos) else [], pos["eta"] if len(pos) else [],
                   n_boot=nb, seed=seed)
    if note:
        mc["note"] = note
    out["master_curve"] = mc
    out["weibull_m_vs_energy"] = dict(
        points=m_points, energy="mean specific impact energy g h of the lithology's runs (J/kg)",
        fit=F.try_fit(F.fit_linear, [p["energy_j_per_kg"] for p in m_points], [p["m"] for p in m_points],
                      "E", "m"),
        fit_against_e_min_ref=F.try_fit(F.fit_linear, [p["e_min_ref_j_per_kg"] for p in m_points],
                                        [p["m"] for p in m_points], "Emin_ref", "m"),
        note="On a grid shared by all lithologies (the paper's Table 4) the mean g h is the same for every "
             "lithology; m is then also given against the lithology's Emin,ref (Table 3), the paper's "
             "'higher specific impact energies ... mechanically stronger rocks' reading.")
    return out


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        v = o.item()
        return v if not (isinstance(v, float) and not math.isfinite(v)) else None
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def _clean(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


# --------------------------------------------------------------------------- all
def tabulate(paths, out_dir, options: AnalysisOptions | None = None, **kwargs) -> AnalysisResult:
    """Analyse run directories (or parents of them) into ``out_dir``: the tables.

    Writes ``breakage.csv`` (one row per completed run, columns :data:`BREAKAGE_COLUMNS`)
    and ``fits.json``; returns an :class:`AnalysisResult` without figures or report (the
    ``present`` layer adds them: ``present.analysis_outputs.analyze``). ``kwargs``
    override :class:`AnalysisOptions` fields.
    """
    if options is None:
        options = AnalysisOptions(**kwargs)
    elif kwargs:
        options = dataclasses.replace(options, **kwargs)
    out_dir = Path(out_dir)
    run_dirs = find_run_dirs(paths)
    rows, dists, skipped, refused, warnings = [], [], [], [], []
    for rd in run_dirs:
        verdict, why, got = _one_run(rd, options, out_dir)
        shown = _display_path(rd, out_dir)
        if verdict == "ok":
            rows.append(got[0])
            dists.append(got)
            continue
        warnings.append(f"refusing run: {why}" if verdict == "refused" else f"skipping run {rd}: {why}")
        skipped.append((shown, why.removeprefix(f"{rd}/") if verdict == "refused" else why))
        if verdict == "refused":
            refused.append((shown, why))
    if not rows:
        raise NothingAnalysed(run_dirs, warnings)
    for w in warnings:
        _warn(w)
    breakage = pd.DataFrame(rows, columns=BREAKAGE_COLUMNS)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "breakage.csv", breakage.to_csv(index=False))
    # a cut run (stopped by the time guard, not at rest) is tabulated but never fitted
    fits = compute_fits(breakage[breakage["status"] != "cut"], options)
    fits["n_cut"] = int((breakage["status"] == "cut").sum())
    fits["fate"] = fate_summary(breakage)
    fits["skipped"] = [dict(run_dir=r, reason=why) for r, why in skipped]
    text = json.dumps(_clean(fits), indent=2, default=_json_default) + "\n"
    fits = json.loads(text)  # plain Python types, exactly what fits.json holds (NaN -> None)
    write_text_atomic(out_dir / "fits.json", text)
    return AnalysisResult(out_dir, breakage, fits, None, [], skipped, refused, dists)


def _one_run(rd: Path, options: AnalysisOptions, out_dir):
    """("ok", "", (row, dist)), ("skipped", reason, None) for a run that is not completed or cannot be
    analysed, or ("refused", what is wrong, None) for a completed run whose outputs do not match
    their record or are not consistent (d_eq against volume, mass balance): never analysed."""
    try:
        status = run_status(rd)
    except ValueError as exc:
        return "skipped", str(exc), None
    if status not in KEPT_STATUSES:
        return "skipped", (f"status {status!r}" if status is not None else "no run.json"), None
    bad = check_outputs(rd)
    if bad:  # a completed run whose tables are not what the scene wrote: never analysed
        return "refused", f"{rd}/{bad}", None
    try:
        return "ok", "", analyze_run(rd, options, out_dir)
    except Inconsistent as exc:
        return "refused", str(exc), None
    except (ValueError, KeyError, TypeError, OSError) as exc:  # one bad run must not stop the analysis
        return "skipped", (str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"), None


class NothingAnalysed(ValueError):
    """No run directory among the paths could be analysed: one line with why (the first reasons)."""

    def __init__(self, run_dirs, reasons):
        shown = "; ".join(r.removeprefix("skipping run ").removeprefix("refusing run: ") for r in reasons[:3])
        more = f"; and {len(reasons) - 3} more" if len(reasons) > 3 else ""
        super().__init__(f"no run analysed ({len(run_dirs)} run director{'y' if len(run_dirs) == 1 else 'ies'} "
                         f"found): {shown}{more}")
