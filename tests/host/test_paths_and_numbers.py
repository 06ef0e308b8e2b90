"""The guards under every command: numbers read strictly, what stands at a path, writes that
replace only regular files, the run directories a run may go into, the bounds of counts.

(Through the commands, with real YADE: tests/yade/test_error_corpus.py, test_output_safety.py.)
"""
import json
import math
import os
import socket

import pytest

from workflows.core import atomic_io, nodes, numbers
from workflows.core.outpaths import usable_dir, usable_file
from workflows.run import outdir, rundir
from workflows.scene import bounds


@pytest.mark.parametrize("text, value", [("0.5", 0.5), ("-3", -3.0), (".5e-3", 5e-4), ("+2.", 2.0), (" 7 ", 7.0),
                                         ("1E3", 1000.0)])
def test_decimal_forms_are_read(text, value):
    assert numbers.parse_float(text, "--x") == value


@pytest.mark.parametrize("text", ["0_5", "١", "０.５", "0x10", "1,5", "", "5 m", "½", "1e", "e3"])
def test_other_forms_are_refused_naming_the_option(text):
    with pytest.raises(ValueError, match="--x must be a decimal number"):
        numbers.parse_float(text, "--x")


@pytest.mark.parametrize("text", ["inf", "-Infinity", "nan", "1e400"])
def test_values_that_are_not_finite_are_refused(text):
    with pytest.raises(ValueError, match="--x must be a finite number"):
        numbers.parse_float(text, "--x")
    assert not math.isfinite(numbers.parse_float(text, "--x", finite=False))


def test_integers_are_ascii_digits_and_short():
    assert numbers.parse_int("-12", "--n") == -12 and numbers.parse_int(7, "--n") == 7
    for text in ("1_000", "١٢", "1e3", "1.0", "0b11", "inf"):
        with pytest.raises(ValueError, match="--n must be an integer"):
            numbers.parse_int(text, "--n")
    with pytest.raises(ValueError, match="at most 30 digits, got one of 400"):
        numbers.parse_int("9" * 400, "--n")


def test_counts_are_bounded_with_their_reason():
    assert bounds.check_count("trials", 15, "--trials") == 15
    with pytest.raises(ValueError, match=r"--trials must be >= 1 and <= 1,000 \(drop-weight trials"):
        bounds.check_count("trials", 10 ** 9, "--trials")
    with pytest.raises(ValueError, match="an integer of 401 digits"):
        bounds.check_count("seed", 10 ** 400)
    with pytest.raises(ValueError, match="must be an integer, got inf"):
        bounds.check_count("seed", float("inf"))
    assert all(b.why for b in bounds.COUNTS.values())


def _specials(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(tmp_path / "sock"))
    s.close()
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "to_fifo").symlink_to(tmp_path / "fifo")
    (tmp_path / "to_file").symlink_to(tmp_path / "file")


def test_what_stands_at_a_path(tmp_path):
    _specials(tmp_path)
    kinds = {n: nodes.kind_of(tmp_path / n) for n in ("fifo", "sock", "file", "dangling", "loop", "to_fifo",
                                                      "to_file", "missing")}
    assert kinds == {"fifo": "FIFO (named pipe)", "sock": "socket", "file": "regular file",
                     "dangling": "symbolic link to nothing", "loop": "symbolic link loop",
                     "to_fifo": "symbolic link to a FIFO (named pipe)", "to_file": "symbolic link to a regular file",
                     "missing": None}
    assert nodes.kind_of(tmp_path / "loop" / "x") == "symbolic link loop"
    assert [n for n, _ in nodes.special_entries(tmp_path)] == ["dangling", "fifo", "loop", "sock", "to_fifo"]


@pytest.mark.parametrize("name", ["fifo", "sock", "dangling", "loop", "to_fifo", "to_file"])
def test_an_atomic_write_replaces_only_a_regular_file(tmp_path, name):
    _specials(tmp_path)
    before = os.lstat(tmp_path / name)
    with pytest.raises(nodes.NotARegularFile, match="not a regular file: nothing is written over it"):
        atomic_io.write_text_atomic(tmp_path / name, "new")
    after = os.lstat(tmp_path / name)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")) == []   # no temporary file left
    atomic_io.write_text_atomic(tmp_path / "file", "new")
    assert (tmp_path / "file").read_text() == "new"


def test_a_figure_replaces_only_a_regular_file(tmp_path):
    from workflows.present.canvas import pyplot, save_figure

    os.mkfifo(tmp_path / "f.svg")
    fig = pyplot().figure()
    with pytest.raises(nodes.NotARegularFile):
        save_figure(fig, tmp_path / "f")
    assert not (tmp_path / "f.png").exists() and os.path.exists(tmp_path / "f.svg")   # refused before any is drawn


def test_output_paths(tmp_path):
    _specials(tmp_path)
    assert usable_dir(tmp_path / "new" / "dir", "--out") == tmp_path / "new" / "dir"
    for name, words in (("dangling", "symbolic link to nothing"), ("loop", "symbolic link loop"),
                        ("fifo", "is a FIFO"), ("file", "is a file, not a directory")):
        with pytest.raises(ValueError, match=words):
            usable_dir(tmp_path / name, "--out")
    with pytest.raises(ValueError, match="so nothing can be made under it"):
        usable_dir(tmp_path / "dangling" / "x", "--out")
    with pytest.raises(ValueError, match="is 300 bytes long"):
        usable_dir(tmp_path / ("n" * 300), "--out")
    with pytest.raises(ValueError, match="lies in /dev"):
        usable_file("/dev/full.png", "--out")
    usable_dir("/dev/shm", "--out")   # shared-memory scratch is a user's place
    with pytest.raises(ValueError, match="is a symbolic link to a FIFO"):
        usable_file(tmp_path / "to_fifo", "--out")


def test_a_run_goes_only_into_a_directory_of_ours(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    outdir.claim(empty)
    outdir.claim(tmp_path / "absent")
    ours = tmp_path / "ours"   # our names only, no run.json (a yade-batch export, a crash before run.json)
    ours.mkdir()
    for n in ("params.json", "scene.py", "log.crash-2.txt", ".params.json.abc.tmp"):
        (ours / n).write_text("x")
    outdir.claim(ours)
    assert outdir.our_entries(ours) == sorted(["params.json", "scene.py", "log.crash-2.txt", ".params.json.abc.tmp"])
    (ours / "thesis.tex").write_text("mine")
    with pytest.raises(ValueError, match="is not a run directory of rockfrag: it holds 'thesis.tex'"):
        outdir.claim(ours, "--out")
    (ours / "run.json").write_text(json.dumps({"status": "failed", "rockfrag_version": "0.1"}))
    outdir.claim(ours)   # our run: the user's file beside it stays, ours are replaced
    assert "thesis.tex" not in outdir.our_entries(ours)
    (ours / "completed.json").write_text("{}")
    for status in ("completed", "cut"):
        (ours / "run.json").write_text(json.dumps({"status": status, "rockfrag_version": "0.1"}))
        with pytest.raises(ValueError, match="holds a completed run: use force"):
            outdir.claim(ours)
        outdir.claim(ours, force=True)
    (ours / "vtk").symlink_to(tmp_path, target_is_directory=True)
    with pytest.raises(ValueError, match="its 'vtk' is a symbolic link to a directory"):
        outdir.claim(ours, force=True)


def test_the_first_difference_of_two_params():
    a = {"height_m": 10.0, "material": {"density_kg_per_m3": 2710.0}, "seeds": [1, 2]}
    assert rundir.first_difference(a, json.loads(json.dumps(a))) is None
    assert rundir.first_difference({**a, "height_m": 10}, a) is None   # numbers as numbers
    assert rundir.first_difference({**a, "material": {"density_kg_per_m3": 1.0}}, a)[0] == "material.density_kg_per_m3"
    assert rundir.first_difference({**a, "seeds": [1, 3]}, a)[0] == "seeds[1]"
    assert rundir.first_difference({**a, "extra": 1}, a)[0] == "extra"


def test_a_run_going_on_is_never_cleared(tmp_path):
    """run.json "running" with a live rockfrag process of this host: refused, even with force; once the
    process is gone, the directory is ours again."""
    import platform
    import subprocess
    import sys
    import time

    run = tmp_path / "run"
    run.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)", "rockfrag"])
    while b"rockfrag" not in open(f"/proc/{proc.pid}/cmdline", "rb").read():   # until its exec is done
        time.sleep(0.01)
    try:
        (run / "run.json").write_text(json.dumps({"status": "running", "rockfrag_version": "0.1",
                                                  "host": platform.node(), "pid": proc.pid}))
        with pytest.raises(ValueError, match=f"a run is going on there now \\(process {proc.pid}"):
            outdir.claim(run, force=True)
    finally:
        proc.kill()
        proc.wait()
    outdir.claim(run, force=True)
