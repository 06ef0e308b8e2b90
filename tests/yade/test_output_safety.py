"""Nothing of the user's is ever deleted or replaced: a run goes only where the project made its
directory, and a write replaces only a regular file.

* ``rockfrag run --out`` into a user's directory (files and folders of their own) refuses and
  leaves every one of them as it was, with and without ``--force``;
* a FIFO or a device-like node given to every option that writes a file (``--out`` of each
  command, ``--export-yade-batch``, ``render --out``, the files ``render`` writes by default) is
  refused and left as it was (same inode, same type; our own nodes in a temporary directory,
  never anything of /dev);
* re-running into our own run that did not complete replaces our files only; a completed run is
  kept (skipped, byte for byte) unless ``--force`` (real YADE runs);
* a run directory given or found through a symbolic link is analysed, a link to nothing below a
  given directory is warned about, never skipped in silence.
"""
from __future__ import annotations

import json
import os
import stat

import pytest

import corpus_support as cs
from workflows.cli import main


def _user_dir(root):
    """A user's directory: files and folders of their own, one named like a file of ours."""
    user = root / "my_project"
    (user / "data" / "raw").mkdir(parents=True)
    (user / "figures").mkdir()
    (user / "vtk").mkdir()
    (user / "data" / "raw" / "blocks.csv").write_text("volume_m3\n0.5\n")
    (user / "figures" / "sketch.png").write_bytes(b"\x89PNG a user's picture")
    (user / "vtk" / "my_series.pvd").write_text("<VTKFile/>\n")
    (user / "notes.txt").write_text("my notes\n")
    (user / "log.txt").write_text("my own log\n")
    return user


@pytest.mark.parametrize("force", [False, True], ids=["plain", "force"])
def test_run_out_into_a_users_directory_leaves_everything_untouched(force, tmp_path, monkeypatch, capsys):
    user = _user_dir(tmp_path)
    record = cs.stub_yade(tmp_path)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    before = cs.snapshot(user)
    code = main(["run", "rockfall", "--lithology", "limestone", "--block-size", "1", "--height", "2", "--quiet",
                 "--out", str(user)] + (["--force"] if force else []))
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "is not a run directory of rockfrag" in err and "'data'" in err and "'notes.txt'" in err
    assert cs.snapshot(user) == before
    assert not record.exists()


# --------------------------------------------------------------------------- FIFOs and devices
#: every option that writes a file: (id, argv, the path under the case's directory that is made a FIFO or device)
WRITERS = [
    ("run-out", ["run", "rockfall", "--lithology", "limestone", "--block-size", "1", "--height", "2", "--quiet",
                 "--out", "{t}/o"], "o/params.json"),
    ("run-out-run-json", ["run", "drop-weight", "--lithology", "limestone", "--particle-size", "0.02", "--velocity",
                          "2", "--quiet", "--out", "{t}/o"], "o/run.json"),
    ("sweep-out", ["sweep", "{t}/sw.toml", "--out", "{t}/s", "--no-progress"], "s/sweep.json"),
    ("sweep-export-yade-batch", ["sweep", "{t}/sw.toml", "--out", "{t}/s", "--export-yade-batch", "{t}/table.txt"],
     "table.txt"),
    ("sweep-export-driver", ["sweep", "{t}/sw.toml", "--out", "{t}/s", "--export-yade-batch", "{t}/exp/table.txt"],
     "exp/rockfrag_yade_batch.py"),
    ("study-out", ["study", "--out", "{t}/st", "--no-progress"], "st/report.md"),
    ("analyze-out", ["analyze", "{t}/runs", "--out", "{t}/a"], "a/breakage.csv"),
    ("render-out-animation", ["render", "{t}/runs", "--out", "{t}/anim.gif"], "anim.gif"),
    ("render-out-frame", ["render", "{t}/runs", "--time", "0.001", "--out", "{t}/frame.png"], "frame.png"),
    ("render-default-animation", ["render", "{t}/runs"], "runs/figures/impact.gif"),
    ("render-default-pictures", ["render", "{t}/runs", "--pictures"], "runs/figures/initial.png"),
    ("calibrate-out", ["calibrate", "--lithology", "limestone", "--out", "{t}/c"], "c/trials.csv"),
    ("validate-out", ["validate", "--event", "lluca", "--out", "{t}/v"], "v/validation.csv"),
    ("calibrate-field-out", ["calibrate-field", "--event", "lluca", "--out", "{t}/cf"], "cf/field_fit.json"),
    ("accuracy-out", ["accuracy", "--quick", "--out", "{t}/ac"], "ac/accuracy.csv"),
    ("stability-out", ["stability", "--quick", "--out", "{t}/sb"], "sb/stability.csv"),
]


@pytest.mark.parametrize("node", ["fifo", "device"])
@pytest.mark.parametrize("case_id, argv, target", WRITERS, ids=[w[0] for w in WRITERS])
def test_no_write_replaces_a_fifo_or_a_device(case_id, argv, target, node, tmp_path, monkeypatch, capsys):
    t = tmp_path / "case"
    (t / "runs" / "figures").mkdir(parents=True)
    (t / "sw.toml").write_text('[sweep]\nscene = "rockfall"\nlithologies = ["limestone"]\n[grid]\n'
                               'block_size_m = [0.5]\nheight_m = [2.0]\n')
    path = t / target
    path.parent.mkdir(parents=True, exist_ok=True)
    if node == "fifo":
        os.mkfifo(path)
        kind = "FIFO"
    else:
        kind = cs.device_like(path)
    st0 = os.lstat(path)
    record = cs.stub_yade(tmp_path)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    monkeypatch.setenv("ROCKFRAG_BED_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(t)
    code = main([a.replace("{t}", str(t)) for a in argv])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert path.name in lines[0] and kind in lines[0], lines[0]
    st1 = os.lstat(path)
    assert (st1.st_ino, st1.st_mode, st1.st_rdev) == (st0.st_ino, st0.st_mode, st0.st_rdev)
    assert stat.S_ISFIFO(st1.st_mode) if node == "fifo" else not stat.S_ISREG(st1.st_mode)
    assert not record.exists()


# --------------------------------------------------------------------------- our own runs (real YADE)
@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    return cs.make_real_sweep(tmp_path_factory.mktemp("safety"))


def _files(run_dir):
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in run_dir.iterdir() if p.is_file()}


@pytest.mark.slow
def test_a_rerun_replaces_only_our_files_and_a_completed_run_is_kept_unless_forced(tmp_path, real_run, capsys):
    sweep_file, sweep_dir, point = real_run
    run = tmp_path / "run"
    argv = cs.REAL_RUN + ["--out", str(run)]
    assert main(argv) == 0
    first = _files(run)
    assert json.loads((run / "run.json").read_text())["status"] == "completed"
    # kept: the same inputs again is skipped, byte for byte
    assert main(argv) == 0 and "skipped" in capsys.readouterr().out
    assert _files(run) == first
    # our run that did not complete (marked interrupted), with a user's file beside it: re-run, ours replaced
    info = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**info, "status": "interrupted"}))
    (run / "my_notes.txt").write_text("kept\n")
    (run / "log.crash-1.txt").write_text("an old crash log of ours\n")
    assert main(argv) == 0
    again = _files(run)
    assert again["my_notes.txt"][1] == b"kept\n"
    assert "log.crash-1.txt" not in again   # ours, from the attempt before: removed
    assert again["fragments.csv"][1] == first["fragments.csv"][1] and again["run.json"][0] > first["run.json"][0]
    # a completed run with other inputs: refused without --force, replaced with it
    other = [a if a != "10" else "8" for a in argv]
    assert main(other) == 2 and "holds a completed run with different inputs" in capsys.readouterr().err
    assert _files(run)["fragments.csv"] == again["fragments.csv"]
    assert main(other + ["--force"]) == 0
    assert json.loads((run / "run.json").read_text())["spec"]["height_m"] == 8.0
    assert (run / "my_notes.txt").read_text() == "kept\n"


def test_a_run_through_a_link_is_analysed_and_a_broken_link_is_said(tmp_path, real_run, capsys):
    sweep_file, sweep_dir, point = real_run
    healthy = sweep_dir / "runs" / point
    link = tmp_path / "linked_run"
    link.symlink_to(healthy, target_is_directory=True)
    assert main(["analyze", str(link), "--out", str(tmp_path / "a"), "--n-boot", "0", "--no-figures"]) == 0
    assert "analysed 1 run(s)" in capsys.readouterr().out
    parent = tmp_path / "parent"
    parent.mkdir()
    (parent / "run_link").symlink_to(healthy, target_is_directory=True)
    (parent / "gone").symlink_to(tmp_path / "nowhere")
    (parent / "loop").symlink_to(parent, target_is_directory=True)   # a loop back up: searched once
    assert main(["analyze", str(parent), "--out", str(tmp_path / "b"), "--n-boot", "0", "--no-figures"]) == 0
    out, err = capsys.readouterr()
    assert "analysed 1 run(s)" in out
    assert "not followed:" in err and "gone is a symbolic link to nothing" in err
