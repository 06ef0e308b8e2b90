"""What stands at a path, checked before anything is read or written there.

A write replaces only a regular file (never a FIFO, a device node, a socket, a directory or a
symbolic link: an ``os.replace`` onto ``/dev/null`` would swap the device for a file); a read
opens only a regular file (a FIFO would block for ever). :func:`kind_of` names what is there,
:func:`check_length` refuses a name longer than the file system takes (``ENAMETOOLONG`` would
otherwise surface as a traceback from the first ``stat``), :func:`require_writable_target`
refuses a write onto anything but a regular file, and :func:`under_system_dir` finds the
kernel's and the devices' directories (``/dev``, ``/proc``, ``/sys``), where nothing of a
user's belongs. Every error is a ValueError naming ``what`` and the path.
"""
from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

#: the kernel's and the devices' directories: nothing is ever written under them
SYSTEM_DIRS = ("/dev", "/proc", "/sys")
#: a directory under them meant for users' files (shared-memory scratch)
SCRATCH_DIR = "/dev/shm"
#: fall-back limits when ``os.pathconf`` cannot say (Linux's)
NAME_MAX = 255
PATH_MAX = 4096

_KINDS = ((stat.S_ISREG, "regular file"), (stat.S_ISDIR, "directory"), (stat.S_ISFIFO, "FIFO (named pipe)"),
          (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"), (stat.S_ISSOCK, "socket"))


class NotARegularFile(ValueError):
    """Something other than a regular file stands where a file is to be read or written."""


def _mode_kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "special file")


def kind_of(path) -> str | None:
    """What stands at ``path``: None (nothing), "regular file", "directory", "FIFO (named pipe)",
    "character device", "block device", "socket", "symbolic link to a <kind>", "symbolic link to
    nothing" or "symbolic link loop"."""
    try:
        st = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        if exc.errno == errno.ELOOP:   # a directory on the way is a link loop
            return "symbolic link loop"
        raise
    if not stat.S_ISLNK(st.st_mode):
        return _mode_kind(st.st_mode)
    try:
        return f"symbolic link to a {_mode_kind(os.stat(path).st_mode)}"
    except (FileNotFoundError, NotADirectoryError):
        return "symbolic link to nothing"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "symbolic link loop"
        raise


def an(kind: str) -> str:
    """``kind`` with its article ("a FIFO (named pipe)", "a regular file")."""
    return ("an " if kind[0] in "aeiou" else "a ") + kind


def _limit(directory: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(directory, name))
    except (OSError, ValueError):
        return default


def nearest_existing(p: Path) -> Path:
    """The nearest ancestor of ``p`` (absolute) that is there (``lexists``: a dangling link counts)."""
    anc = Path(os.path.abspath(p)).parent
    while not os.path.lexists(anc):
        anc = anc.parent
    return anc


def check_length(path, what: str) -> None:
    """ValueError naming ``what`` when a component of ``path`` or the whole of it is longer (in
    bytes) than the file system takes (``NAME_MAX``, ``PATH_MAX`` of its nearest existing directory)."""
    text = os.fsencode(os.path.abspath(path))
    anc = nearest_existing(Path(os.fsdecode(text)) / "x")
    name_max = _limit(anc, "PC_NAME_MAX", NAME_MAX) if os.path.isdir(anc) else NAME_MAX
    path_max = _limit(anc, "PC_PATH_MAX", PATH_MAX) if os.path.isdir(anc) else PATH_MAX
    for part in text.split(b"/"):
        if len(part) > name_max:
            shown = os.fsdecode(part)
            raise ValueError(f"{what} {str(path)[:60]!r}...: the name {shown[:24]!r}... is {len(part)} bytes long, "
                             f"more than the file system's {name_max}")
    if len(text) >= path_max:
        raise ValueError(f"{what} {str(path)[:60]!r}...: the path is {len(text)} bytes long, more than the "
                         f"system's {path_max - 1}")


def under_system_dir(path) -> str | None:
    """The system directory (:data:`SYSTEM_DIRS`) ``path`` lies in once its links are resolved, or None."""
    real = os.path.realpath(nearest_existing(Path(path) / "x"))
    if real == SCRATCH_DIR or real.startswith(SCRATCH_DIR + "/"):
        return None
    return next((d for d in SYSTEM_DIRS if real == d or real.startswith(d + "/")), None)


def require_writable_target(path, what: str = "") -> None:
    """NotARegularFile when something other than a regular file stands at ``path`` (a write would
    replace it); nothing there, or a regular file, is fine."""
    kind = kind_of(path)
    if kind is not None and kind != "regular file":
        label = f"{what} {str(path)!r}" if what else str(path)
        raise NotARegularFile(f"{label} is {an(kind)}, not a regular file: nothing is written over it")


def special_entries(directory) -> list[tuple[str, str]]:
    """(name, kind) of the entries of ``directory`` that are neither regular files nor directories
    (nor links to them): FIFOs, devices, sockets, links to those, broken links and loops."""
    out = []
    try:
        names = sorted(os.listdir(directory))
    except OSError:
        return out
    for name in names:
        kind = kind_of(os.path.join(directory, name))
        if kind is not None and not kind.endswith(("regular file", "directory")):
            out.append((name, kind))
    return out


def require_readable_file(path, what: str, kind_name: str) -> Path:
    """``path`` as a Path if it is (or links to) a regular file; ValueError naming ``what`` otherwise
    (absent, a directory, a FIFO or device, a dangling link or a loop)."""
    check_length(path, what)
    p = Path(path)
    kind = kind_of(p)
    if kind is None:
        raise ValueError(f"{what} {str(path)!r} does not exist")
    if kind in ("regular file", "symbolic link to a regular file"):
        return p
    if kind.endswith("directory"):
        raise ValueError(f"{what} {str(path)!r} is a directory, not a {kind_name} file")
    raise NotARegularFile(f"{what} {str(path)!r} is {an(kind)}, not a {kind_name} file")
