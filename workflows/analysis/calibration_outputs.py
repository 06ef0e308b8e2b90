"""The outputs of a laboratory calibration fit: the calibrated material and its TOML, fit.json.

A fitted lithology is written as a table in the schema of data/materials.toml (with the
fit's provenance) beside the results, never into data/; fit.json holds the estimates,
their intervals, the methods and the warnings (``calibration_fit.py`` fits them).
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

import breakage_plugin as bp
from breakage_plugin import Material, as_material

from ..core.atomic_io import write_text_atomic
from .calibration_fit import AFit, PbFit, _with_params

__all__ = ["calibrated_material", "material_toml", "write_material_toml", "write_fit_json"]


def calibrated_material(material, pb_fit: PbFit | None = None, a_fit: AFit | None = None,
                        name: str | None = None) -> Material:
    """The base material with the fitted S, Emin,ref and A put in (other fields unchanged)."""
    material = as_material(material)
    out = _with_params(
        material,
        s=pb_fit.s_kg_per_j if pb_fit else None,
        emin_ref=pb_fit.e_min_ref_j_per_kg if pb_fit else None,
        a=a_fit.t10_max if a_fit else None,
        name=name or f"{material.name}_calibrated",
    )
    return dataclasses.replace(out, label=f"{material.label}, calibrated by rockfrag calibrate")


def _fmt(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        return repr(float(x))
    return json.dumps(str(x))


def material_toml(mat: Material, pb_fit: PbFit | None = None, a_fit: AFit | None = None,
                  base_name: str | None = None) -> str:
    """A TOML table for ``mat`` in the schema of ``data/materials.toml`` (intervals as comments).

    The result loads with ``breakage_plugin.load_material(name, path=<file>)``.
    """
    lines = [
        f"# Calibrated by `rockfrag calibrate` from {base_name or mat.name}; NOT part of data/materials.toml.",
        "# To use it, copy this table into data/materials.toml (or load it with",
        "# breakage_plugin.load_material(name, path=this_file)).",
    ]
    if pb_fit:
        lines.append(f"# S, Emin,ref: {pb_fit.method}; Emin scaling {pb_fit.emin_scaling!r};"
                     f" {pb_fit.n_levels} levels, {pb_fit.n_trials} trials.")
    if a_fit:
        lines.append(f"# A: {a_fit.method}; at {a_fit.specific_energy_j_per_kg:g} J/kg, d = {a_fit.particle_size_m:g} m.")
    lines.append(f"[{mat.name}]")
    comments = {}
    if pb_fit:
        comments["selection_s_kg_per_j"] = "fitted; 95%% interval [%.4g, %.4g]" % pb_fit.s_interval
        comments["e_min_ref_j_per_kg"] = "fitted; 95%% interval [%.4g, %.4g]" % pb_fit.e_min_ref_interval
    if a_fit:
        comments["t10_max"] = "fitted; 95%% interval [%.4g, %.4g]" % a_fit.t10_max_interval
    for key in ("kind", "label", "young_pa", "poisson", "density_kg_per_m3", "friction_static",
                "restitution", "d_ref_m", "e_min_ref_j_per_kg", "selection_s_kg_per_j", "t10_max"):
        v = getattr(mat, key)
        if v is None:
            continue
        c = comments.get(key, f"from {base_name or mat.name}")
        lines.append(f"{key} = {_fmt(v)}  # {c}")
    lines.append(f"[{mat.name}.tn_alpha_beta]  # from {base_name or mat.name} (not fitted)")
    for n in sorted(mat.tn_alpha_beta):
        a, b = mat.tn_alpha_beta[n]
        lines.append(f"\"{n:g}\" = [{float(a)!r}, {float(b)!r}]")
    return "\n".join(lines) + "\n"


def write_material_toml(path, mat: Material, pb_fit=None, a_fit=None, base_name=None) -> Path:
    """Write :func:`material_toml` atomically to ``path`` (refuses data/materials.toml itself)."""
    path = Path(path)
    if path.resolve() == (bp.data_dir() / "materials.toml").resolve():
        raise ValueError(f"refusing to overwrite the project's material table {str(path)!r}; "
                         "write beside the results and copy the table by hand")
    write_text_atomic(path, material_toml(mat, pb_fit, a_fit, base_name))
    return path


def _json_safe(x):
    """Strict JSON: non-finite floats become the strings "inf", "-inf", "nan"; numpy scalars become Python."""
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else str(x)
    return x


def write_fit_json(path, pb_fit: PbFit | None, a_fit: AFit | None, extra: dict | None = None) -> Path:
    """Write the fit results (estimates, intervals, methods, warnings) as JSON, atomically."""
    out = dict(extra or {})
    out["pb_fit"] = pb_fit.to_dict() if pb_fit else None
    out["a_fit"] = a_fit.to_dict() if a_fit else None
    write_text_atomic(Path(path), json.dumps(_json_safe(out), indent=2) + "\n")
    return Path(path)
