"""The main job: a rockfall sweep, then the analysis and the report (``rockfrag study``).

Presets are sweep files shipped in ``data/sweeps/``:

* ``quick`` (``data/sweeps/quick.toml``): 48 runs, measured time in docs/sweeps.md
  (two lithologies, four heights, two block sizes, three replicates; small
  blocks and a coarse bed, every run followed to rest or cut at its time
  guard; the numbers behind the choice are in docs/sweeps.md);
* ``paper`` (``data/sweeps/paper.toml``): the paper's Table 4 (D in
  {0.5, 1, 2, 4} m, h in {1 ... 200} m) for the three lithologies, with
  replicates, at the scene's default fidelity.

:func:`run_study` runs the sweep into ``DIR/runs`` (resuming: only missing
or interrupted points run), then ``workflows.present.analysis_outputs.analyze`` over the
completed runs into ``DIR`` (``breakage.csv``, ``fits.json``,
``figures/``, ``report.md``). The analysis is skipped when its inputs (the
completed runs and their ``run.json``) are unchanged since the last time and
its outputs are present, so a second ``rockfrag study`` on the same DIR
does nothing that is already done.
"""
from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from breakage_plugin.materials import data_dir

from ..core.atomic_io import write_text_atomic
from ..analysis.fate import fate_lines
from ..present.analysis_outputs import analyze
from ..run.rundir import RUN_JSON
from ..sweep.driver import run_sweep
from ..sweep.sweepfile import Sweep, load_sweep

PRESETS = ("quick", "paper")
#: files the analysis writes that must exist for it to count as done
ANALYSIS_OUTPUTS = ("breakage.csv", "fits.json", "report.md")
_STAMP = ".sweep/analysis_inputs.json"


def preset_path(preset: str) -> Path:
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    return data_dir() / "sweeps" / f"{preset}.toml"


def load_preset(preset: str, engine: str | None = None) -> Sweep:
    """The sweep of a study preset (``engine``: every point's, default the spec's)."""
    return load_sweep(preset_path(preset), engine=engine)


@dataclass
class StudyResult:
    out_dir: Path
    sweep_result: object
    analysis: object | None = None  # workflows.analysis.analyze.AnalysisResult
    analysis_skipped: bool = False
    analysis_error: str | None = None
    wall_s: float = 0.0
    lines: list = field(default_factory=list)


def _inputs_stamp(run_dirs) -> str:
    h = hashlib.sha256()
    for rd in sorted(str(r) for r in run_dirs):
        p = Path(rd) / RUN_JSON
        try:
            h.update(rd.encode() + b"\0" + p.read_bytes() + b"\0")
        except OSError:
            h.update(rd.encode() + b"\0missing\0")
    return h.hexdigest()


def headline_constants(fits: dict) -> list[str]:
    """Lines with the fitted constants: master curve, then Br(l) = a(1 - exp(-b l)) per lithology."""
    lines = []
    mc = fits.get("master_curve", {})
    if mc.get("ok"):
        p = mc["params"]
        lines.append(f"master curve eta = k1 l^k2: k1 = {_fmt(p['k1'])}, k2 = {_fmt(p['k2'])}, "
                     f"R^2 = {mc.get('r2', float('nan')):.4f}  (paper: k1 = 0.32, k2 = -0.15, R^2 > 0.9877)")
    else:
        lines.append(f"master curve: not fitted ({mc.get('reason', 'no data')})")
    sat = fits.get("saturation", {})
    for lith, f in sorted(sat.items()) if isinstance(sat, dict) else []:
        if isinstance(f, dict) and f.get("ok"):
            p = f["params"]
            lines.append(f"  {lith}: Br = a(1 - exp(-b l)), a = {_fmt(p['a'])}, b = {_fmt(p['b'])}, "
                         f"R^2 = {f.get('r2', float('nan')):.4f}")
        elif isinstance(f, dict):
            lines.append(f"  {lith}: saturation fit not possible ({f.get('reason', '?')})")
    return lines


def _fmt(p) -> str:
    if isinstance(p, dict):
        v = p.get("value")
        ci = p.get("ci95") or [None, None]
        s = f"{v:.3g}" if isinstance(v, (int, float)) else str(v)
        if ci and ci[0] is not None and ci[1] is not None:
            s += f" [{ci[0]:.3g}, {ci[1]:.3g}]"
        return s
    return f"{p:.3g}" if isinstance(p, (int, float)) else str(p)


def run_study(out_dir, preset: str = "quick", *, sweep: Sweep | None = None, executor=None,
              retry_failed: bool = False, progress: bool = True, stream=None, analysis_options=None,
              after_run=None, engine: str | None = None) -> StudyResult:
    """Run the preset's sweep (or ``sweep``) into ``out_dir`` (resuming), analyse it, write the report.

    ``analysis_options``: a ``workflows.analysis.analyze.AnalysisOptions`` (default: its defaults).
    ``after_run``: the sweep's hook for each run completed now (e.g. its pictures). ``engine``:
    the preset's engine (``--engine``).
    """
    stream = stream or sys.stderr
    t0 = time.monotonic()
    if sweep is None:
        sweep = load_preset(preset, engine)
    out_dir = Path(out_dir)
    sres = run_sweep(sweep, out_dir, executor=executor, retry_failed=retry_failed,
                     progress=progress, stream=stream, after_run=after_run)
    result = StudyResult(out_dir=out_dir, sweep_result=sres)
    run_dirs = sres.run_dirs(completed_only=True)
    stamp = _inputs_stamp(run_dirs)
    stamp_path = out_dir / _STAMP
    old = None
    try:
        old = json.loads(stamp_path.read_text()).get("stamp")
    except (OSError, ValueError):
        pass
    have_outputs = all((out_dir / f).is_file() for f in ANALYSIS_OUTPUTS)
    if not run_dirs:
        result.analysis_error = "no completed run to analyse"
    elif old == stamp and have_outputs:
        result.analysis_skipped = True
    else:
        print(f"analysing {len(run_dirs)} completed runs into {out_dir} ...", file=stream)
        try:
            result.analysis = analyze(run_dirs, out_dir, analysis_options)
            write_text_atomic(stamp_path, json.dumps({"stamp": stamp, "n_runs": len(run_dirs)}) + "\n")
        except Exception as exc:  # e.g. too few points to fit: report it; the runs are kept
            result.analysis_error = f"{type(exc).__name__}: {exc}"
    result.wall_s = time.monotonic() - t0
    result.lines = _final_lines(result)
    return result


def _final_lines(r: StudyResult) -> list[str]:
    s = r.sweep_result
    lines = [
        f"study done in {r.wall_s:.0f} s: {s.n_points} points of sweep {s.sweep.name!r}; "
        f"run now {len(s.ran)} ({len(s.completed_now)} completed, {len(s.failed_now)} failed), "
        f"already complete {len(s.already_completed)}",
    ]
    if s.failed:
        lines.append(f"failed: {len(s.failed)} point(s)"
                     + ("" if not s.skipped_failed else " (earlier failures are retried with --retry-failed)"))
        for name, msg in s.failed[:10]:
            lines.append(f"  {name}: {msg}")
        if len(s.failed) > 10:
            lines.append(f"  ... see {r.out_dir / 'points.csv'}")
    else:
        lines.append("failed: none")
    fits = None
    if r.analysis is not None:
        fits = r.analysis.fits
    elif r.analysis_skipped:
        try:
            fits = json.loads((r.out_dir / "fits.json").read_text())
        except (OSError, ValueError):
            fits = None
        lines.append("analysis: up to date (inputs unchanged), not redone")
    if r.analysis_error:
        lines.append(f"analysis: not done: {r.analysis_error}")
    if fits is not None:
        lines += fate_lines(fits.get("fate") or {})
        lines += headline_constants(fits)
    report = r.out_dir / "report.md"
    if report.is_file():
        lines.append(f"report: {report}")
    return lines
