"""The corpus of bad inputs: each gives one line naming the option, the value or the file (and line,
row or field), the expected exit code (2: bad input), no traceback, no YADE started, and nothing
changed outside the output directory.

Every case runs ``rockfrag`` (``workflows.cli.main``) in this process with a stub ``yade`` first on
PATH: the stub only records that it was started (and fails), which proves that a refusal came before
YADE. A snapshot of the case's whole temporary tree (its inputs, the user's folders, the damaged
run) before and after proves that nothing outside the output directory changed; cases that point
at a user's directory ask that nothing changed at all. The fault cases damage the outputs or inputs
of one real run (a small breaking rockfall, run once with real YADE for the module). The full-disk
cases run the command in a private mount namespace with a full tmpfs; the signal cases start real
YADE and stop the command with SIGTERM or SIGHUP (tests/yade/corpus_support.py has the machinery).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import corpus_support as cs
from corpus_cases import KINDS, NEW_CASES
from corpus_cases_base import BASE_CASES
from corpus_inputs import RUN1, SWEEP_OK, write_inputs
from workflows.cli import main

#: every in-process case (tests/yade/corpus_cases.py: the kinds of issue 29; corpus_cases_base.py: the older ones)
CASES = NEW_CASES + BASE_CASES


@pytest.fixture(scope="module")
def real_sweep(tmp_path_factory):
    return cs.make_real_sweep(tmp_path_factory.mktemp("real"))


def _fill(x: str, subs: dict) -> str:
    for k, v in subs.items():
        x = x.replace("{" + k + "}", str(v))
    return x


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gives_one_line_naming_it(case, tmp_path, monkeypatch, capsys, request):
    t = tmp_path / "case"
    t.mkdir()
    write_inputs(t)
    subs = {"t": t}
    if case.damage is not None:
        sweep_file, sweep_dir, point = request.getfixturevalue("real_sweep")
        copy = tmp_path / "sweep"
        shutil.copytree(sweep_dir, copy, symlinks=True)
        shutil.copy(sweep_file, tmp_path / "real.toml")
        case.damage(copy / "runs" / point)
        subs.update(run=copy / "runs" / point, sweep=copy, sweep_file=tmp_path / "real.toml", point=point,
                    healthy=sweep_dir / "runs" / point)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    record = cs.stub_yade(bin_dir)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("ROCKFRAG_BED_CACHE", str(tmp_path / "cache"))
    for k, v in case.env.items():
        monkeypatch.setenv(k, _fill(v, subs))
    monkeypatch.chdir(t / case.cwd)
    argv = [_fill(a, subs) for a in case.argv]
    out_path = cs.out_of(argv)
    before = cs.snapshot(tmp_path)
    capsys.readouterr()
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    assert code == case.code, (out, err)
    assert not record.exists(), f"YADE was started: {record.read_text()}"
    allowed = [] if case.untouched or out_path is None else [os.path.join(t, case.cwd, out_path)]
    allowed.append(str(tmp_path / "home"))   # the libraries' own caches (matplotlib's config), not ours
    changed = cs.changed_outside(before, cs.snapshot(tmp_path), allowed)
    assert not changed, f"changed outside the output directory: {changed[:5]}"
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


# --------------------------------------------------------------------------- the full disk
REFERENCE = "specific_energy_j_per_kg,trials,breaks,particle_size_m\n10,10,1,0.05\n20,10,3,0.05\n40,10,6,0.05\n80,10,9,0.05\n"
#: (id, argv; {full}: the full file system, {t}: the case's directory; {healthy}: the real run), the words
FULL_DISK = [
    ("run-out-on-a-full-disk", RUN1[:4] + ["--block-size", "1", "--height", "2", "--quiet", "--out", "{full}/o"],
     ["run.json", "No space left on device"]),
    ("bed-cache-on-a-full-disk", RUN1[:4] + ["--block-size", "1", "--height", "2", "--quiet", "--no-figures",
                                             "--out", "{t}/o", "--bed-cache", "{full}/cache"],
     ["cache/", ".tmp-", "No space left on device"]),
    ("analyze-out-on-a-full-disk", ["analyze", "{healthy}", "--out", "{full}/a", "--n-boot", "0", "--no-figures"],
     ["breakage.csv", "No space left on device"]),
    ("calibrate-out-on-a-full-disk", ["calibrate", "--lithology", "limestone", "--no-campaign", "--reference",
                                      "{t}/ref.csv", "--out", "{full}/c"], ["No space left on device"]),
    ("sweep-out-on-a-full-disk", ["sweep", "{t}/sw_ok.toml", "--out", "{full}/s", "--no-progress"],
     ["No space left on device", "{full}/s"]),
]


@pytest.mark.parametrize("case_id, argv, needles", FULL_DISK, ids=[c[0] for c in FULL_DISK])
def test_a_full_disk_gives_one_line_and_leaves_no_temporary_file(case_id, argv, needles, tmp_path, real_sweep):
    t = tmp_path / "case"
    (t / "full").mkdir(parents=True)
    (t / "sw_ok.toml").write_text(SWEEP_OK)
    (t / "ref.csv").write_text(REFERENCE)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    record = cs.stub_yade(bin_dir)
    subs = {"full": t / "full", "t": t, "healthy": real_sweep[1] / "runs" / real_sweep[2]}
    argv = [_fill(a, subs) for a in argv]
    probe = tmp_path / "full-listing.txt"
    env = dict(os.environ, PATH=f"{bin_dir}:{os.environ['PATH']}", HOME=str(tmp_path / "home"),
               ROCKFRAG_BED_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(cs.REPO))
    before = cs.snapshot(t)
    proc = subprocess.run(cs.full_disk_command(t / "full", argv, probe), cwd=t, env=env, capture_output=True,
                          text=True, timeout=300)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    if not cs.can_mount():   # the file-size limit's error, not ENOSPC
        needles = [n for n in needles if n != "No space left on device"] + ["File too large"]
    for n in needles:
        assert _fill(n, subs) in lines[0], lines[0]
    assert not record.exists()
    listing = probe.read_text().split() if probe.exists() else [str(p) for p in (t / "full").rglob("*")]
    assert not [p for p in listing if ".tmp" in p], listing   # no temporary file or folder left on the full disk
    allowed = [os.path.join(t, "full")] + ([str(t / "o")] if "{t}/o" in " ".join(argv) or (t / "o").exists() else [])
    assert not cs.changed_outside(before, cs.snapshot(t), allowed)


# --------------------------------------------------------------------------- signals
SLOW = ["--set", "bed_size_ratio=4.0", "--set", "bed_extent_factor=4.0", "--set", "bed_depth_factor=0.5", "--set", "bed_base_depth_factor=0",
        "--set", "max_time_s=0.2", "--set", 'end_criterion="max_time"', "--set", "vtk_frames=0"]
SLOW_SWEEP = SWEEP_OK.replace("[0.5]", "[0.2]") + ("[fidelity]\nbed_size_ratio = 4.0\nbed_extent_factor = 4.0\n"
                                                    "bed_depth_factor = 0.5\nbed_base_depth_factor = 0.0\nmax_time_s = 0.2\nend_criterion = \"max_time\"\nvtk_frames = 0\n")
SIGNALS = [("run-SIGTERM", "run", signal.SIGTERM), ("run-SIGHUP", "run", signal.SIGHUP),
           ("sweep-SIGTERM", "sweep", signal.SIGTERM), ("sweep-SIGHUP", "sweep", signal.SIGHUP)]


def _engines_in(root: Path) -> list:
    """Live processes whose working directory is under ``root`` (YADE runs in its run directory)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                cwd = os.readlink(f"/proc/{entry}/cwd")
                with open(f"/proc/{entry}/stat") as fh:
                    zombie = fh.read().rsplit(")", 1)[1].split()[0] == "Z"
            except OSError:
                continue
            if cwd.startswith(str(root)) and not zombie:
                found.append(int(entry))
    return found


@pytest.mark.parametrize("case_id, command, sig", SIGNALS, ids=[c[0] for c in SIGNALS])
def test_a_signal_stops_the_command_and_its_engine(case_id, command, sig, tmp_path):
    """SIGTERM / SIGHUP while real YADE runs: one line, exit 128 + the signal, no YADE left, run.json
    not "running" (the run is "interrupted")."""
    (tmp_path / "slow.toml").write_text(SLOW_SWEEP)
    runs = tmp_path / "o"
    argv = (["run", "rockfall", "--lithology", "limestone", "--block-size", "0.2", "--height", "2", "--no-figures",
             "--out", str(runs)] + SLOW) if command == "run" else \
        ["sweep", str(tmp_path / "slow.toml"), "--out", str(runs), "--no-progress", "--no-figures", "--workers", "1"]
    env = dict(os.environ, PYTHONPATH=str(cs.REPO), ROCKFRAG_BED_CACHE=str(tmp_path / "cache"))
    proc = subprocess.Popen([sys.executable, "-m", "workflows.cli", *argv], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:   # YADE has started its steps: a progress line is in the log
            logs = list(runs.rglob("log.txt")) if runs.exists() else []
            if any("rockfrag-progress: step=" in p.read_text(errors="replace") for p in logs):
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        else:
            pytest.fail("YADE never started its steps")
        assert _engines_in(runs), "no YADE runs in the run directory"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[rockfall]")
             and "it/s" not in ln and not ln.startswith("sweep ")]
    assert proc.returncode == 128 + sig, err
    assert len(lines) == 1 and f"stopped by {signal.Signals(sig).name}" in lines[0] and "Traceback" not in err, err
    time.sleep(0.5)
    assert not _engines_in(runs), "a YADE process was left running"
    for rj in runs.rglob("run.json"):
        assert json.loads(rj.read_text())["status"] == "interrupted", rj.read_text()
    assert list(runs.rglob("run.json"))


# --------------------------------------------------------------------------- the corpus itself
def test_the_stub_sees_a_yade_start(tmp_path, monkeypatch, capsys):
    """The corpus's proof works: a valid run under the stub starts it (and fails, exit 1)."""
    record = cs.stub_yade(tmp_path)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    code = main(["run", "drop-weight", "--lithology", "limestone", "--particle-size", "0.02", "--velocity", "2",
                 "--out", str(tmp_path / "o"), "--quiet", "--no-figures"])
    assert code == 1 and record.exists()
    assert "failed" in capsys.readouterr().out


def test_the_snapshot_sees_a_change(tmp_path):
    """The proof that nothing changed works: a file written, one removed, a FIFO made are all seen."""
    (tmp_path / "a").write_text("a")
    (tmp_path / "b").write_text("b")
    before = cs.snapshot(tmp_path)
    (tmp_path / "a").write_text("A")
    (tmp_path / "b").unlink()
    os.mkfifo(tmp_path / "c")
    assert len(cs.changed_outside(before, cs.snapshot(tmp_path), [])) == 3
    assert cs.changed_outside(before, cs.snapshot(tmp_path), [tmp_path]) == []


def test_the_corpus_is_large_enough():
    n = len(CASES) + len(FULL_DISK) + len(SIGNALS)
    assert n >= 200 and len({c.id for c in CASES}) == len(CASES), n
    assert {c.kind for c in CASES} | {"full-disk", "signal"} == set(KINDS)
