"""Output paths checked before any work starts: one line naming the option when a path cannot be made.

:func:`usable_dir` says whether a directory can be made (or used) at a path, :func:`usable_file`
whether a file can be written there. Both create nothing that stays: the directory's nearest
existing ancestor is probed with a temporary directory, removed at once (a permission check alone
does not see /proc, where root may "write" but nothing can be made).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _why(exc: OSError) -> str:
    return (exc.strerror or type(exc).__name__).lower()


def _nearest_existing(p: Path) -> Path:
    """The nearest existing ancestor of ``p`` (absolute)."""
    anc = p.absolute().parent
    while not anc.exists():
        anc = anc.parent
    return anc


def _probe(directory: Path, what: str) -> None:
    """Make and remove a temporary directory in ``directory``; ValueError ``what (reason)`` if that fails."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".rockfrag-probe-", dir=directory))
    except OSError as exc:
        raise ValueError(f"{what} ({_why(exc)})") from None


def usable_dir(path, option: str) -> Path:
    """``path`` as a Path if it is a directory or one can be made there; else ValueError naming ``option``."""
    p = Path(path)
    if str(path).strip() == "":
        raise ValueError(f"{option} must name a directory, got an empty path")
    if p.exists():
        if not p.is_dir():
            raise ValueError(f"{option} {str(path)!r} is a file, not a directory")
        _probe(p, f"{option} {str(path)!r}: nothing can be written in this directory")
        return p
    anc = _nearest_existing(p)
    if not anc.is_dir():
        raise ValueError(f"{option} {str(path)!r}: {str(anc)!r} is a file, so no directory can be made under it")
    _probe(anc, f"{option} {str(path)!r}: cannot make a directory under {str(anc)!r}")
    return p


def usable_file(path, option: str) -> Path:
    """``path`` as a Path if a file can be written there (not a directory, its directory usable or
    makeable); else ValueError naming ``option``."""
    p = Path(path)
    if str(path).strip() == "" or str(path).endswith(os.sep):
        raise ValueError(f"{option} must name a file, got {str(path)!r}")
    if p.is_dir():
        raise ValueError(f"{option} {str(path)!r} is a directory; give a file name")
    anc = _nearest_existing(p)
    if not anc.is_dir():
        raise ValueError(f"{option} {str(path)!r}: {str(anc)!r} is a file, not a directory")
    _probe(anc, f"{option} {str(path)!r}: cannot write under {str(anc)!r}")
    return p
