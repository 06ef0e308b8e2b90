"""``rockfrag calibrate-field``: record the blocks' impacts, fit the size law's field parameter, write the results.

The statistics are in ``analysis/field_fit.py`` (what is fitted, the likelihood, the
intervals), the record runs in ``field_records.py``, the figure in
``present/field_calibration_figure.py``. Outputs (never data/): ``field_fit.json``
(estimates, intervals, settings, provenance: command, commit, date), ``profile.csv``,
``held_out.csv``, ``histories.csv``, ``material_<lithology>_field.toml`` and
``field_calibration.png/.svg``.
"""
from __future__ import annotations

import datetime
import json
import subprocess
import sys
from pathlib import Path

from breakage_plugin import data_dir, load_material
from breakage_plugin.size_law import MATERIAL_FIELDS

from ..analysis import field_validation as fv
from ..analysis.field_fit import FAMILIES, FieldFit
from ..core.atomic_io import write_text_atomic
from ..present.field_calibration_figure import plot_field_fit
from .field_records import histories_table
from .job_fidelity import fidelity_of_runs

__all__ = ["provenance", "material_toml", "write_outputs", "main_progress"]


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parents[1],
                              capture_output=True, text=True, timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance(command: str) -> dict:
    return {"command": command, "commit": _git_commit(),
            "date": datetime.date.today().isoformat()}


def material_toml(lithology: str, fam: str, value: float, fit: dict, prov: dict) -> str:
    """A lithology table in the schema of data/materials.toml with the field-fitted size-law parameter."""
    mat = load_material(lithology)
    f = FAMILIES[fam]
    lo, hi = fit["shared"]["ci95"]
    per = fit["per_event"]
    own = next((v for v in per.values() if v["lithology"] == lithology), None)
    lines = [f"# Field-calibrated by `rockfrag calibrate-field` (size law {fam!r}); NOT part of data/materials.toml.",
             "# Load with breakage_plugin.load_material(name, path=this_file), or copy the table by hand.",
             f"# Shared fit (all events): {f.parameter} = {value:.6g}, 95% interval [{lo}, {hi}].",
             f"# This lithology's own event alone: {f.parameter} = {own['value'] if own else None}, "
             f"95% interval {own['ci95'] if own else None}.",
             f"[{lithology}]"]
    for key in ("kind", "label", "young_pa", "poisson", "density_kg_per_m3", "friction_static", "restitution",
                "d_ref_m", "e_min_ref_j_per_kg", "selection_s_kg_per_j", "t10_max"):
        v = getattr(mat, key)
        lines.append(f"{key} = {json.dumps(v) if isinstance(v, str) else repr(float(v))}")
    params = {**{f.parameter: value}, **f.fixed}
    for p, v in params.items():
        lines.append(f"{MATERIAL_FIELDS[p]} = {float(v)!r}")
    lines.append(f"[{lithology}.tn_alpha_beta]")
    for n in sorted(mat.tn_alpha_beta):
        a, b = mat.tn_alpha_beta[n]
        lines.append(f"\"{n:g}\" = [{float(a)!r}, {float(b)!r}]")
    lines.append(f"[{lithology}.provenance.{MATERIAL_FIELDS[f.parameter]}]")
    lines.append(f"command = {json.dumps(prov['command'])}")
    lines.append(f"commit = {json.dumps(prov['commit'])}")
    lines.append(f"date = {json.dumps(prov['date'])}")
    if "t10_rule" in prov:
        lines.append(f"t10_rule = {json.dumps(prov['t10_rule'])}")
    lines.append(f"ci95 = [{lo if lo is not None else 'nan'}, {hi if hi is not None else 'inf'}]")
    if prov.get("fidelity"):   # what the record runs were made at: the value is to be used only there
        lines.append("fidelity = { " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in prov["fidelity"].items()) + " }")
    return "\n".join(lines) + "\n"


def record_fidelity(records: dict) -> dict:
    """The fidelity of the record runs a field parameter is fitted on, read from their run.json specs
    (the keys of workflows/scene/fidelity.py, each bed relative to its IBSD's largest block, which the
    shared bed is made for) and the ground beside it (``bed_grain``: "D_max/R"); {} when the records have no
    run directories (the fidelity then counts as not recorded)."""
    beds = [(max(b.d_m for b in blocks), [b.run_dir for b in blocks if b.status == "completed"])
            for per in records.values() for _, blocks in per if blocks]
    f = fidelity_of_runs(beds)
    if not f:
        return {}
    grain = f.pop("bed_grain_over_D")
    return {**f, "bed_grain": f"D_max/{1.0 / grain:g}" if isinstance(grain, float) else f"D_max x {grain}"}


def write_outputs(fit: FieldFit, records: dict, out_dir, command: str) -> list:
    """field_fit.json, profile.csv, held_out.csv, histories.csv, a material TOML per lithology, the figure."""
    out_dir = Path(out_dir)
    prov = {**provenance(command), "t10_rule": fit.settings["t10_rule"], "fidelity": record_fidelity(records)}
    files = []
    doc = {"provenance": prov, "adopted_family": fit.adopted, "fits": fit.fits, "settings": fit.settings,
           "observations": {n: {"blocks": int(fv.load_events()[n].rbsd_measured_blocks),
                                "largest_m3": float(fv.load_events()[n].max_measured_volume_m3)}
                            for n in records},
           "model": "offline evaluation of the criterion on recorded intact-block events, first breakage "
                    "only (workflows/field_surrogate.py); confirm with rockfrag validate"}
    p = out_dir / "field_fit.json"
    write_text_atomic(p, json.dumps(doc, indent=2, default=float) + "\n")
    files.append(p)
    for name, df in (("profile.csv", fit.profile), ("held_out.csv", fit.held_out),
                     ("histories.csv", histories_table(records))):
        p = out_dir / name
        write_text_atomic(p, df.to_csv(index=False))
        files.append(p)
    fam = fit.adopted
    value = fit.fits[fam]["shared"]["value"]
    for lith in sorted({fv.load_events()[n].lithology for n in records}):
        p = out_dir / f"material_{lith}_field.toml"
        if p.resolve() == (data_dir() / "materials.toml").resolve():
            raise ValueError(f"refusing to write over {p}")
        write_text_atomic(p, material_toml(lith, fam, value, fit.fits[fam], prov))
        files.append(p)
    files += plot_field_fit(fit, out_dir / "field_calibration")
    return files


def main_progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
