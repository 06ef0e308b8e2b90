"""Fit the breakage model to a user's laboratory drop-weight data (``rockfrag calibrate --reference``).

S and Emin,ref of paper Eqs. 6-8 by binomial likelihood to the user's breakage counts and,
with a size-distribution file, A of Eq. 9 by least squares (``analysis/calibration_fit.py``);
the results go beside the campaign's (fit.json, material_<name>.toml, reference_pb.csv),
never into data/materials.toml.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

import breakage_plugin as bp

from ..analysis import calibration_fit as cf
from ..analysis import calibration_outputs as co
from ..analysis.calibration_fit import wilson_interval
from ..core.atomic_io import write_csv_atomic


def fit_reference(lithology: str, out_dir, reference_csv, psd_csv=None, particle_size_m: float | None = None,
                  psd_energy_j_per_kg: float | None = None, emin_scaling: str = "vogel_peukert",
                  name: str | None = None) -> dict:
    """Fit S, Emin,ref (and A with ``psd_csv``) to the user's laboratory data; write the results.

    Writes ``fit.json`` (estimates, 95% intervals, methods, warnings) and
    ``material_<name>.toml`` (a table in the schema of data/materials.toml,
    NOT merged into it) into ``out_dir``. Returns a summary dict.
    """
    base = bp.load_material(lithology)
    out_dir = Path(out_dir)
    data = cf.read_reference_pb(reference_csv, particle_size_m=particle_size_m)
    pb_fit = cf.fit_pb(data, base, emin_scaling=emin_scaling)
    a_fit = None
    if psd_csv is not None:
        d_default = particle_size_m
        if d_default is None and np.allclose(data.particle_size_m, data.particle_size_m[0]):
            d_default = float(data.particle_size_m[0])
        psd = cf.read_reference_psd(psd_csv, specific_energy_j_per_kg=psd_energy_j_per_kg, particle_size_m=d_default)
        a_fit = cf.fit_t10_max(psd, base, pb_fit.s_kg_per_j, pb_fit.e_min_ref_j_per_kg, emin_scaling=emin_scaling)
    name = name or f"{lithology}_calibrated"
    mat = co.calibrated_material(base, pb_fit, a_fit, name=name)
    toml_path = co.write_material_toml(out_dir / f"material_{name}.toml", mat, pb_fit, a_fit, base_name=lithology)
    fit_path = co.write_fit_json(out_dir / "fit.json", pb_fit, a_fit, extra={
        "lithology": lithology, "reference_csv": str(reference_csv),
        "reference_psd_csv": str(psd_csv) if psd_csv else None, "material_name": name,
        "material_toml": str(toml_path),
        "table3": {"selection_s_kg_per_j": base.selection_s_kg_per_j, "e_min_ref_j_per_kg": base.e_min_ref_j_per_kg,
                   "t10_max": base.t10_max, "d_ref_m": base.d_ref_m},
    })
    ref_df = pd.DataFrame({"specific_energy_j_per_kg": data.specific_energy_j_per_kg, "trials": data.trials,
                           "breaks": data.breaks, "particle_size_m": data.particle_size_m})
    lo, hi = wilson_interval(data.breaks, data.trials)
    ref_df["pb"] = data.breaks / data.trials
    ref_df["pb_lo95"], ref_df["pb_hi95"] = lo, hi
    ref_df["pb_fitted_model"] = cf.model_pb(data, base, pb_fit.s_kg_per_j, pb_fit.e_min_ref_j_per_kg, emin_scaling)
    write_csv_atomic(ref_df, out_dir / "reference_pb.csv",
                     f"reference data {reference_csv} with Wilson 95% intervals and the fitted model (Eqs. 6-8)")
    return {"pb_fit": pb_fit, "a_fit": a_fit, "material": mat, "material_toml": toml_path, "fit_json": fit_path,
            "reference": ref_df}


def fit_summary_lines(res: dict) -> list:
    """Human-readable lines for the fit results of :func:`fit_reference`."""
    f = res["pb_fit"]
    lines = [
        f"S        = {f.s_kg_per_j:.4g} kg/J   (95% profile interval {f.s_interval[0]:.4g} .. {f.s_interval[1]:.4g})",
        f"Emin,ref = {f.e_min_ref_j_per_kg:.4g} J/kg  (95% profile interval {f.e_min_ref_interval[0]:.4g} .. "
        f"{f.e_min_ref_interval[1]:.4g}; d_ref = {f.d_ref_m:g} m, scaling {f.emin_scaling})",
    ]
    a = res["a_fit"]
    if a is not None:
        lines.append(f"A        = {a.t10_max:.4g}        (95% interval {a.t10_max_interval[0]:.4g} .. "
                     f"{a.t10_max_interval[1]:.4g}, conditional on S and Emin,ref)")
    for w in f.warnings + (a.warnings if a is not None else []):
        lines.append(f"warning: {w}")
    lines.append(f"material entry (not merged into data/materials.toml): {res['material_toml']}")
    return lines
