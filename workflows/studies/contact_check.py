"""The contact-law check: the closed form of a cube dropped flat on the anvil, the drops in
YADE (``yade_scripts/contact_analytic.py``, one process), and the time-step convergence.

Flat on the anvil, YADE's volumetric law F = k_v V with V = a^2 delta and the normal
dashpot make a linear spring-dashpot on the cube's mass (gravity neglected): duration
pi / omega_d, rebound ratio exp(-zeta pi / sqrt(1 - zeta^2)), peak forces and the critical
step in closed form. The derivation and the measured convergence are in docs/stability.md.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from breakage_plugin import load_material

from ..core.atomic_io import write_text_atomic
from ..core.paths import REPO_ROOT
from ..run.launcher import launch, yade_command, yade_env
from ..scene.scriptgen import functors
from ..scene.kinds.drop_weight import DropWeightSpec

SCRIPT = REPO_ROOT / "yade_scripts" / "contact_analytic.py"


def damping_ratio(restitution: float) -> float:
    """zeta of the linear spring-dashpot whose restitution is e."""
    le = math.log(restitution)
    return -le / math.sqrt(math.pi ** 2 + le ** 2)


def cube_on_anvil(lithology: str, d_eq_m: float, v0_m_per_s: float) -> dict:
    """Closed-form contact of a cube (equivalent diameter d_eq_m) dropped flat at v0 on the steel anvil."""
    rock, steel = load_material(lithology), load_material("steel")
    side = (math.pi / 6.0) ** (1.0 / 3.0) * d_eq_m
    m = rock.density_kg_per_m3 * side ** 3
    # anvil length = the particle size d (drop_weight.add_anvil), rock length = its d_eq
    k_v = 1.0 / (d_eq_m / rock.young_pa + d_eq_m / steel.young_pa)
    k = k_v * side ** 2
    zeta = damping_ratio(rock.restitution)
    wn = math.sqrt(k / m)
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    a = zeta * wn
    t_x = math.atan2(wd, a) / wd                       # delta' = 0
    x_max = v0_m_per_s / wd * math.exp(-a * t_x) * math.sin(wd * t_x)
    A, B = (1.0 - 2.0 * zeta ** 2) / math.sqrt(1.0 - zeta ** 2), 2.0 * zeta
    t_f = math.atan2(wd * A - a * B, a * A + wd * B) / wd
    if t_f < 0:
        t_f += math.pi / wd
    f_tot = m * v0_m_per_s * wn * max(B, math.exp(-a * t_f) * (A * math.sin(wd * t_f) + B * math.cos(wd * t_f)))
    return {"lithology": lithology, "d_eq_m": d_eq_m, "side_m": side, "mass_kg": m, "k_n_per_m": k,
            "zeta": zeta, "omega_n_rad_per_s": wn, "contact_duration_s": math.pi / wd,
            "rebound_ratio": math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta ** 2)),
            "peak_elastic_force_n": k * x_max, "peak_total_force_n": f_tot,
            "critical_dt_s": 2.0 / wn * (math.sqrt(1.0 + zeta ** 2) - zeta)}


def observed_order(dt_s, err) -> float:
    """Slope of log|err| against log dt (least squares): the observed convergence order."""
    dt, e = np.asarray(dt_s, float), np.abs(np.asarray(err, float))
    ok = (dt > 0) & (e > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(dt[ok]), np.log(e[ok]), 1)[0])


def run_drops(out_dir, lithology: str = "limestone", d_eq_m: float = 0.02, v0_m_per_s: float = 2.0,
              safeties=(0.4, 0.2, 0.1, 0.05), gap_fractions=(0.01, 0.0137, 0.0171), timeout_s: float = 600.0,
              yade_cmd: str = "yade") -> list[dict]:
    """Run the drops of ``yade_scripts/contact_analytic.py`` in one YADE process; return its records."""
    for s in safeties:
        if not (0 < s <= 1.0):
            raise ValueError(f"safeties must be in (0, 1], got {s!r}")
    spec = DropWeightSpec(lithology, d_eq_m, v0_m_per_s, 1, impactor="none", particle_shape="cube", vtk_frames=0)
    params = spec.to_params()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    case = {"params": params, "functors": functors(params), "safeties": list(safeties),
            "gap_fractions": list(gap_fractions)}
    write_text_atomic(out / "case.json", json.dumps(case, indent=1))
    res_file = out / "contact_analytic.json"
    if res_file.exists():
        res_file.unlink()
    run = launch(yade_command(SCRIPT, 1, yade_cmd), out, out / "log.txt", env=yade_env(1), timeout_s=timeout_s)
    rc = run.exit_code
    if run.timed_out:
        raise RuntimeError(f"contact_analytic.py timed out after {timeout_s} s (killed); see {out / 'log.txt'}")
    if not res_file.is_file():
        raise RuntimeError(f"contact_analytic.py wrote no result (exit {rc}); see {out / 'log.txt'}")
    res = json.loads(res_file.read_text())
    if res.get("status") != "completed" or rc != 0:
        raise RuntimeError(f"contact_analytic.py failed (exit {rc}): {res.get('error')}")
    return res["drops"]


def convergence_table(drops: list[dict], closed: dict) -> list[dict]:
    """Per safety factor: mean and max |relative error| over the phases, for each quantity."""
    rows = []
    by = {}
    for d in drops:
        by.setdefault(d["safety"], []).append(d)
    for s in sorted(by):
        ds = by[s]
        row = {"safety": s, "dt_s": float(np.mean([d["dt_s"] for d in ds])),
               "dt_over_critical": float(np.mean([d["dt_s"] for d in ds])) / closed["critical_dt_s"], "n": len(ds)}
        for q in ("rebound_ratio", "contact_duration_s", "peak_elastic_force_n", "peak_total_force_n"):
            err = [abs(d[q] / closed[q] - 1.0) for d in ds]
            row[f"{q}_err_mean"] = float(np.mean(err))
            row[f"{q}_err_max"] = float(np.max(err))
        rows.append(row)
    return rows
