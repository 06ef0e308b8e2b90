"""A rockfall run's energy budget at every record of energy.csv, not only at its end: where the energy
is as the run goes, and when a residual arose (docs/scenes.md, "Energy budget").

The parts are those of the end-of-run budget (yade_scripts/outputs.energy_budget), each summed up
to the record's step: the rock's kinetic, potential and elastic energy (energy.csv), the contact
losses (dashpots, friction, rolling resistance) and the work on the ground (energy.csv, cumulative),
the fracture work and what the fines took away, kinetic and potential, at the replacements made so
far (ledger.csv ``step``), and what the pieces that left the bed took with them at their exit
(fragments.csv ``exit_time_s``: translational kinetic energy and m g z there; their spin is left
out, so the last record's residual can differ from the end-of-run one by the spin of the pieces
that left). The residual is the energy in (the block's kinetic and potential energy at the first
record) less all of that: zero at the start, and it moves only by integration error or by energy
the model made or lost unmeasured.

>>> e = pd.DataFrame({"step": [0, 10, 20], "time_s": [0.0, 0.1, 0.2], "ke_rock_j": [10.0, 4.0, 0.0],
...                   "pe_rock_j": [5.0, 5.0, 5.0], "elastic_rock_contacts_j": [0.0, 1.0, 0.0],
...                   "dashpot_dissipated_j": [0.0, 2.0, 3.0], "work_on_ground_j": [0.0, 3.0, 6.0]})
>>> led = pd.DataFrame({"step": [15], "fracture_work_j": [0.5], "fines_kinetic_j": [0.5], "fines_potential_j": [0.0]})
>>> s = budget_series(e, led, None)
>>> [round(x, 9) for x in s["residual_j"]], list(s["fracture_work_j"])
([0.0, 0.0, 0.0], [0.0, 0.0, 0.5])
"""
from __future__ import annotations

import numpy as np
import pandas as pd

#: energy.csv columns summed into the contact losses (those absent are 0), as the end-of-run budget does
LOSS_COLUMNS = ("dashpot_dissipated_j", "yade_plastDissip", "poly_friction_dissipated_j", "rolling_dissipated_j")
#: the parts of :func:`budget_series`, sinks first (what a figure stacks), then the residual
SERIES_PARTS = ("kinetic_j", "elastic_j", "work_on_ground_j", "contact_losses_j", "left_bed_j", "fracture_work_j",
                "fines_j", "potential_change_j", "residual_j")


def _col(df: pd.DataFrame, name: str) -> np.ndarray:
    return df[name].to_numpy(dtype=float) if name in df else np.zeros(len(df))


def _cumulative_at(steps: np.ndarray, event_steps: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Sum of ``values`` of the events at or before each of ``steps``."""
    if not len(event_steps):
        return np.zeros(len(steps))
    order = np.argsort(event_steps, kind="stable")
    cum = np.concatenate([[0.0], np.cumsum(values[order])])
    return cum[np.searchsorted(event_steps[order], steps, side="right")]


def budget_series(energy: pd.DataFrame, ledger: pd.DataFrame | None, fragments: pd.DataFrame | None,
                  g_m_per_s2: float = 9.81) -> pd.DataFrame:
    """One row per record of ``energy`` (energy.csv): ``step``, ``time_s`` and :data:`SERIES_PARTS`
    in J (module doc). ``ledger`` (ledger.csv) and ``fragments`` (fragments.csv) may be None or empty."""
    steps = energy["step"].to_numpy(dtype=float)
    times = energy["time_s"].to_numpy(dtype=float)
    out = pd.DataFrame({"step": energy["step"].to_numpy(), "time_s": times})
    ke, pe = _col(energy, "ke_rock_j"), _col(energy, "pe_rock_j")
    out["kinetic_j"] = ke
    out["elastic_j"] = _col(energy, "elastic_rock_contacts_j")
    out["work_on_ground_j"] = _col(energy, "work_on_ground_j")
    out["contact_losses_j"] = sum(_col(energy, c) for c in LOSS_COLUMNS)
    led = ledger if ledger is not None and len(ledger) else pd.DataFrame({"step": []})
    at = led["step"].to_numpy(dtype=float)
    out["fracture_work_j"] = _cumulative_at(steps, at, _col(led, "fracture_work_j"))
    out["fines_j"] = _cumulative_at(steps, at, _col(led, "fines_kinetic_j") + _col(led, "fines_potential_j"))
    left = np.zeros(len(out))
    if fragments is not None and len(fragments) and "exit_time_s" in fragments:
        gone = fragments[fragments["exit_time_s"].notna()]
        m = gone["mass_kg"].to_numpy(dtype=float)
        carried = 0.5 * m * gone["exit_speed_m_per_s"].to_numpy(dtype=float) ** 2 \
            + m * g_m_per_s2 * gone["exit_z_m"].to_numpy(dtype=float)
        left = _cumulative_at(times, gone["exit_time_s"].to_numpy(dtype=float), carried)
    out["left_bed_j"] = left
    out["potential_change_j"] = pe - pe[0]
    e_in = ke[0]
    out["residual_j"] = e_in - sum(out[k].to_numpy() for k in SERIES_PARTS if k != "residual_j")
    return out
