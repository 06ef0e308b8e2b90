"""What the error corpus (tests/yade/test_error_corpus.py) stands on: the real run it damages, the
damage, the input files its cases name, the special files (FIFOs, device nodes, links), the stub
``yade`` that proves no engine started, the snapshot that proves nothing outside the output
directory changed, and the full disk.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import socket
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

from workflows.run.rundir import outputs_record
from workflows.sweep.driver import run_sweep
from workflows.sweep.executors import LocalExecutor
from workflows.sweep.sweepfile import load_sweep
from yade_scripts import output_record

REPO = Path(__file__).resolve().parents[2]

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
    bed_base_depth_factor = 0.0
    max_time_s = 0.0013
    end_criterion = "max_time"
    min_fragment_size_m = 0.04
    vtk_frames = 0
    breakage_enabled = true
    size_law = "vogel_peukert"    # breaks at the first impact (the default law breaks nothing in this small scene)
    """)
#: `rockfrag run` options that give the real run's spec (a run into it without --force is kept or refused)
REAL_RUN = ["run", "rockfall", "--lithology", "limestone", "--block-size", "0.2", "--height", "10", "--seed", "1",
            "--set", "bed_size_ratio=4.0", "--set", "bed_extent_factor=2.0", "--set", "bed_depth_factor=0.5", "--set", "bed_base_depth_factor=0",
            "--set", "max_time_s=0.0013", "--set", 'end_criterion="max_time"', "--set", "min_fragment_size_m=0.04", "--set", "vtk_frames=0",
            "--set", "breakage_enabled=true", "--set", 'size_law="vogel_peukert"', "--quiet", "--no-figures"]


def make_real_sweep(root: Path):
    """A sweep directory holding one completed real run (real YADE, not the stub): (file, dir, point)."""
    sf = root / "real.toml"
    sf.write_text(REAL_SWEEP)
    sweep = load_sweep(sf)
    res = run_sweep(sweep, root / "sweep", executor=LocalExecutor(1), progress=False, stream=io.StringIO())
    assert res.completed_now == [sweep.points()[0].name], res.summary_lines()
    run_dir = root / "sweep" / "runs" / res.completed_now[0]
    assert (run_dir / "fragments.csv").read_text().count("\n") >= 6   # rows to cut
    assert json.loads((run_dir / "completed.json").read_text())["inputs"]["params.json"]["sha256"]
    return sf, root / "sweep", res.completed_now[0]


# --------------------------------------------------------------------------- damage to a real run
def cut_rows(n):
    def f(run):
        p = run / "fragments.csv"
        p.write_text("".join(p.read_text().splitlines(keepends=True)[:n + 1]))
    return f


def cut_bytes(name, n_lines_kept):
    def f(run):
        p = run / name
        lines = p.read_text().splitlines(keepends=True)
        p.write_text("".join(lines[:n_lines_kept]) + lines[n_lines_kept][:7])
    return f


def change_digit(run):
    p = run / "fragments.csv"
    text = p.read_text()
    i = text.index("\n") + 1 + text.splitlines()[1].rindex(",") + 3   # a digit of the first row's last value
    d = text[i]
    p.write_text(text[:i] + ("1" if d != "1" else "2") + text[i + 1:])


def rerecord(run, mass_balance: bool = False):
    """Make the record of the tables again (a regenerated completed.json), optionally its mass balance too."""
    marker = json.loads((run / "completed.json").read_text())
    marker["outputs"] = outputs_record(run)
    if mass_balance:
        marker["mass_balance"] = output_record.mass_balance(marker["outputs"], marker.get("params") or {}, str(run))
    (run / "completed.json").write_text(json.dumps(marker))


def _scale_first_mass(run, factor):
    p = run / "fragments.csv"
    lines = p.read_text().splitlines(keepends=True)
    k = lines[0].strip().split(",").index("mass_kg")
    row = lines[1].rstrip("\n").split(",")
    row[k] = repr(float(row[k]) * factor)
    lines[1] = ",".join(row) + "\n"
    p.write_text("".join(lines))


def mass_off(run):
    """A run whose tables match their record but lose mass: the record is rewritten after a mass is cut."""
    _scale_first_mass(run, 0.999)
    rerecord(run)


def rows_lost_record_regenerated(run):
    """Half the fragments gone and the whole record made again, mass balance included (as read from
    breakage.json): what 'a regenerated record' is."""
    cut_rows(3)(run)
    rerecord(run, mass_balance=True)


def rows_lost_no_balance(run):
    """Fragments gone, the record made again and its mass balance dropped: the host finds the initial mass itself."""
    cut_rows(3)(run)
    rerecord(run)
    marker = json.loads((run / "completed.json").read_text())
    marker.pop("mass_balance")
    (run / "completed.json").write_text(json.dumps(marker))


def d_eq_off(run):
    """The first fragment's d_eq 1 % off its volume, the record made again."""
    p = run / "fragments.csv"
    lines = p.read_text().splitlines(keepends=True)
    k = lines[0].strip().split(",").index("d_eq_m")
    row = lines[1].rstrip("\n").split(",")
    row[k] = repr(float(row[k]) * 1.01)
    lines[1] = ",".join(row) + "\n"
    p.write_text("".join(lines))
    rerecord(run)


def doubled_column(name, col):
    """``col`` twice in the header of ``name`` (each row gets its value twice), the record made again."""
    def f(run):
        p = run / name
        lines = p.read_text().splitlines()
        k = lines[0].split(",").index(col)
        p.write_text("".join(",".join(line.split(",") + [line.split(",")[k]]) + "\n" for line in lines))
        rerecord(run)
    return f


def old_marker(run):
    marker = json.loads((run / "completed.json").read_text())
    marker.pop("outputs")
    marker.pop("mass_balance")
    (run / "completed.json").write_text(json.dumps(marker))


def marker_without_inputs(run):
    """A marker of a rockfrag that did not record the inputs; params.json then edited."""
    marker = json.loads((run / "completed.json").read_text())
    marker.pop("inputs")
    marker.pop("params", None)
    (run / "completed.json").write_text(json.dumps(marker))
    edit_params("height_m", 20.0)(run)


def remove(name):
    return lambda run: (run / name).unlink()


def set_status(status):
    def f(run):
        info = json.loads((run / "run.json").read_text())
        info["status"] = status
        (run / "run.json").write_text(json.dumps(info))
    return f


def edit_params(key, value):
    """params.json with ``key`` (dotted: a nested key) set to ``value``, written as the host writes it."""
    def f(run):
        p = run / "params.json"
        params = json.loads(p.read_text())
        d = params
        *path, last = key.split(".")
        for k in path:
            d = d[k]
        d[last] = value
        p.write_text(json.dumps(params, indent=2, sort_keys=True) + "\n")
    return f


def reformat_params(run):
    """params.json with the same values, written on one line."""
    p = run / "params.json"
    p.write_text(json.dumps(json.loads(p.read_text())))


def append(name, text: bytes):
    def f(run):
        with open(run / name, "ab") as fh:
            fh.write(text)
    return f


def json_array(name):
    return lambda run: (run / name).write_text("[1, 2, 3]\n")


def cut_json(name):
    def f(run):
        p = run / name
        p.write_text(p.read_text()[: len(p.read_text()) // 2])
    return f


def link_in(name, target_kind):
    """``name`` in the run replaced by a symbolic link (to a user's directory, or to nothing)."""
    def f(run):
        p = run / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
        if target_kind == "user-dir":
            user = run.parent.parent.parent / "users_data"
            user.mkdir(exist_ok=True)
            (user / "thesis.txt").write_text("a user's file\n")
            p.symlink_to(user, target_is_directory=True)
        else:
            p.symlink_to(run / "nowhere")
    return f


def fifo_in(name):
    def f(run):
        p = run / name
        if p.exists():
            p.unlink()
        os.mkfifo(p)
    return f


# --------------------------------------------------------------------------- special files
def device_like(path: Path) -> str:
    """A node that is not a regular file at ``path``: a character device (our own node with /dev/full's
    numbers, made as root; nothing in /dev is touched) or, without root, a Unix socket. Returns its kind."""
    if os.geteuid() == 0:
        os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 7))
        return "character device"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    s.close()
    return "socket"


def special_files(t: Path) -> None:
    """FIFOs, a device-like node, a socket and links in ``t`` for the cases to name."""
    os.mkfifo(t / "fifo.toml")
    os.mkfifo(t / "fifo.csv")
    os.mkfifo(t / "fifo.txt")
    os.mkfifo(t / "fifo.gif")
    os.mkfifo(t / "fifo.png")
    device_like(t / "device")
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(t / "socket"))
    s.close()
    (t / "dangling").symlink_to(t / "nowhere")
    (t / "loop_a").symlink_to(t / "loop_b")
    (t / "loop_b").symlink_to(t / "loop_a")
    (t / "link_to_fifo").symlink_to(t / "fifo.txt")
    (t / "link_to_dir").symlink_to(t / "adir", target_is_directory=True)
    for name in ("out_fifo", "out_device", "out_dangling", "out_socket"):
        (t / name).mkdir()
    os.mkfifo(t / "out_fifo" / "breakage.csv")
    device_like(t / "out_device" / "trials.csv")
    (t / "out_dangling" / "fits.json").symlink_to(t / "nowhere")
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(t / "out_socket" / "sweep.json"))
    s.close()
    # a user's folder (files and folders of their own), and our run directory with a FIFO in it
    user = t / "users_folder"
    (user / "data" / "raw").mkdir(parents=True)
    (user / "figures").mkdir()
    (user / "data" / "raw" / "field_notes.csv").write_text("block,volume_m3\n1,0.5\n")
    (user / "figures" / "sketch.png").write_bytes(b"\x89PNG not really")
    (user / "notes.txt").write_text("my notes\n")
    (user / "params.json").write_text('{"mine": true}\n')
    (user / "project" / "data").mkdir(parents=True)
    (user / "project" / "README.md").write_text("# my project\n")
    (user / "project" / "data" / "blocks.csv").write_text("volume_m3\n0.5\n")
    ours = t / "ours_with_fifo"
    ours.mkdir()
    os.mkfifo(ours / "params.json")
    ours_link = t / "ours_with_vtk_link"
    ours_link.mkdir()
    (ours_link / "run.json").write_text(json.dumps({"status": "failed", "rockfrag_version": "0"}))
    (ours_link / "vtk").symlink_to(user / "data", target_is_directory=True)
    other = t / "other_run_json"
    other.mkdir()
    (other / "run.json").write_text(json.dumps({"status": "completed", "tool": "someone else's"}))
    (other / "results.csv").write_text("a,b\n1,2\n")
    arr = t / "array_run_json"
    arr.mkdir()
    (arr / "run.json").write_text("[1, 2]\n")
    (arr / "thesis.tex").write_text("\\documentclass{article}\n")


# --------------------------------------------------------------------------- the stub and the snapshot
def stub_yade(directory: Path) -> Path:
    """A ``yade`` that records its start (and fails): proof that a refusal came before YADE."""
    record = directory / "yade-started.txt"
    stub = directory / "yade"
    stub.write_text(f"#!/bin/sh\necho \"$@\" >> '{record}'\nexit 1\n")
    stub.chmod(stub.stat().st_mode | stat.S_IXUSR)
    return record


def snapshot(root: Path) -> dict:
    """Every path under ``root`` (links not followed) -> (kind, size, mtime, sha256 of a regular file)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = os.path.join(dirpath, name)
            st = os.lstat(p)
            digest = None
            if stat.S_ISREG(st.st_mode):
                with open(p, "rb") as fh:
                    digest = hashlib.sha256(fh.read()).hexdigest()
            elif stat.S_ISLNK(st.st_mode):
                digest = os.readlink(p)
            out[p] = (stat.S_IFMT(st.st_mode), st.st_size if not stat.S_ISDIR(st.st_mode) else 0,
                      st.st_mtime_ns if not stat.S_ISDIR(st.st_mode) else 0, digest)
    return out


def changed_outside(before: dict, after: dict, allowed) -> list:
    """Paths that appeared, went or changed, except under the ``allowed`` paths (the output's)."""
    allowed = [os.path.abspath(a) for a in allowed if a]

    def inside(p):
        return any(p == a or p.startswith(a + os.sep) for a in allowed)

    keys = set(before) | set(after)
    return sorted(p for p in keys if before.get(p) != after.get(p) and not inside(p))


def out_of(argv: list) -> str | None:
    """The value of ``--out`` in ``argv`` (None without one)."""
    return argv[argv.index("--out") + 1] if "--out" in argv else None


# --------------------------------------------------------------------------- the full disk
def can_mount() -> bool:
    """True if a tmpfs can be mounted in a private mount namespace here (root with CAP_SYS_ADMIN)."""
    try:
        return subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
                              capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def full_disk_command(full_dir: Path, argv: list, probe: Path) -> list:
    """``rockfrag argv`` with a full file system on ``full_dir``: a 256 kB tmpfs, filled, in a private
    mount namespace (nothing outside it sees the mount), or, where no tmpfs can be mounted, a file size
    limit of 0 bytes on the process (every write fails, with EFBIG instead of ENOSPC). After the
    command, what ``full_dir`` holds is listed into ``probe`` (from inside the namespace)."""
    rockfrag = [sys.executable, "-m", "workflows.cli", *argv]
    if can_mount():
        script = ('mount -t tmpfs -o size=256k tmpfs "$0" || exit 99; (dd if=/dev/zero of="$0/.filler" bs=4k '
                  '2>/dev/null; true); "$@"; rc=$?; (cd "$0" && find . | sort) > "$1.listing"; exit $rc')
        return ["unshare", "-m", "sh", "-c", script.replace('"$1.listing"', f"'{probe}'"), str(full_dir), *rockfrag]
    limit = ("import resource, signal, os, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
             "resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0)); os.execv(sys.executable, sys.argv[1:])")
    return [sys.executable, "-c", limit, sys.executable, "-m", "workflows.cli", *argv]
