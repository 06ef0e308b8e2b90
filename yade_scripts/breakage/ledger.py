"""ledger.csv, events.csv, fines.csv and breakage.json of a run (stdlib only, atomic writes).

* ``ledger.csv``: one row per breakage (columns :data:`LEDGER_COLUMNS`).
* ``events.csv``: one row per evaluated stressing event, broken or not
  (columns :data:`EVENT_COLUMNS`), for checking Pb against observed frequencies.
* ``fines.csv``: per breakage and fines size class: event, time_s, parent_id,
  class_upper_m, mass_kg (class j holds sizes in (upper[j+1], upper[j]]).
* ``breakage.json``: the mass balance of the run.

Every file is written to a temporary file and moved into place (os.replace),
so a reader never sees a half-written file and a killed run keeps the last flush.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os

LEDGER_COLUMNS = [
    "event", "batch_step", "step", "time_s", "parent_id", "generation", "parent_mass_kg", "parent_d_m",
    "specific_energy_j_per_kg", "e_damage_before_j_per_kg", "e_cum_j_per_kg", "e_min_j_per_kg",
    "e_excess_j_per_kg", "pb", "u", "t10",
    "n_fragments", "fragments_mass_kg", "fines_mass_kg", "fines_lump_mass_kg", "crushed_mass_kg",
    "sampled_fines_mass_kg", "n_clipped", "max_density_factor",
    "kinetic_before_j", "kinetic_after_j", "elastic_before_j", "elastic_after_j",
    "parent_kinetic_j", "fragments_kinetic_j", "parent_elastic_j",
    "max_fragment_speed_m_per_s", "parent_speed_m_per_s",
    "contact_x_m", "contact_y_m", "contact_z_m", "peak_force_n",
    "geometry_median_rel_error", "replace_wall_s", "representation", "fragment_ids",
]
EVENT_COLUMNS = [
    "step", "time_s", "body_id", "generation", "mass_kg", "d_m", "work_j", "specific_energy_j_per_kg",
    "e_damage_before_j_per_kg", "e_cum_j_per_kg", "e_min_j_per_kg", "pb", "u", "broke",
]
FINES_COLUMNS = ["event", "time_s", "parent_id", "class_upper_m", "mass_kg"]


def _fmt(x):
    if isinstance(x, float):
        return repr(x) if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))
    if isinstance(x, (list, tuple)):
        return " ".join(str(int(v)) for v in x)
    return str(x)


def write_csv_atomic(path: str, columns: list, rows: list) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_fmt(r.get(c, "")) for c in columns])
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(buf.getvalue())
    os.replace(tmp, path)


def write_json_atomic(path: str, obj) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=2, sort_keys=True, default=float)
    os.replace(tmp, path)


class BreakageLedger:
    """Accumulates rows in memory and writes the files under ``out_dir`` on :meth:`flush`."""

    def __init__(self, out_dir: str = "."):
        self.out_dir = out_dir
        self.ledger: list[dict] = []
        self.events: list[dict] = []
        self.fines: list[dict] = []
        os.makedirs(out_dir, exist_ok=True)

    def path(self, name: str) -> str:
        return os.path.join(self.out_dir, name)

    def flush(self, summary: dict | None = None) -> None:
        write_csv_atomic(self.path("ledger.csv"), LEDGER_COLUMNS, self.ledger)
        write_csv_atomic(self.path("events.csv"), EVENT_COLUMNS, self.events)
        write_csv_atomic(self.path("fines.csv"), FINES_COLUMNS, self.fines)
        if summary is not None:
            write_json_atomic(self.path("breakage.json"), summary)
