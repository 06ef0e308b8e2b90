"""The engines' physics check: a sphere dropped on a sphere bed, no breakage, in YADE and in LIGGGHTS.

The same case in both engines (yade_scripts/elastic_drop.py, liggghts_scripts/elastic_drop.py):
the quick grid's settled bed of the lithology (spheres of 0.1 m, 376 of them: the shipped
reference bed of bed_size_ratio 4, 4 D square, 0.5 D deep), a sphere of twice the bed's
diameter and the lithology's material falling at ``speed`` onto the top of the highest bed
sphere within its radius of the axis, the same time step (a quarter of the smallest sphere's
P-wave step). Cases: ``fixed`` (the bed does not move: the contact law alone) and
``rough_floor`` (the bed moves on its own bottom layer, held fixed: the walls are left out
because the engines' flat walls differ, YADE's wall-sphere contact taking R* = r / 2 and
LIGGGHTS' R* = r); ``column_free`` and ``column_frozen`` (no gravity, no friction: the sphere
falls on a bed sphere resting on another, free or held fixed), which locate the difference the
rough floor shows (docs/engines.md). Laws: ``hertz`` in both (Hertz-Mindlin with the lithology's restitution, the
LIGGGHTS scenes' law) and, in YADE alone, ``scene`` (the YADE rockfall bed's linear ViscElMat
law): what the scenes' own laws do to the same drop.

Each run's ``drop.csv`` (per step: z, vz, |contact force|) is reduced the same way
(:func:`reduce_drop`): first contact (force above 1e-6 of its peak), end of the first contact
(force back below that, moving up), peak force over it, rebound height = highest centroid after
it minus the centroid at first contact, exit speed. Writes ``drop_check.csv`` (one row per run),
``drop_check_pairs.csv`` (YADE against LIGGGHTS, Hertz in both, relative differences) and
``drop_check.json``.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from breakage_plugin import load_material

from ..core.atomic_io import write_json_atomic, write_text_atomic
from ..core.paths import REPO_ROOT
from ..run import liggghts_engine
from ..run.bedcache import install_bed
from ..run.launcher import launch, log_tail, yade_command, yade_env
from ..scene.specs import RockfallSpec

CASES = ("fixed", "rough_floor", "column_free", "column_frozen")
#: the runs of one check: (case, engine, law); the columns explain the rough floor's difference (module doc)
RUNS = tuple((c, e, law) for c in CASES for e, law in (("yade", "hertz"), ("liggghts", "hertz"))
             + ((("yade", "scene"),) if not c.startswith("column") else ()))
TOLERANCE = 0.05


def case_spec(lithology: str, case: str, speed_m_per_s: float = 1.0, repo_root=None) -> dict:
    """The case.json of one drop (module doc); the bed file is written next to it by :func:`run_check`."""
    mat = load_material(lithology).to_dict()
    d_bed = 0.1
    c = math.sqrt(mat["young_pa"] / mat["density_kg_per_m3"])
    if case.startswith("column"):   # three spheres on the z axis, no gravity, no friction
        mat["friction_static"] = 0.0
        return {"repo": str(repo_root or REPO_ROOT), "material": mat, "law": "hertz", "bed_file": "../column.npz",
                "bed_fixed": False, "walls": False, "extent_m": 1.6,
                "frozen_below_m": 0.6 * d_bed if case == "column_frozen" else 0.0,
                "sphere_diameter_m": 2.0 * d_bed, "speed_m_per_s": float(speed_m_per_s), "gap_m": 0.01 * d_bed,
                "dt_s": 0.25 * 0.45 * d_bed / c, "max_time_s": 0.01, "gravity_m_per_s2": 0.0}
    return {"repo": str(repo_root or REPO_ROOT), "material": mat, "law": "hertz", "bed_file": "../bed.npz",
            "bed_fixed": case == "fixed", "walls": case == "fixed", "extent_m": 1.6,
            "frozen_below_m": 0.6 * d_bed if case == "rough_floor" else 0.0,
            "sphere_diameter_m": 2.0 * d_bed, "speed_m_per_s": float(speed_m_per_s), "gap_m": 0.01 * d_bed,
            "dt_s": 0.25 * 0.45 * d_bed / c, "max_time_s": 0.3, "gravity_m_per_s2": 9.81}


def reduce_drop(path) -> dict:
    """Rebound height, peak force, contact duration and exit speed of one drop (module doc)."""
    r = np.genfromtxt(path, delimiter=",", names=True)
    f, z, vz, t = r["contact_force_n"], r["z_m"], r["vz_m_per_s"], r["time_s"]
    eps = 1e-6 * float(f.max())
    touching = np.nonzero(f > eps)[0]
    if not len(touching):
        raise ValueError(f"{path}: the sphere never touched the bed")
    i0 = int(touching[0])
    out = np.nonzero((np.arange(len(f)) > i0) & (f <= eps) & (vz > 0))[0]
    i1 = int(out[0]) if len(out) else len(f) - 1
    return {"contact_time_s": float(t[i0]), "contact_duration_s": float(t[i1] - t[i0]),
            "peak_force_n": float(f[i0:i1 + 1].max()), "rebound_height_m": float(z[i1:].max() - z[i0]),
            "exit_speed_m_per_s": float(vz[i1]), "steps": int(len(f))}


def _run_one(run_dir: Path, engine: str, progress=None) -> None:
    script = REPO_ROOT / ("yade_scripts" if engine == "yade" else "liggghts_scripts") / "elastic_drop.py"
    if engine == "yade":
        cmd, env = yade_command(str(script), 1), yade_env(1)
    else:
        cmd, env = liggghts_engine.command(str(script), 1), liggghts_engine.env(1)
    res = launch(cmd, run_dir, run_dir / "log.txt", env=env, timeout_s=1800, progress=progress)
    if res.exit_code != 0 or not (run_dir / "drop.csv").is_file():
        raise RuntimeError(f"{engine} drop in {run_dir} failed (exit code {res.exit_code}):\n"
                           f"{log_tail(run_dir / 'log.txt')}")


def run_check(out_dir, lithology: str = "limestone", cases=CASES, speed_m_per_s: float = 1.0, progress=None) -> dict:
    """Run the drops of ``cases`` in both engines into ``out_dir``; write and return the tables."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    spec = RockfallSpec(lithology, 0.4, 1.0, bed_size_ratio=4.0, bed_extent_factor=4.0, bed_depth_factor=0.5,
                        bed_base_grain_factor=2.0)   # its shipped bed (data/beds): the small bed on a base of D/2 grains
    params = spec.to_params()
    install_bed(params["bed"], params["material"], out)
    np.savez(out / "column.npz", xyzr=np.array([[0.0, 0.0, 0.05, 0.05], [0.0, 0.0, 0.15, 0.05]]))
    rows = []
    for case, engine, law in RUNS:
        if case not in cases:
            continue
        d = out / f"{case}_{engine}_{law}"
        d.mkdir(exist_ok=True)
        c = case_spec(lithology, case, speed_m_per_s)
        c["law"] = law
        write_json_atomic(d / "case.json", c)
        if progress:
            progress(f"drop {case} in {engine} ({law})")
        _run_one(d, engine, progress)
        rows.append({"case": case, "engine": engine, "law": law, "dt_s": c["dt_s"], **reduce_drop(d / "drop.csv")})
    pairs = []
    for case in cases:
        y = next(r for r in rows if r["case"] == case and r["engine"] == "yade" and r["law"] == "hertz")
        g = next(r for r in rows if r["case"] == case and r["engine"] == "liggghts")
        pairs.append({"case": case, **{f"{k}_rel_diff": (g[k] - y[k]) / abs(y[k])
                                       for k in ("rebound_height_m", "peak_force_n", "exit_speed_m_per_s",
                                                 "contact_duration_s")}})
    _write_csv(out / "drop_check.csv", rows)
    _write_csv(out / "drop_check_pairs.csv", pairs)
    summary = {"lithology": lithology, "speed_m_per_s": speed_m_per_s, "tolerance": TOLERANCE, "runs": rows,
               "pairs": pairs, "within_tolerance": {p["case"]: bool(abs(p["rebound_height_m_rel_diff"]) <= TOLERANCE
                                                              and abs(p["peak_force_n_rel_diff"]) <= TOLERANCE)
                                                    for p in pairs}}
    write_json_atomic(out / "drop_check.json", summary)
    return summary


def _write_csv(path: Path, rows: list) -> None:
    import io
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    write_text_atomic(path, buf.getvalue())


def summary_lines(summary: dict) -> list[str]:
    """One line per case: LIGGGHTS against YADE."""
    lines = [f"drop check ({summary['lithology']}, {summary['speed_m_per_s']} m/s): YADE against LIGGGHTS, Hertz-Mindlin in both"]
    for p in summary["pairs"]:
        ok = "within" if summary["within_tolerance"][p["case"]] else "NOT within"
        lines.append(f"  {p['case']}: rebound {p['rebound_height_m_rel_diff']:+.2%}, peak force "
                     f"{p['peak_force_n_rel_diff']:+.2%}, exit speed {p['exit_speed_m_per_s_rel_diff']:+.2%} "
                     f"({ok} {summary['tolerance']:.0%})")
    return lines


def load_summary(out_dir) -> dict:
    return json.loads((Path(out_dir) / "drop_check.json").read_text())
