"""The numerical fidelity each job resolves to: ``rockfrag convergence --jobs``.

A fidelity is the set of numerical settings of a rockfall run (workflows/scene/fidelity.py): the
bed's extent and depth, what bounds the bed, the time step (x the P-wave step), the callback
period, the smallest simulated fragment and the rest threshold, each relative to the block
(the bed, on a bed shared by an event's blocks, relative to the event's largest block, which
it is sized for). The bed's grain is not among them: it is the ground (D/10 on the paper's
grid, the event's ground in the field), reported beside them. :func:`job_fidelities` resolves
every job's specs the way the job builds them (``rockfrag run``'s defaults, the sweep presets'
points, the field events' points) and gives one row per job and distinct setting; a job whose
runs differ among themselves shows their range. :func:`agree` says whether every job resolves
to :data:`~workflows.scene.fidelity.DEFAULT_FIDELITY`. A parameter fitted at one fidelity is to
be used only at that one.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pandas as pd

from ..analysis import field_validation as fv
from ..core.paths import REPO_ROOT
from ..run.rundir import read_run_json
from ..scene.fidelity import DEFAULT_FIDELITY, base_grain_factor
from ..scene.kinds import rockfall
from ..sweep.sweepfile import load_sweep
from .validation import DEFAULT_MIN_FRAGMENT_FRACTION, event_points

#: the numerical settings of a fidelity (the fields of DEFAULT_FIDELITY), each a function of
#: (spec, block size D, the size the bed is made for: D, or an event's largest block)
NUMERICAL = {
    "bed_extent_D": lambda s, D, ref: round(s.bed_extent_factor * s.bed_tiles * D / ref, 6),
    "bed_depth_D": lambda s, D, ref: round(s.bed_depth_factor * D / ref, 6),
    "bed_base_depth_D": lambda s, D, ref: round(s.bed_base_depth_factor * D / ref, 6),
    "bed_base_grain_factor": lambda s, D, ref: _base_rule(s, D, ref, "bed_base_grain_factor"),
    "bed_base_grain_max_over_min_fragment": lambda s, D, ref: _base_rule(s, D, ref, "bed_base_grain_max_over_min_fragment"),
    "bed_far_field": lambda s, D, ref: s.bed_far_field,
    "timestep_safety": lambda s, D, ref: s.timestep_safety,
    "breakage_period_steps": lambda s, D, ref: s.breakage_period_steps,
    "min_fragment_D": lambda s, D, ref: round(s.to_params()["fidelity"]["min_fragment_size_m"] / D, 6),
    "end_criterion": lambda s, D, ref: s.end_criterion,
    "end_rest_speed_fraction": lambda s, D, ref: s.end_rest_speed_fraction,
}
#: the ground, reported beside the fidelity (not part of it): grain / the size the bed is made for; and the
#: base's grain the rule gives on it (0: no base)
GROUND = {"bed_grain_over_D": lambda s, D, ref: round(D / s.bed_size_ratio / ref, 6),
          "bed_base_grain_over_D": lambda s, D, ref: round(
              s.bed_params().get("base_d_m", D / s.bed_size_ratio if s.bed_base_depth_factor > 0 else 0.0) / ref, 6)}


def _base_rule(s, D: float, ref: float, name: str):
    """The base's grain is a rule of the ground (fidelity.base_grain_factor), so a job keeps the one fidelity's
    two settings of it (``name``'s value) where its base's grain is what the rule gives on its ground for a
    bed made for ``ref``, and shows its own otherwise: base grain / bed grain, base grain / the fidelity's
    smallest fragment (0.1 x ``ref``)."""
    own = s.resolved_base_grain_factor()
    ground_over_ref = D / s.bed_size_ratio / ref
    want = base_grain_factor(ground_over_ref, DEFAULT_FIDELITY.min_fragment_D)
    if s.bed_base_depth_factor <= 0 or abs(own - want) <= 1e-9 * want:
        return getattr(DEFAULT_FIDELITY, name)
    if name == "bed_base_grain_factor":
        return round(own, 6)
    return round(own * ground_over_ref / DEFAULT_FIDELITY.min_fragment_D, 6)


def fidelity_row(job: str, spec, ref_D: float | None = None) -> dict:
    """One run's :data:`NUMERICAL` settings and :data:`GROUND` from its spec, its bed made for ``ref_D``
    (default: its own block)."""
    D = float(spec.block_size_m)
    ref = float(ref_D) if ref_D else D
    return {"job": job, **{k: f(spec, D, ref) for k, f in NUMERICAL.items()},
            **{k: f(spec, D, ref) for k, f in GROUND.items()}}


def _sweep_rows(job: str, path: Path) -> list[dict]:
    sw = load_sweep(path)
    return [fidelity_row(job, rockfall.RockfallSpec(lithology=p.lithology, **p.axes, **p.fidelity)) for p in sw.points()]


def _field_rows(job: str) -> list[dict]:
    rows = []
    for name, ev in fv.load_events().items():
        ibsd = fv.ibsd_for_event(ev, seed=1)
        pts = event_points(ev, ibsd, seed=1, min_fragment_fraction=DEFAULT_MIN_FRAGMENT_FRACTION)
        d_max = max(float(p.axes["block_size_m"]) for p in pts)     # the shared bed is made for it
        for p in pts:
            spec = rockfall.RockfallSpec(lithology=p.lithology, **p.axes, **p.fidelity)
            rows.append(fidelity_row(f"{job} ({name})", spec, ref_D=d_max))
    return rows


def _span(x: pd.Series):
    """The one value of a column, or "lo-hi" where a job's runs differ."""
    u = x.drop_duplicates()
    if len(u) == 1:
        return u.iloc[0]
    return f"{u.min():.3g}-{u.max():.3g}" if pd.api.types.is_numeric_dtype(u) else "/".join(map(str, u))


def job_fidelities() -> pd.DataFrame:
    """One row per job (columns: job, :data:`NUMERICAL`, :data:`GROUND`, n_runs); a setting on which
    a job's runs differ shows their range."""
    rows = [fidelity_row("rockfrag run", rockfall.RockfallSpec(lithology="limestone", block_size_m=1.0, height_m=10.0))]
    sweeps = Path(REPO_ROOT) / "data" / "sweeps"
    rows += _sweep_rows("study (quick)", sweeps / "quick.toml")
    rows += _sweep_rows("study --preset paper", sweeps / "paper.toml")
    rows += _field_rows("validate / calibrate-field")
    df = pd.DataFrame(rows)
    out = df.groupby("job", sort=False).agg(_span)
    out["n_runs"] = df.groupby("job", sort=False).size()
    return out.reset_index()


def fidelity_of_runs(run_dirs_by_bed) -> dict:
    """The fidelity runs were made at, read from their run.json specs: ``run_dirs_by_bed`` is a list of
    (the size the shared bed was made for (m), [run directories on it]). {setting: value} over
    :data:`NUMERICAL` and :data:`GROUND` (a setting on which the runs differ: its range "lo-hi"); {} when
    no run.json is found (a fidelity then counts as not recorded, workflows/scene/fidelity.departures)."""
    names = {f.name for f in dataclasses.fields(rockfall.RockfallSpec)}
    rows = []
    for ref_D, dirs in run_dirs_by_bed:
        for d in dirs:
            info = read_run_json(d, strict=True) if d else None
            if info is None:
                continue
            spec = info["spec"]
            rows.append(fidelity_row("runs", rockfall.RockfallSpec(**{k: v for k, v in spec.items() if k in names}),
                                     ref_D=ref_D))
    if not rows:
        return {}
    out = pd.DataFrame(rows).drop(columns="job").agg(_span)
    return {k: (v.item() if hasattr(v, "item") else v) for k, v in out.items()}


def agree(df: pd.DataFrame, fidelity=DEFAULT_FIDELITY) -> bool:
    """Do all jobs resolve to ``fidelity`` (the numerical settings only; the ground may differ)?"""
    want = fidelity.as_dict()
    return all(r[k] == want[k] for _, r in df.iterrows() for k in NUMERICAL)


def markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in r) + " |"
              for r in df.itertuples(index=False)]
    return "\n".join(lines)
