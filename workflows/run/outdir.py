"""What a directory must hold before a run starts in it: nothing of anyone else's.

An output directory is the project's only where the project made it. :func:`claim` looks at a
directory before a run is prepared there and refuses, in one line naming what is there:

* a directory holding anything that is not a file of a run (:func:`is_ours_name`) and no
  run.json of ours (a user's folder, ``--out .`` in a project);
* a name of ours that is not what we write there (a FIFO, a device, a socket or a symbolic link
  as params.json; a file or a link as vtk/), since removing or replacing it would destroy it;
* a run going on there now (run.json "running", its process alive on this host), even with ``force``;
* a kept run ("completed" or "cut", ``rundir.is_kept``), unless ``force``.

What it accepts is an empty or absent directory, or one of our run directories (our run.json, or
only our file names); :func:`our_entries` then lists the files of ours a re-run replaces, and
nothing else is touched.
"""
from __future__ import annotations

import os
import platform
import re
import stat
from pathlib import Path

from ..core.nodes import an, kind_of
from .rundir import RUN_OUTPUTS, RUN_JSON, STATUSES, is_kept, read_run_json

#: what a run leaves beside RUN_OUTPUTS: the sweep's error log of a point that raised
EXTRA_NAMES = ("sweep_error.log",)
#: directories of a run (everything else of ours is a regular file)
OUR_DIRS = ("vtk", "figures", "liggghts_templates")   # the last: the LIGGGHTS engine's body templates
#: our file names that vary: crashed attempts' logs, atomic writes' and the bed's temporary files
_PATTERNS = (re.compile(r"log\.crash-\d+\.txt"), re.compile(r"\..+\.tmp"), re.compile(r"\.bed\.npz\.tmp\d+\.npz"))
#: most names a refusal lists
SHOWN = 3


def is_ours_name(name: str, extra=()) -> bool:
    """True if a run of ours writes a file or directory of this name."""
    return name in RUN_OUTPUTS or name in EXTRA_NAMES or name in extra or any(p.fullmatch(name) for p in _PATTERNS)


def _ours_run_json(run_dir: Path) -> bool:
    """True if run.json is a run record of ours (a JSON object with a status of ours and our version)."""
    info = read_run_json(run_dir)
    return bool(info and info.get("status") in STATUSES and "rockfrag_version" in info)


def _wrong_kind(path: Path) -> str | None:
    """What is wrong with the type of one of our names (None: a regular file, or a real directory
    for :data:`OUR_DIRS`)."""
    st = os.lstat(path)
    want_dir = path.name in OUR_DIRS
    if want_dir and stat.S_ISDIR(st.st_mode):
        return None
    if not want_dir and stat.S_ISREG(st.st_mode):
        return None
    return an(kind_of(path) or "special file")


def _live_run(run_dir: Path) -> int | None:
    """The pid of another live rockfrag process that is running a run in ``run_dir`` (run.json says
    "running" with this host and a pid whose command line is rockfrag's), else None."""
    info = read_run_json(run_dir) or {}
    pid = info.get("pid")
    if info.get("status") != "running" or info.get("host") != platform.node() or not isinstance(pid, int) \
            or pid == os.getpid():
        return None
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            cmdline = fh.read()
    except OSError:
        return None
    return pid if (b"rockfrag" in cmdline or b"workflows" in cmdline) else None


def our_entries(run_dir, extra=()) -> list[str]:
    """The names in ``run_dir`` that are ours (what a re-run replaces)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return []
    return sorted(n for n in os.listdir(run_dir) if is_ours_name(n, extra))


def _listing(names: list) -> str:
    shown = ", ".join(repr(n) for n in names[:SHOWN])
    return shown + (f" and {len(names) - SHOWN} more" if len(names) > SHOWN else "")


def claim(run_dir, option: str = "out_dir", force: bool = False, extra=(), keep_check=True) -> None:
    """ValueError (naming ``option`` and what is there) unless a run may be prepared in ``run_dir``
    (module doc). ``extra``: more names of ours (the monitors' config files); ``keep_check``:
    False when the caller decided about a kept run itself (the runner skips or refuses it)."""
    run_dir = Path(run_dir)
    kind = kind_of(run_dir)
    if kind is None:
        return
    if not kind.endswith("directory"):
        raise ValueError(f"{option} {str(run_dir)!r} is {an(kind)}, not a directory")
    names = sorted(os.listdir(run_dir))
    if not names:
        return
    foreign = [n for n in names if not is_ours_name(n, extra)]
    if foreign and not _ours_run_json(run_dir):
        why = ("no run.json of a rockfrag run" if RUN_JSON not in names
               else "a run.json that is not a rockfrag run's record")
        raise ValueError(f"{option} {str(run_dir)!r} is not a run directory of rockfrag: it holds {_listing(foreign)} "
                         f"({len(names)} entr{'y' if len(names) == 1 else 'ies'}, {why}); nothing was written: "
                         "give an empty or new directory")
    for n in names:
        if is_ours_name(n, extra):
            wrong = _wrong_kind(run_dir / n)
            if wrong:
                raise ValueError(f"{option} {str(run_dir)!r}: its {n!r} is {wrong}, not what a run writes there: "
                                 "nothing was written (remove it, or give another directory)")
    live = _live_run(run_dir)
    if live:
        raise ValueError(f"{option} {str(run_dir)!r}: a run is going on there now (process {live} on this host, "
                         "run.json says running): wait for it, or give another directory")
    if keep_check and not force and is_kept(run_dir):
        raise ValueError(f"{option} {str(run_dir)!r} holds a completed run: use force (--force) to run it again "
                         "(its outputs are replaced) or choose another directory")
