"""ledger.csv, events.csv, fines.csv and breakage.json of a run (stdlib only, atomic writes).

* ``ledger.csv``: one row per breakage (columns :data:`LEDGER_COLUMNS`).
* ``events.csv``: one row per evaluated stressing event, broken or not
  (columns :data:`EVENT_COLUMNS`), with the body's strength, for checking Pb against
  observed frequencies.
* ``event_rules.csv``: the events of the original (generation-0) bodies under both event
  rules (columns :data:`RULE_COLUMNS`; ``primary`` = the rule breakage used).
* ``families.csv``: one row per family of fragments whose stressing is over (columns
  :data:`FAMILY_COLUMNS`): the parent's whole stressing energy, the t10 it asks for, the
  refinement's t10 (yade_scripts/breakage/refining.py);
* ``fines.csv``: per breakage and fines size class: event, time_s, parent_id,
  class_upper_m, mass_kg (class j holds sizes in (upper[j+1], upper[j]]).
* ``breakage.json``: the mass balance of the run.

Every file is written to a temporary file and moved into place (os.replace),
so a reader never sees a half-written file and a killed run keeps the last flush. A flush
during the run may reuse the text of rows it formatted before (``reuse``; all but the last
:data:`REFORMAT_TAIL`, which a completing replacement may still change); the run's last flush
formats every row afresh, so its files do not depend on when the flushes before it were.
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
    "e_excess_j_per_kg", "pb", "strength", "t10",
    "n_fragments", "fragments_mass_kg", "fines_mass_kg", "fines_lump_mass_kg", "crushed_mass_kg",
    "sampled_fines_mass_kg", "n_clipped", "max_density_factor",
    "parent_kinetic_j", "parent_potential_j", "parent_elastic_j", "fragments_kinetic_j", "fragments_potential_j",
    "fines_kinetic_j", "fines_potential_j", "energy_fix_j", "velocity_scale", "fragments_mechanical_after_j",
    "fragments_elastic_after_j", "energy_before_j", "energy_after_j", "energy_change_j", "energy_change_rel",
    "energy_ok", "checked_after_step", "fracture_work_j",
    "max_fragment_speed_m_per_s", "parent_speed_m_per_s",
    "contact_x_m", "contact_y_m", "contact_z_m", "peak_force_n",
    "geometry_median_rel_error", "representation", "fragment_ids",
    "cause", "family_root", "family_e_cum_j_per_kg", "family_target_t10", "family_external_work_j",
]
#: one row per family of fragments whose stressing is over (yade_scripts/breakage/refining.py)
FAMILY_COLUMNS = [
    "family_root", "time_s", "parent_mass_kg", "parent_d_m", "t10_first", "family_external_work_j",
    "family_e_cum_j_per_kg", "family_target_t10", "members", "refinement_t10",
]
EVENT_COLUMNS = [
    "step", "time_s", "t_start_s", "body_id", "generation", "mass_kg", "d_m", "rule", "work_j", "peak_work_j",
    "loading_work_j", "n_contacts_max", "specific_energy_j_per_kg", "e_damage_before_j_per_kg", "e_cum_j_per_kg",
    "e_min_j_per_kg", "e_excess_j_per_kg", "counts", "pb", "strength", "broke",
]
RULE_COLUMNS = [
    "rule", "primary", "truncated", "body_id", "t_start_s", "t_end_s", "mass_kg", "d_m", "work_j",
    "specific_energy_j_per_kg", "peak_work_j", "loading_work_j", "n_contacts_max",
]
FINES_COLUMNS = ["event", "time_s", "parent_id", "class_upper_m", "mass_kg"]


def _fmt(x):
    if isinstance(x, float):
        return repr(x) if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))
    if isinstance(x, (list, tuple)):
        return " ".join(str(int(v)) for v in x)
    return str(x)


#: rows at the end of a table formatted again at every flush that reuses text (module doc)
REFORMAT_TAIL = 16


def _csv_lines(columns: list, rows) -> list:
    """The CSV text of each row (csv's quoting, "\\n" line ends)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    ends = []
    for r in rows:
        w.writerow([_fmt(r.get(c, "")) for c in columns])
        ends.append(buf.tell())
    text = buf.getvalue()
    return [text[a:b] for a, b in zip([0] + ends[:-1], ends)]


def write_csv_atomic(path: str, columns: list, rows: list, cache: list | None = None) -> None:
    """Write ``rows`` under ``columns`` to ``path`` atomically. ``cache`` (a list kept by the caller):
    the formatted lines of an earlier call, reused for all rows but the last :data:`REFORMAT_TAIL`
    and extended with the rest (each row is one line: the values hold no newline)."""
    if cache is None:
        lines = _csv_lines(columns, rows)
    else:
        keep = max(0, min(len(cache), len(rows)) - REFORMAT_TAIL)
        del cache[keep:]
        cache.extend(_csv_lines(columns, rows[keep:]))
        lines = cache
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerow(columns)
        fh.write("".join(lines))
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
        self.rules: list[dict] = []
        self.families: list[dict] = []
        self._line_cache: dict[str, list] = {}     # file name -> formatted rows of the reusing flushes
        os.makedirs(out_dir, exist_ok=True)

    def path(self, name: str) -> str:
        return os.path.join(self.out_dir, name)

    def flush(self, summary: dict | None = None, reuse: bool = False) -> None:
        """Write every file; ``reuse``: the text of rows formatted by an earlier reusing flush is kept
        (module doc), for the flushes during a run."""
        for name, columns, rows in (("ledger.csv", LEDGER_COLUMNS, self.ledger), ("events.csv", EVENT_COLUMNS, self.events),
                                    ("fines.csv", FINES_COLUMNS, self.fines), ("event_rules.csv", RULE_COLUMNS, self.rules),
                                    ("families.csv", FAMILY_COLUMNS, self.families)):
            write_csv_atomic(self.path(name), columns, rows, self._line_cache.setdefault(name, []) if reuse else None)
        if summary is not None:
            write_json_atomic(self.path("breakage.json"), summary)


#: a replacement may raise kinetic + potential + elastic energy by at most this fraction of the
#: parent's kinetic + elastic energy (the check of every ledger row, :func:`energy_check`)
ENERGY_CHECK_FRACTION = 0.01


def energy_failure_message(row: dict) -> str:
    """The one-line failure of a run whose replacement ``row`` failed its :func:`energy_check` (both
    engines raise it: a run whose replacements made energy is not a result)."""
    return (f"guard energy_check: replacement {row['event']} (rock body {row['parent_id']}, step {row['step']}) "
            f"raised kinetic + potential + elastic energy by {row['energy_change_j']:.4g} J, "
            f"{row['energy_change_rel']:.4g} of the parent's kinetic + elastic energy > {ENERGY_CHECK_FRACTION:g}")


def energy_check(row: dict) -> dict:
    """The energy check of one ledger row: before = the parent's kinetic + potential energy and the
    elastic energy of its contacts (deleted: fracture work); after = the fragments' kinetic +
    potential energy and the elastic energy of their contacts one step later, plus the kinetic +
    potential energy the fines take away. ``energy_ok`` iff the change is at most
    :data:`ENERGY_CHECK_FRACTION` of the parent's kinetic + elastic energy (potential energy
    enters as a difference: its level is arbitrary). ``fracture_work_j``: what the replacement
    took out of the system other than the fines' share."""
    before = row["parent_kinetic_j"] + row["parent_potential_j"] + row["parent_elastic_j"]
    fines = row["fines_kinetic_j"] + row["fines_potential_j"]
    after = row["fragments_mechanical_after_j"] + row["fragments_elastic_after_j"] + fines
    scale = max(row["parent_kinetic_j"] + row["parent_elastic_j"], 1e-300)
    change = after - before
    fracture = (row["parent_kinetic_j"] + row["parent_potential_j"] + row["parent_elastic_j"]
                - row["fragments_kinetic_j"] - row["fragments_potential_j"] - fines)
    return {"energy_before_j": before, "energy_after_j": after, "energy_change_j": change,
            "energy_change_rel": change / scale, "energy_ok": int(change <= ENERGY_CHECK_FRACTION * scale),
            "fracture_work_j": fracture}
