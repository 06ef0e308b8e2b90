"""The corpus of bad inputs: each gives one line naming the option or the file (and line or row),
the expected exit code (2: bad input), no traceback, and no YADE started.

Every case runs ``rockfrag`` (``workflows.cli.main``) in this process with a stub ``yade`` first
on PATH: the stub only records that it was started (and fails), which proves that a refusal
came before YADE. The fault cases damage the outputs of one real run (a small breaking rockfall,
run once with real YADE for the module: 12 fragments, 24 fines rows): fragments.csv cut after
some rows, cut to its header, cut in the middle of a row, a changed digit, a mass balance off,
a completion marker of an older rockfrag. Those given to ``rockfrag sweep`` are a point whose run
is refused ("invalid"): the sweep goes on with its other points and exits 1 (a point not
completed), never re-running or accepting it.
"""
from __future__ import annotations

import io
import json
import shutil
import stat
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from workflows.cli import main
from workflows.run.rundir import outputs_record
from workflows.sweep.driver import run_sweep
from workflows.sweep.executors import LocalExecutor
from workflows.sweep.sweepfile import load_sweep

#: the real run of the fault cases: the breaking rockfall of tests/yade/test_repeatability.py (0.2 m, h = 10 m)
REAL_SWEEP = textwrap.dedent("""\
    [sweep]
    name = "real"
    scene = "rockfall"
    lithologies = ["limestone"]
    timeout_s = 300
    [grid]
    block_size_m = [0.2]
    height_m = [10.0]
    [replicates]
    seeds = [1]
    [fidelity]
    bed_size_ratio = 4.0
    bed_extent_factor = 2.0
    bed_depth_factor = 0.5
    max_time_s = 0.0013
    min_fragment_size_m = 0.04
    vtk_frames = 0
    breakage_enabled = true
    size_law = "vogel_peukert"    # breaks at the first impact (the default law breaks nothing in this small scene)
    """)
RUN = ["run", "rockfall", "--lithology", "limestone", "--height", "2", "--out", "{t}/o", "--quiet"]
RUN1 = RUN + ["--block-size", "1"]
DW = ["run", "drop-weight", "--lithology", "limestone", "--out", "{t}/o", "--quiet"]
SWEEP_OK = """[sweep]\nscene = "rockfall"\nlithologies = ["limestone"]\n[grid]\nblock_size_m = [0.5]\nheight_m = [2.0]\n"""


@pytest.fixture(scope="module")
def real_sweep(tmp_path_factory):
    """A sweep directory holding one completed real run (real YADE, not the stub)."""
    root = tmp_path_factory.mktemp("real")
    sf = root / "real.toml"
    sf.write_text(REAL_SWEEP)
    sweep = load_sweep(sf)
    res = run_sweep(sweep, root / "sweep", executor=LocalExecutor(1), progress=False, stream=io.StringIO())
    assert res.completed_now == [sweep.points()[0].name], res.summary_lines()
    run_dir = root / "sweep" / "runs" / res.completed_now[0]
    assert (run_dir / "fragments.csv").read_text().count("\n") >= 6   # rows to cut
    return sf, root / "sweep", res.completed_now[0]


# --------------------------------------------------------------------------- damage to a real run
def _cut_rows(n):
    def f(run):
        p = run / "fragments.csv"
        p.write_text("".join(p.read_text().splitlines(keepends=True)[:n + 1]))
    return f


def _cut_bytes(name, n_lines_kept):
    def f(run):
        p = run / name
        lines = p.read_text().splitlines(keepends=True)
        p.write_text("".join(lines[:n_lines_kept]) + lines[n_lines_kept][:7])
    return f


def _change_digit(run):
    p = run / "fragments.csv"
    text = p.read_text()
    i = text.index("\n") + 1 + text.splitlines()[1].rindex(",") + 3   # a digit of the first row's last value
    d = text[i]
    p.write_text(text[:i] + ("1" if d != "1" else "2") + text[i + 1:])


def _mass_off(run):
    """A run whose tables match their record but lose mass: the record is rewritten after a mass is cut."""
    p = run / "fragments.csv"
    lines = p.read_text().splitlines(keepends=True)
    cols = lines[0].strip().split(",")
    k = cols.index("mass_kg")
    row = lines[1].rstrip("\n").split(",")
    row[k] = repr(float(row[k]) * 0.999)
    lines[1] = ",".join(row) + "\n"
    p.write_text("".join(lines))
    marker = json.loads((run / "completed.json").read_text())
    marker["outputs"] = outputs_record(run)
    (run / "completed.json").write_text(json.dumps(marker))


def _old_marker(run):
    marker = json.loads((run / "completed.json").read_text())
    marker.pop("outputs")
    marker.pop("mass_balance")
    (run / "completed.json").write_text(json.dumps(marker))


def _remove(name):
    return lambda run: (run / name).unlink()


def _failed(run):
    info = json.loads((run / "run.json").read_text())
    info["status"] = "failed"
    (run / "run.json").write_text(json.dumps(info))


# --------------------------------------------------------------------------- inputs
def _inputs(t: Path) -> None:
    """Every file the cases name, under ``t``."""
    (t / "AFILE").write_text("not a directory\n")
    (t / "adir").mkdir()
    (t / "binary.toml").write_bytes(b"\xff\xfe\x00\x01binary")
    (t / "binary.csv").write_bytes(b"\xff\xfe\x00\x01binary")
    w = lambda name, text: (t / name).write_text(textwrap.dedent(text))  # noqa: E731
    w("sub.toml", 'scene = "rockfall"\nlithology = "limestone"\nblock_size_m = 0.5\nheight_m = 2.0\n'
                  '[whatever]\nblock_size_m = 1e-9\n')
    w("two_tables.toml", 'scene = "rockfall"\nlithology = "limestone"\nblock_size_m = 0.5\nheight_m = 2.0\n'
                         '[a]\nbed_size_ratio = 4.0\n[b]\nbed_size_ratio = 5.0\n')
    w("nested.toml", 'scene = "rockfall"\nlithology = "limestone"\nblock_size_m = 0.5\nheight_m = 2.0\n'
                     '[a.b]\nbed_size_ratio = 4.0\n')
    w("small_block.toml", 'scene = "rockfall"\nlithology = "limestone"\nblock_size_m = 0.01\nheight_m = 2.0\n')
    w("unknown_key.toml", 'scene = "rockfall"\nlithology = "limestone"\nblock_size_m = 0.5\nheight_m = 2.0\n'
                          'bed_ratio = 4\n')
    w("grid_ok.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5]\nheight_m = [2.0]\n')
    w("grid_unknown.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5]\nheight_m = [2.0]\nseeds = [1]\n')
    w("grid_tiny.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5, 1e-6]\nheight_m = [2.0]\n')
    w("grid_chalk.toml", 'lithologies = ["limestone", "chalk"]\nblock_size_m = [0.5]\nheight_m = [2.0]\n')
    w("grid_nan.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5]\nheight_m = [2.0, nan]\n')
    head = '[sweep]\nscene = "rockfall"\n'
    w("sw_grid_dir.toml", head + 'lithologies = ["limestone"]\ngrid_file = "adir"\n')
    w("sw_grid_missing.toml", head + 'lithologies = ["limestone"]\ngrid_file = "nowhere.toml"\n')
    w("sw_grid_binary.toml", head + 'grid_file = "binary.toml"\n')
    w("sw_grid_unknown.toml", head + 'grid_file = "grid_unknown.toml"\n')
    w("sw_grid_tiny.toml", head + 'grid_file = "grid_tiny.toml"\n')
    w("sw_grid_chalk.toml", head + 'grid_file = "grid_chalk.toml"\n')
    w("sw_grid_nan.toml", head + 'grid_file = "grid_nan.toml"\n')
    w("sw_grid_and_inline.toml", head + 'grid_file = "grid_ok.toml"\n[grid]\nheight_m = [5.0]\n')
    w("sw_liths_twice.toml", head + 'lithologies = ["ls_sandstone"]\ngrid_file = "grid_ok.toml"\n')
    w("sw_huge_count.toml", SWEEP_OK + "[replicates]\ncount = 100000000\n")
    w("sw_many_points.toml", SWEEP_OK.replace("[0.5]", "[0.5, 1.0]") + "[replicates]\ncount = 6000\n")
    w("sw_tiny_block.toml", SWEEP_OK.replace("[0.5]", "[0.5, 1e-6]"))
    w("sw_bad_fidelity.toml", SWEEP_OK + "[fidelity]\nbed_size_ratio = 80.0\n")
    w("sw_ok.toml", SWEEP_OK)
    w("ibsd_huge.csv", "volume_m3\n0.1\n0.2\n1e12\n")
    w("ibsd_tiny.csv", "volume_m3\n0.1\n1e-30\n")
    w("ibsd_text.csv", "volume_m3\n0.1\nbig\n")
    w("ref_no_size.csv", "specific_energy_j_per_kg,trials,breaks\n10,5,1\n20,5,3\n")


# --------------------------------------------------------------------------- the corpus
@dataclass(frozen=True)
class Case:
    """argv ({t}: the case's directory; {run}: the damaged real run; {sweep}: its sweep directory,
    {sweep_file} its sweep file, {point}: the run's name), the words the one line must hold."""

    id: str
    argv: list
    needles: tuple
    code: int = 2
    damage: object = None           # callable on the real run's copy (a fault case)
    env: dict = field(default_factory=dict)


def C(id, argv, *needles, code=2, damage=None, env=None):
    return Case(id, list(argv), tuple(needles), code, damage, env or {})


ANALYZE = ["analyze", "{run}", "--out", "{t}/a", "--no-figures", "--n-boot", "0"]
RESUME = ["sweep", "{sweep_file}", "--out", "{sweep}", "--no-progress", "--no-figures"]

CASES = [
    # ---- item 2: outputs that do not match the completion record (real YADE run, then damaged)
    C("analyze-fragments-rows-cut", ANALYZE, "/fragments.csv: 3 data rows", "ends after line 4", "completed.json records ",
      damage=_cut_rows(3)),
    C("analyze-fragments-header-only", ANALYZE, "/fragments.csv: header only", damage=_cut_rows(0)),
    C("analyze-fragments-cut-mid-row", ANALYZE, "/fragments.csv: line 5 is cut short", damage=_cut_bytes("fragments.csv", 4)),
    C("analyze-fines-cut-mid-row", ANALYZE, "/fines.csv: line 3 is cut short", damage=_cut_bytes("fines.csv", 2)),
    C("analyze-energy-rows-cut", ANALYZE, "/energy.csv: ", "data rows", damage=lambda r: (r / "energy.csv").write_text(
        "".join((r / "energy.csv").read_text().splitlines(keepends=True)[:3]))),
    C("analyze-fragments-digit-changed", ANALYZE, "/fragments.csv: contents differ", damage=_change_digit),
    C("analyze-mass-balance-off", ANALYZE, "fragments.csv + fines.csv: mass balance off", "tolerance 1e-09",
      damage=_mass_off),
    C("analyze-marker-of-older-rockfrag", ANALYZE, "/completed.json: records no checksum", damage=_old_marker),
    C("analyze-ledger-missing", ANALYZE, "/ledger.csv: missing", damage=_remove("ledger.csv")),
    C("analyze-marker-missing", ANALYZE, "/completed.json: missing", damage=_remove("completed.json")),
    C("analyze-nothing-completed", ANALYZE, "no run analysed", "status 'failed'", damage=_failed),
    C("analyze-one-of-two-refused", ["analyze", "{run}", "{healthy}", "--out", "{t}/a", "--no-figures", "--n-boot", "0"],
      "refused:", "/fragments.csv: 3 data rows", code=1, damage=_cut_rows(3)),
    C("sweep-fragments-rows-cut", RESUME, "FAILED {point}: invalid output: runs/{point}/fragments.csv: 3 data rows",
      code=1, damage=_cut_rows(3)),
    C("sweep-fragments-header-only", RESUME, "invalid output: runs/{point}/fragments.csv: header only", code=1,
      damage=_cut_rows(0)),
    C("sweep-fragments-cut-mid-row", RESUME, "invalid output: runs/{point}/fragments.csv: line 5 is cut short", code=1,
      damage=_cut_bytes("fragments.csv", 4)),
    C("sweep-mass-balance-off", RESUME, "invalid output: runs/{point}/fragments.csv + fines.csv: mass balance off",
      code=1, damage=_mass_off),
    C("run-into-a-refused-run", ["run", "rockfall", "--lithology", "limestone", "--block-size", "0.2", "--height", "10",
                                 "--seed", "1", "--set", "bed_size_ratio=4.0", "--set", "bed_extent_factor=2.0",
                                 "--set", "bed_depth_factor=0.5", "--set", "max_time_s=0.0013",
                                 "--set", "min_fragment_size_m=0.04", "--set", "vtk_frames=0",
                                 "--set", "breakage_enabled=true", "--set", 'size_law="vogel_peukert"',
                                 "--out", "{run}", "--quiet"],
      "--out", "do not match its completion record", "/fragments.csv: 3 data rows", damage=_cut_rows(3)),
    # ---- item 3: bounds on sizes, heights, speeds and volumes; the time limit
    C("run-block-size-1e-6", RUN + ["--block-size", "1e-6"], "--block-size 1e-06", "block_size_m must be >= 0.05"),
    C("run-block-size-25", RUN + ["--block-size", "25"], "--block-size 25.0", "<= 20"),
    C("run-block-size-nan", RUN + ["--block-size", "nan"], "--block-size nan", "must be finite"),
    C("run-height-5000", RUN1[:4] + ["--block-size", "1", "--height", "5000", "--out", "{t}/o"], "--height 5000.0",
      "height_m must be >= 0 and <= 2000"),
    C("run-height-negative", RUN1[:4] + ["--block-size", "1", "--height", "-3", "--out", "{t}/o"], "--height -3.0"),
    C("run-particle-size-1e-5", DW + ["--particle-size", "1e-5", "--velocity", "2"], "--particle-size 1e-05",
      "particle_size_m must be >= 0.001"),
    C("run-velocity-50", DW + ["--particle-size", "0.02", "--velocity", "50"], "--velocity 50.0", "<= 10"),
    C("run-set-ball-diameter-1e-4", DW + ["--particle-size", "0.02", "--velocity", "2", "--set", "ball_diameter_m=1e-4"],
      "--set ball_diameter_m=0.0001", "ball_diameter_m must be >= 0.01"),
    C("run-set-bed-size-ratio-60", RUN1 + ["--set", "bed_size_ratio=60"], "--set bed_size_ratio=60",
      "bed_size_ratio must be >= 2 and <= 50"),
    C("run-set-bed-extent-0.5", RUN1 + ["--set", "bed_extent_factor=0.5"], "bed_extent_factor must be >= 1"),
    C("run-set-bed-depth-0.1", RUN1 + ["--set", "bed_depth_factor=0.1"], "bed_depth_factor must be >= 0.2"),
    C("run-bed-of-25-million-spheres", RUN1 + ["--set", "bed_size_ratio=40", "--set", "bed_extent_factor=20"],
      "bed_size_ratio, bed_extent_factor and bed_depth_factor", "more than 1,000,000"),
    C("run-set-min-fragment-1e-5", RUN1 + ["--set", "min_fragment_size_m=1e-5"], "--set min_fragment_size_m=1e-05",
      "must be >= 0.01"),
    C("run-set-max-time-100", RUN1 + ["--set", "max_time_s=100"], "--set max_time_s=100", "max_time_s must be > 0 and <= 10"),
    C("run-set-gravity-1000", RUN1 + ["--set", "gravity_m_per_s2=1000"], "gravity_m_per_s2 must be >= 0 and <= 30"),
    C("run-timeout-negative", RUN1 + ["--timeout", "-5"], "--timeout must be a finite number of seconds > 0"),
    C("run-timeout-text", RUN1 + ["--timeout", "soon"], "--timeout must be a number of seconds or 'none'"),
    C("run-threads-0", RUN1 + ["--threads", "0"], "--threads must be an integer >= 1"),
    C("scene-file-block-0.01", ["run", "--scene", "{t}/small_block.toml", "--out", "{t}/o"], "small_block.toml:3:",
      "block_size_m must be >= 0.05"),
    C("sweep-grid-block-1e-6", ["sweep", "{t}/sw_tiny_block.toml", "--out", "{t}/s"], "sw_tiny_block.toml:5:",
      "block_size_m[1]", "block_size_m must be >= 0.05"),
    C("sweep-fidelity-bed-ratio-80", ["sweep", "{t}/sw_bad_fidelity.toml", "--out", "{t}/s"], "sw_bad_fidelity.toml:8:",
      "fidelity.bed_size_ratio"),
    C("validate-ibsd-volume-1e-30", ["validate", "--event", "vallirana", "--ibsd", "{t}/ibsd_tiny.csv", "--out", "{t}/v"],
      "ibsd_tiny.csv: row 2, column 'volume_m3'", ">= 6.54e-05", "got 1e-30"),
    C("validate-ibsd-volume-1e12", ["validate", "--event", "vallirana", "--ibsd", "{t}/ibsd_huge.csv", "--out", "{t}/v"],
      "ibsd_huge.csv: row 3, column 'volume_m3'", "<= 4189", "got 1e+12"),
    C("validate-ibsd-volume-text", ["validate", "--event", "vallirana", "--ibsd", "{t}/ibsd_text.csv", "--out", "{t}/v"],
      "ibsd_text.csv: row 2, column 'volume_m3'", "'big'"),
    C("validate-min-fragment-fraction-1e-4", ["validate", "--event", "vallirana", "--min-fragment-fraction", "1e-4",
                                              "--out", "{t}/v"], "--min-fragment-fraction must be in [0.01"),
    C("calibrate-min-fragment-fraction-1e-3", ["calibrate", "--lithology", "limestone", "--min-fragment-fraction", "1e-3",
                                               "--out", "{t}/c"], "--min-fragment-fraction must be >= 0.01"),
    # ---- item 4: output paths that cannot be made
    C("run-out-is-a-file", RUN1[:4] + ["--block-size", "1", "--height", "2", "--out", "{t}/AFILE"], "--out",
      "AFILE' is a file, not a directory"),
    C("run-out-under-a-file", RUN1[:4] + ["--block-size", "1", "--height", "2", "--out", "{t}/AFILE/x"],
      "--out", "AFILE' is a file, so no directory can be made under it"),
    C("run-out-in-proc", RUN1[:4] + ["--block-size", "1", "--height", "2", "--out", "/proc/x"], "--out '/proc/x'",
      "cannot make a directory under '/proc'"),
    C("run-bed-cache-is-a-file", RUN1 + ["--bed-cache", "{t}/AFILE"], "--bed-cache", "AFILE' is a file"),
    C("run-bed-cache-env-is-a-file", RUN1, "bed cache (ROCKFRAG_BED_CACHE", "AFILE' is a file",
      env={"ROCKFRAG_BED_CACHE": "{t}/AFILE"}),
    C("sweep-out-is-a-file", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/AFILE"], "--out", "is a file, not a directory"),
    C("sweep-export-under-a-file", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/s", "--export-yade-batch", "{t}/AFILE/t.txt"],
      "--export-yade-batch", "AFILE/t.txt", "is a file, not a directory"),
    C("sweep-export-is-a-directory", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/s", "--export-yade-batch", "{t}/adir"],
      "--export-yade-batch", "is a directory; give a file name"),
    C("sweep-export-in-proc", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/s", "--export-yade-batch", "/proc/x/t.txt"],
      "--export-yade-batch '/proc/x/t.txt'", "cannot write under '/proc'"),
    C("sweep-grid-file-is-a-directory", ["sweep", "{t}/sw_grid_dir.toml", "--out", "{t}/s"], "sw_grid_dir.toml:4:",
      "sweep.grid_file", "adir is a directory, not a grid file"),
    C("sweep-grid-file-missing", ["sweep", "{t}/sw_grid_missing.toml", "--out", "{t}/s"], "sw_grid_missing.toml:4:",
      "file not found"),
    C("sweep-replicates-count-1e8", ["sweep", "{t}/sw_huge_count.toml", "--out", "{t}/s"], "sw_huge_count.toml:8:",
      "replicates.count", "must be at most 10,000"),
    C("sweep-12000-points", ["sweep", "{t}/sw_many_points.toml", "--out", "{t}/s"], "sw_many_points.toml:7:",
      "12,000 points, more than a sweep's 10,000"),
    C("analyze-out-is-a-file", ["analyze", "{t}/adir", "--out", "{t}/AFILE"], "--out", "is a file, not a directory"),
    C("study-out-under-a-file", ["study", "--out", "{t}/AFILE/x"], "--out", "no directory can be made under it"),
    C("calibrate-out-in-proc", ["calibrate", "--lithology", "limestone", "--out", "/proc/x"], "--out '/proc/x'"),
    C("validate-out-is-a-file", ["validate", "--event", "vallirana", "--out", "{t}/AFILE"], "--out", "is a file"),
    C("validate-seeds-backwards", ["validate", "--seeds", "5-1", "--out", "{t}/v"], "--seeds", "'5-1' is empty"),
    C("validate-seeds-text", ["validate", "--seeds", "one", "--out", "{t}/v"], "--seeds", "'one'"),
    C("validate-seed-and-seeds", ["validate", "--seed", "1", "--seeds", "2", "--out", "{t}/v"], "--seed or --seeds"),
    C("validate-replicates-0", ["validate", "--replicates", "0", "--out", "{t}/v"], "--replicates", "'0'"),
    C("validate-replicates-30", ["validate", "--replicates", "30", "--out", "{t}/v"], "--replicates", "multiple of 20 (batches of 20 strata), got '30'"),
    C("calibrate-field-t10-rule", ["calibrate-field", "--t10-rule", "tavares", "--out", "{t}/cf"], "--t10-rule",
      "'tavares'"),
    C("accuracy-out-is-a-file", ["accuracy", "--quick", "--out", "{t}/AFILE"], "--out", "is a file"),
    C("stability-out-under-a-file", ["stability", "--out", "{t}/AFILE/s"], "--out", "no directory can be made"),
    C("render-out-under-a-file", ["render", "{t}/adir", "--out", "{t}/AFILE/a.gif"], "--out", "is a file, not a directory"),
    # ---- item 6: no silent overrides
    C("scene-sub-table-over-top-level", ["run", "--scene", "{t}/sub.toml", "--out", "{t}/o"], "sub.toml:6:",
      "block_size_m is given twice (at the top level and in [whatever])"),
    C("scene-key-in-two-sub-tables", ["run", "--scene", "{t}/two_tables.toml", "--out", "{t}/o"], "two_tables.toml:8:",
      "bed_size_ratio is given twice (in [a] and in [b])"),
    C("scene-nested-table", ["run", "--scene", "{t}/nested.toml", "--out", "{t}/o"], "nested.toml:5:", "[a.b]"),
    C("scene-unknown-key", ["run", "--scene", "{t}/unknown_key.toml", "--out", "{t}/o"], "unknown_key.toml:5:",
      "unknown rockfall scene parameter(s): bed_ratio"),
    C("set-repeated", RUN1 + ["--set", "timestep_safety=0.2", "--set", "timestep_safety=0.3"],
      "--set timestep_safety is given twice"),
    C("set-block-size-and-option", RUN1 + ["--set", "block_size_m=2"], "--set block_size_m conflicts with --block-size"),
    C("set-height-and-option", RUN1 + ["--set", "height_m=3"], "--set height_m conflicts with --height"),
    C("set-seed-and-option", RUN1 + ["--seed", "2", "--set", "seed=3"], "--set seed conflicts with --seed"),
    C("set-breakage-and-no-breakage", RUN1 + ["--no-breakage", "--set", "breakage_enabled=true"],
      "--set breakage_enabled conflicts with --no-breakage"),
    C("set-scene", RUN1 + ["--set", "scene='drop-weight'"], "--set scene=...: the scene is the sub-command"),
    C("set-unknown-field", RUN1 + ["--set", "bogus=1"], "unknown rockfall scene parameter(s): bogus"),
    C("set-without-equals", RUN1 + ["--set", "timestep_safety"], "--set expects NAME=VALUE"),
    C("sweep-inline-grid-and-grid-file", ["sweep", "{t}/sw_grid_and_inline.toml", "--out", "{t}/s"],
      "sw_grid_and_inline.toml:5:", "grid.height_m", "also given by grid_file", "(line 3)"),
    C("sweep-lithologies-and-grid-file", ["sweep", "{t}/sw_liths_twice.toml", "--out", "{t}/s"],
      "sw_liths_twice.toml:3:", "sweep.lithologies", "also given by grid_file"),
    C("grid-file-unknown-key", ["sweep", "{t}/sw_grid_unknown.toml", "--out", "{t}/s"], "grid_unknown.toml:4:",
      "key 'seeds': unknown key in a rockfall grid file"),
    C("grid-file-block-1e-6-blamed-on-it", ["sweep", "{t}/sw_grid_tiny.toml", "--out", "{t}/s"], "grid_tiny.toml:2:",
      "key 'block_size_m[1]'", "block_size_m must be >= 0.05"),
    C("grid-file-unknown-lithology-blamed-on-it", ["sweep", "{t}/sw_grid_chalk.toml", "--out", "{t}/s"],
      "grid_chalk.toml:1:", "lithologies[1]", "unknown lithology 'chalk'"),
    C("grid-file-nan-height-blamed-on-it", ["sweep", "{t}/sw_grid_nan.toml", "--out", "{t}/s"], "grid_nan.toml:3:",
      "height_m[1]"),
    C("abbreviation-hei", RUN1[:4] + ["--block-size", "1", "--hei", "2", "--out", "{t}/o"],
      "rockfrag run rockfall: error:", "--height"),
    C("abbreviation-lith", ["run", "rockfall", "--lith", "limestone", "--block-size", "1", "--height", "2", "--out", "{t}/o"],
      "rockfrag run rockfall: error:", "--lithology"),
    C("abbreviation-sweep-ret", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/s", "--ret"],
      "rockfrag sweep: error: unrecognized arguments: --ret"),
    C("abbreviation-analyze-n-b", ["analyze", "{t}/adir", "--out", "{t}/a", "--n-b", "5"],
      "rockfrag analyze: error: unrecognized arguments: --n-b 5"),
    C("abbreviation-top-level-ver", ["--ver"], "rockfrag: error:", "--ver"),
    # ---- item 7: messages that say where
    C("scene-file-binary", ["run", "--scene", "{t}/binary.toml", "--out", "{t}/o"], "binary.toml", "is not UTF-8 text",
      "byte 0xff at offset 0"),
    C("scene-file-is-a-directory", ["run", "--scene", "{t}/adir", "--out", "{t}/o"], "scene file", "adir' is a directory"),
    C("scene-file-missing", ["run", "--scene", "{t}/nowhere.toml", "--out", "{t}/o"], "nowhere.toml' does not exist"),
    C("grid-file-binary", ["sweep", "{t}/sw_grid_binary.toml", "--out", "{t}/s"], "sw_grid_binary.toml:3:",
      "binary.toml is not UTF-8 text"),
    C("sweep-file-binary", ["sweep", "{t}/binary.toml", "--out", "{t}/s"], "SWEEP_FILE", "binary.toml' is not UTF-8 text"),
    C("sweep-file-is-a-directory", ["sweep", "{t}/adir", "--out", "{t}/s"], "SWEEP_FILE", "adir' is a directory"),
    C("sweep-scheduler-notaurl", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/s", "--scheduler", "notaurl://"],
      "--scheduler 'notaurl://'", "unknown scheme 'notaurl'"),
    C("sweep-scheduler-no-port", ["sweep", "{t}/sw_ok.toml", "--out", "{t}/s", "--scheduler", "tcp://localhost"],
      "--scheduler 'tcp://localhost'", "missing port"),
    C("study-scheduler-notaurl", ["study", "--out", "{t}/st", "--scheduler", "notaurl://"], "--scheduler 'notaurl://'"),
    C("validate-scheduler-notaurl", ["validate", "--event", "vallirana", "--out", "{t}/v", "--scheduler", "notaurl://"],
      "--scheduler 'notaurl://'"),
    C("validate-ibsd-binary", ["validate", "--event", "vallirana", "--ibsd", "{t}/binary.csv", "--out", "{t}/v"],
      "IBSD file", "binary.csv", "is not UTF-8 text"),
    C("validate-ibsd-is-a-directory", ["validate", "--event", "vallirana", "--ibsd", "{t}/adir", "--out", "{t}/v"],
      "IBSD file", "adir' is a directory"),
    C("calibrate-hint-names-particle-sizes", ["calibrate", "--lithology", "limestone", "--reference",
                                              "{t}/ref_no_size.csv", "--no-campaign", "--out", "{t}/c"],
      "ref_no_size.csv: no column 'particle_size_m'", "--particle-sizes"),
    C("calibrate-reference-binary", ["calibrate", "--lithology", "limestone", "--reference", "{t}/binary.csv",
                                     "--no-campaign", "--out", "{t}/c"], "binary.csv"),
    C("run-unknown-lithology", RUN[:3] + ["chalk", "--block-size", "1", "--height", "2", "--out", "{t}/o"],
      "--lithology 'chalk'", "lithology must be one of"),
    C("run-velocity-text", DW + ["--particle-size", "0.02", "--velocity", "fast"], "argument --velocity",
      "invalid float value: 'fast'"),
    C("analyze-path-missing", ["analyze", "{t}/nowhere", "--out", "{t}/a"], "nowhere' does not exist"),
]


def _fill(x: str, subs: dict) -> str:
    for k, v in subs.items():
        x = x.replace("{" + k + "}", str(v))
    return x


def _stub(directory: Path) -> Path:
    """A ``yade`` that records its start (and fails): proof that a refusal came before YADE."""
    record = directory / "yade-started.txt"
    stub = directory / "yade"
    stub.write_text(f"#!/bin/sh\necho \"$@\" >> '{record}'\nexit 1\n")
    stub.chmod(stub.stat().st_mode | stat.S_IXUSR)
    return record


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gives_one_line_naming_it(case, tmp_path, monkeypatch, capsys, request):
    t = tmp_path / "case"
    t.mkdir()
    _inputs(t)
    subs = {"t": t}
    if case.damage is not None:
        sweep_file, sweep_dir, point = request.getfixturevalue("real_sweep")
        copy = tmp_path / "sweep"
        shutil.copytree(sweep_dir, copy)
        shutil.copy(sweep_file, tmp_path / "real.toml")
        case.damage(copy / "runs" / point)
        subs.update(run=copy / "runs" / point, sweep=copy, sweep_file=tmp_path / "real.toml", point=point,
                    healthy=sweep_dir / "runs" / point)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    record = _stub(bin_dir)
    monkeypatch.setenv("PATH", f"{bin_dir}:{__import__('os').environ['PATH']}")
    for k, v in case.env.items():
        monkeypatch.setenv(k, _fill(v, subs))
    monkeypatch.chdir(t)
    argv = [_fill(a, subs) for a in case.argv]
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:   # argparse
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    assert code == case.code, (out, err)
    assert not record.exists(), f"YADE was started: {record.read_text()}"
    needles = [_fill(n, subs) for n in case.needles]
    if case.code == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1, err
        line = lines[0]
        assert line.startswith("rockfrag") and "error:" in line, line
    else:   # a run refused among others: the one line that says so, on either stream
        hits = [ln for ln in (out + err).splitlines() if all(n in ln for n in needles)]
        assert len(hits) >= 1, out + err
        line = hits[0]
    for n in needles:
        assert n in line, (n, line)
    if case.id.startswith("sweep-") and case.damage is not None:   # the refused run stays as it was, marked invalid
        m = json.loads((subs["sweep"] / "sweep.json").read_text())
        assert m["counts"] == {"invalid": 1}, m["counts"]


def test_the_stub_sees_a_yade_start(tmp_path, monkeypatch, capsys):
    """The corpus's proof works: a valid run under the stub starts it (and fails, exit 1)."""
    record = _stub(tmp_path)
    monkeypatch.setenv("PATH", f"{tmp_path}:{__import__('os').environ['PATH']}")
    code = main(["run", "drop-weight", "--lithology", "limestone", "--particle-size", "0.02", "--velocity", "2",
                 "--out", str(tmp_path / "o"), "--quiet", "--no-figures"])
    assert code == 1 and record.exists()
    assert "failed" in capsys.readouterr().out


def test_the_corpus_is_large_enough():
    assert len(CASES) >= 60 and len({c.id for c in CASES}) == len(CASES)
