"""Sweep files: parsing, validation with line and key at fault, run naming, resume bookkeeping.

No YADE here: these are the parts of the sweep machinery that run before (or
after) any YADE process. Run directories are written by hand in the exact
shape of the run-directory contract to exercise the resume rules.
"""
from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from analysis_fixtures import seal_run
from workflows.sweep import state as st
from workflows.sweep.sweepfile import SweepFileError, load_sweep, parse_sweep
from workflows.core.toml_locate import format_path, key_lines, locate

REPO = Path(__file__).resolve().parents[2]

GOOD = textwrap.dedent("""\
    # a small rockfall sweep
    [sweep]
    name = "t"
    scene = "rockfall"
    lithologies = ["limestone", "hs_sandstone"]
    timeout_s = 120

    [grid]
    block_size_m = [0.25, 0.5]
    height_m = [
        2.0,
        10.0,
        25.0,
    ]

    [replicates]
    seeds = [1, 2]
    """)


def _err(text, **kw) -> SweepFileError:
    with pytest.raises(SweepFileError) as ei:
        parse_sweep(text, path="s.toml", **kw)
    return ei.value


def _line_of(text, needle) -> int:
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    raise AssertionError(needle)


# ----------------------------------------------------------------------------- locator


def test_key_lines_tables_dotted_inline_and_arrays_of_tables():
    text = textwrap.dedent("""\
        top = 1
        [a]
        x = [1,
             2]
        y.z = "s # not a comment"
        [[o]]
        m = { k = 1, "q r" = { n = 2 } }
        [[o]]
        t = 3
        [o.sub]
        u = 4
        """)
    lines = key_lines(text)
    assert lines[("top",)] == 1
    assert lines[("a",)] == 2
    assert lines[("a", "x")] == 3
    assert lines[("a", "y", "z")] == 5
    assert lines[("o", 0)] == 6
    assert lines[("o", 0, "m")] == 7
    assert lines[("o", 0, "m", "k")] == 7
    assert lines[("o", 0, "m", "q r", "n")] == 7
    assert lines[("o", 1, "t")] == 9
    assert lines[("o", 1, "sub", "u")] == 11
    assert locate(text, ("a", "x", 1)) == 3  # element of a multi-line array -> its key's line
    assert format_path(("o", 1, "m", "k")) == "o[1].m.k"


# ----------------------------------------------------------------------------- good files


def test_good_file_points_names_and_hash():
    sw = parse_sweep(GOOD, path="t.toml")
    pts = sw.points()
    assert len(pts) == 2 * 2 * 3 * 2
    names = [p.name for p in pts]
    assert len(set(names)) == len(names)
    first = pts[0]
    assert re.fullmatch(r"rockfall_limestone_D0\.25_h2_s1_[0-9a-f]{8}", first.name), first.name
    assert all(p.timeout_s == 120.0 for p in pts)
    # deterministic: the same file gives the same names
    assert [p.name for p in parse_sweep(GOOD, path="t.toml").points()] == names
    # the hash covers the parameters, not the grid position: a one-point sweep agrees
    one = GOOD.replace("lithologies = [\"limestone\", \"hs_sandstone\"]", "lithologies = [\"limestone\"]")
    one = one.replace("block_size_m = [0.25, 0.5]", "block_size_m = [0.25]")
    assert parse_sweep(one, path="t.toml").points()[0].name == first.name


def test_changed_fidelity_changes_the_hash_and_timeout_does_not():
    from workflows.sweep.sweepfile import spec_fields

    base = parse_sweep(GOOD, path="t.toml").points()[0]
    reserved = {"lithology", "seed", "block_size_m", "height_m"}
    spec = base.make_spec()
    # pick a numeric fidelity field of the spec and change it a little
    numeric = [f for f in spec_fields("rockfall") if f not in reserved
               and isinstance(getattr(spec, f), float) and getattr(spec, f) > 0]
    assert numeric, "RockfallSpec has no positive float fidelity field"
    fname = numeric[0]
    val = getattr(spec, fname) * 1.01
    changed = parse_sweep(GOOD + f"\n[fidelity]\n{fname} = {val!r}\n", path="t.toml").points()[0]
    assert changed.name.rsplit("_", 1)[0] == base.name.rsplit("_", 1)[0]
    assert changed.params_hash != base.params_hash
    slower = parse_sweep(GOOD.replace("timeout_s = 120", "timeout_s = 999"), path="t.toml").points()[0]
    assert slower.name == base.name


def test_count_and_first_seed_and_override():
    text = GOOD.replace("seeds = [1, 2]", "count = 3\nfirst_seed = 5") + textwrap.dedent("""\

        [[override]]
        match = { lithology = "limestone", height_m = 25, seed = 6 }
        timeout_s = 1
        """)
    sw = parse_sweep(text, path="t.toml")
    assert sw.seeds == [5, 6, 7]
    hit = [p for p in sw.points() if p.timeout_s == 1.0]
    assert len(hit) == 2  # two block sizes
    assert all(p.lithology == "limestone" and p.axes["height_m"] == 25.0 and p.seed == 6 for p in hit)


def test_drop_weight_sweep_and_shipped_sweep_files():
    text = textwrap.dedent("""\
        [sweep]
        scene = "drop-weight"
        lithologies = ["limestone"]
        [grid]
        particle_size_m = [0.02]
        velocity_m_per_s = [1.0, 2.5]
        """)
    pts = parse_sweep(text, path="dw.toml").points()
    assert [p.seed for p in pts] == [1, 1]
    assert re.fullmatch(r"dropweight_limestone_d0\.02_v2\.5_s1_[0-9a-f]{8}", pts[1].name)
    shipped = sorted((REPO / "data" / "sweeps").glob("*.toml"))
    assert {p.stem for p in shipped} >= {"quick", "paper"}
    for f in shipped:
        assert load_sweep(f).points(), f
    paper = load_sweep(REPO / "data" / "sweeps" / "paper.toml")
    assert paper.grid["block_size_m"] == [0.5, 1.0, 2.0, 4.0]
    assert len(paper.grid["height_m"]) == 8 and len(paper.lithologies) == 3


# ----------------------------------------------------------------------------- bad files


def test_toml_syntax_error_gives_line():
    text = GOOD.replace('scene = "rockfall"', 'scene = rockfall')
    e = _err(text)
    assert e.line == _line_of(text, "scene = rockfall")
    assert f"s.toml:{e.line}:" in str(e)


@pytest.mark.parametrize("mutate, key, needle", [
    (lambda t: t + "\n[grdi]\nx = 1\n", "grdi", "[grdi]"),
    (lambda t: t.replace("block_size_m =", "block_size =", 1), "grid.block_size", "block_size ="),
    (lambda t: t.replace('"hs_sandstone"]', '"granite"]'), "sweep.lithologies[1]", "lithologies ="),
    (lambda t: t.replace("    10.0,", "    -10.0,"), "grid.height_m[1]", "height_m = ["),
    (lambda t: t.replace("[0.25, 0.5]", "[0.25, 0.25]"), "grid.block_size_m", "block_size_m ="),
    (lambda t: t.replace("[0.25, 0.5]", '["big"]'), "grid.block_size_m[0]", "block_size_m ="),
    (lambda t: t.replace("seeds = [1, 2]", "seeds = [1, 1]"), "replicates.seeds", "seeds ="),
    (lambda t: t.replace("seeds = [1, 2]", "seeds = [1, 2]\ncount = 2"), "replicates.seeds", "seeds ="),
    (lambda t: t.replace("timeout_s = 120", "timeout_s = -3"), "sweep.timeout_s", "timeout_s ="),
    (lambda t: t.replace('scene = "rockfall"', 'scene = "avalanche"'), "sweep.scene", "scene ="),
    (lambda t: t + '\n[[override]]\nmatch = { height_m = 7.0 }\ntimeout_s = 1\n',
     "override[0].match.height_m", "match ="),
    (lambda t: t + '\n[[override]]\nmatch = { lithology = "limestone" }\n', "override[0]", "[[override]]"),
    (lambda t: t + '\n[fidelity]\nheight_m = 3.0\n', "fidelity.height_m", "height_m = 3.0"),
    (lambda t: t + '\n[fidelity]\nno_such_setting = 3.0\n', "fidelity.no_such_setting", "no_such_setting"),
])
def test_bad_file_names_line_and_key(mutate, key, needle):
    text = mutate(GOOD)
    e = _err(text)
    assert e.key == key, str(e)
    assert e.line == _line_of(text, needle), str(e)
    assert str(e).startswith(f"s.toml:{e.line}: key {key!r}:")


def test_drop_weight_grid_refuses_rockfall_axis():
    text = textwrap.dedent("""\
        [sweep]
        scene = "drop-weight"
        lithologies = ["limestone"]
        [grid]
        particle_size_m = [0.02]
        velocity_m_per_s = [2.0]
        height_m = [1.0]
        """)
    e = _err(text)
    assert e.key == "grid.height_m" and e.line == 7


def test_spec_validation_error_is_blamed_on_the_sweep_key():
    """A value the spec itself refuses (spec.validate) points at the key that gave it."""
    from workflows.sweep.sweepfile import spec_fields

    spec = parse_sweep(GOOD, path="t.toml").points()[0].make_spec()
    reserved = {"lithology", "seed", "block_size_m", "height_m"}
    numeric = [f for f in spec_fields("rockfall") if f not in reserved
               and isinstance(getattr(spec, f), float) and getattr(spec, f) > 0]
    fname = numeric[0]
    text = GOOD + f"\n[fidelity]\n{fname} = -1.0\n"
    e = _err(text)
    assert e.key == f"fidelity.{fname}", str(e)
    assert e.line == _line_of(text, f"{fname} = -1.0")


def test_cli_refuses_bad_file_with_line_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace("    10.0,", "    nan,"))
    proc = subprocess.run([sys.executable, "-m", "workflows.cli", "sweep", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2
    assert f"bad.toml:{_line_of(bad.read_text(), 'height_m = [')}: key 'grid.height_m[1]'" in proc.stderr
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- resume bookkeeping


def _fake_run(run_dir: Path, status: str, outputs=True):
    """A run directory in the run-directory layout (written by hand; no YADE involved)."""
    run_dir.mkdir(parents=True)
    (run_dir / "run.json").write_text(json.dumps({"status": status, "exit_code": 0 if status == "completed" else 1,
                                                  "wall_s": 1.5, "message": "boom" if status == "failed" else ""}))
    if outputs:
        (run_dir / "params.json").write_text("{}")
        (run_dir / "energy.csv").write_text("t_s,ek_rock_j\n0,1\n")
        (run_dir / "fragments.csv").write_text("id,parent_id,generation,volume_m3,mass_kg,d_eq_m\n1,-1,0,1e-3,2.7,0.12\n")
        seal_run(run_dir)


def test_point_states(tmp_path):
    sd = tmp_path
    R = st.runs_dir(sd)
    assert st.point_state(sd, "nothing") == (st.MISSING, "")
    _fake_run(R / "ok", "completed")
    assert st.point_state(sd, "ok")[0] == st.COMPLETED
    _fake_run(R / "noout", "completed", outputs=False)
    assert st.point_state(sd, "noout") == (st.INVALID, "params.json: missing")
    _fake_run(R / "empty", "completed")
    (R / "empty" / "fragments.csv").write_text("id,parent_id,generation,volume_m3,mass_kg,d_eq_m\n")
    assert st.point_state(sd, "empty") == (st.INVALID, "fragments.csv: header only; completed.json records 1 data rows")
    seal_run(R / "empty")
    assert st.point_state(sd, "empty") == (st.INVALID, "fragments.csv: no body, and there are no fines")
    # ... unless the block was ground entirely to fines: valid
    (R / "empty" / "fines.csv").write_text("event,time_s,parent_id,class_upper_m,mass_kg\n0,0.005,1,0.2,2.7\n")
    seal_run(R / "empty")
    assert st.point_state(sd, "empty")[0] == st.COMPLETED
    _fake_run(R / "bad", "failed")
    assert st.point_state(sd, "bad") == (st.FAILED, "boom")
    _fake_run(R / "dead", "running", outputs=False)
    assert st.point_state(sd, "dead")[0] == st.INTERRUPTED
    # a lock held by a live process -> running; released without removal -> interrupted
    lock = st.PointLock(sd, "dead")
    assert lock.acquire()
    assert st.point_state(sd, "dead")[0] == st.RUNNING
    assert not st.PointLock(sd, "dead").acquire(patience_s=0.1)
    lock.release(remove=False)
    assert st.point_state(sd, "dead")[0] == st.INTERRUPTED
    # a stale lock beside a failed run.json: the sweep was stopped during the run -> interrupted
    lock = st.PointLock(sd, "bad")
    assert lock.acquire()
    lock.release(remove=False)
    assert st.point_state(sd, "bad")[0] == st.INTERRUPTED
    # a lock released normally is removed and the run's own status rules again
    lock = st.PointLock(sd, "bad")
    assert lock.acquire()
    lock.release(remove=True)
    assert st.point_state(sd, "bad")[0] == st.FAILED
    # run.json unreadable (torn) with files present -> interrupted
    (R / "torn").mkdir()
    (R / "torn" / "log.txt").write_text("x")
    assert st.point_state(sd, "torn")[0] == st.INTERRUPTED


def test_lock_held_by_another_process_is_seen_and_dies_with_it(tmp_path):
    code = ("import sys,time; from workflows.sweep.state import PointLock; "
            "l=PointLock(sys.argv[1],'p'); assert l.acquire(); print('ok',flush=True); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ok"
        assert st.lock_state(tmp_path, "p") == "held"
    finally:
        proc.kill()
        proc.wait()
    assert st.lock_state(tmp_path, "p") == "stale"


def test_orphan_processes_found_by_working_directory(tmp_path):
    d = tmp_path / "runs" / "x"
    d.mkdir(parents=True)
    proc = subprocess.Popen(["sleep", "60"], cwd=d, start_new_session=True)
    try:
        assert proc.pid in st.processes_in(d)
        st.kill_processes([proc.pid])
        assert proc.wait(timeout=5) == -9
    finally:
        if proc.poll() is None:
            proc.kill()


def test_plan_and_manifest(tmp_path):
    from workflows.sweep.driver import plan

    sw = parse_sweep(GOOD, path="t.toml")
    pts = sw.points()
    R = st.runs_dir(tmp_path)
    _fake_run(R / pts[0].name, "completed")
    _fake_run(R / pts[1].name, "failed")
    _fake_run(R / pts[2].name, "running", outputs=False)
    todo, rows, states = plan(sw, tmp_path)
    assert pts[0] not in todo and pts[1] not in todo and pts[2] in todo
    assert len(todo) == len(pts) - 2
    todo2, _, _ = plan(sw, tmp_path, retry_failed=True)
    assert pts[1] in todo2 and len(todo2) == len(pts) - 1
    st.write_manifest(tmp_path, sw, rows)
    m = json.loads((tmp_path / "sweep.json").read_text())
    assert m["n_points"] == len(pts)
    assert m["counts"] == {"completed": 1, "failed": 1, "interrupted": 1, "missing": len(pts) - 3}
    with open(tmp_path / "points.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [r["name"] for r in table] == [p.name for p in pts]
    assert table[0]["status"] == "completed" and table[0]["wall_s"] == "1.5"
    assert table[0]["run_dir"] == f"runs/{pts[0].name}"
    assert not any(n.startswith(".") for n in os.listdir(tmp_path) if n not in (".sweep",))
