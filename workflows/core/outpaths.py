"""Output paths checked before any work starts: one line naming the option when a path cannot be made.

:func:`usable_dir` says whether a directory can be made (or used) at a path, :func:`usable_file`
whether a file can be written there. Both create nothing that stays: the directory's nearest
existing ancestor is probed with a temporary directory, removed at once (a permission check alone
does not see /proc, where root may "write" but nothing can be made). A path through a symbolic
link is followed; a link to nothing, a link loop, a name longer than the file system takes, a
target that is not a regular file (FIFO, device, socket) and the system directories (/dev, /proc,
/sys) are refused (``core/nodes.py``).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .nodes import an, check_length, kind_of, nearest_existing, under_system_dir


def _why(exc: OSError) -> str:
    return (exc.strerror or type(exc).__name__).lower()


def _probe(directory: Path, what: str) -> None:
    """Make and remove a temporary directory in ``directory``; ValueError ``what (reason)`` if that fails."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".rockfrag-probe-", dir=directory))
    except OSError as exc:
        raise ValueError(f"{what} ({_why(exc)})") from None


def _usable_ancestor(p: Path, option: str, path, not_dir: str = "so no directory can be made under it") -> Path:
    """The nearest existing ancestor of ``p``, refused when it is a broken link or not a directory."""
    anc = nearest_existing(p)
    kind = kind_of(anc)
    if kind in ("symbolic link to nothing", "symbolic link loop"):
        raise ValueError(f"{option} {str(path)!r}: {str(anc)!r} is a {kind}, so nothing can be made under it")
    if not anc.is_dir():
        raise ValueError(f"{option} {str(path)!r}: {str(anc)!r} is a file, {not_dir}")
    return anc


def _not_system(p: Path, option: str, path) -> None:
    system = under_system_dir(p)
    if system is not None:
        raise ValueError(f"{option} {str(path)!r} lies in {system}, the system's directory of "
                         f"{'devices' if system == '/dev' else 'kernel files'}: give a directory of your own")


def usable_dir(path, option: str) -> Path:
    """``path`` as a Path if it is a directory or one can be made there; else ValueError naming ``option``."""
    p = Path(path)
    if str(path).strip() == "":
        raise ValueError(f"{option} must name a directory, got an empty path")
    check_length(path, option)
    kind = kind_of(p)
    if kind is not None:
        if kind in ("symbolic link to nothing", "symbolic link loop"):
            raise ValueError(f"{option} {str(path)!r} is a {kind}")
        if not kind.endswith("directory"):
            what = "a file" if kind.endswith("regular file") else an(kind)
            raise ValueError(f"{option} {str(path)!r} is {what}, not a directory")
        _not_system(p / "x", option, path)
        _probe(p, f"{option} {str(path)!r}: nothing can be written in this directory")
        return p
    anc = _usable_ancestor(p, option, path)
    _not_system(p, option, path)
    _probe(anc, f"{option} {str(path)!r}: cannot make a directory under {str(anc)!r}")
    return p


def usable_file(path, option: str) -> Path:
    """``path`` as a Path if a file can be written there (nothing or a regular file stands there,
    its directory usable or makeable); else ValueError naming ``option``."""
    p = Path(path)
    if str(path).strip() == "" or str(path).endswith(os.sep):
        raise ValueError(f"{option} must name a file, got {str(path)!r}")
    check_length(path, option)
    kind = kind_of(p)
    if kind is not None and kind.endswith("directory"):
        raise ValueError(f"{option} {str(path)!r} is a directory; give a file name")
    if kind is not None and kind != "regular file":
        raise ValueError(f"{option} {str(path)!r} is {an(kind)}, not a regular file: nothing is written over it")
    anc = _usable_ancestor(p, option, path, "not a directory")
    _not_system(p, option, path)
    _probe(anc, f"{option} {str(path)!r}: cannot write under {str(anc)!r}")
    return p
