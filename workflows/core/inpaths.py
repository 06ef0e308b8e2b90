"""Input files: the one check that a path names a readable UTF-8 text file, its errors naming
what the file is for (``what``) and the path."""
from __future__ import annotations

from pathlib import Path


def read_input_text(path, what: str, kind: str) -> str:
    """The text of the ``kind`` file (e.g. "CSV", "TOML") at ``path``; ValueError naming
    ``what`` and the path when it is a directory, absent, not UTF-8 or unreadable."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory, not a {kind} file")
    if not p.is_file():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    try:
        return p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start}): a binary file?") from None
    except OSError as exc:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None
