"""Input files: the one check that a path names a readable UTF-8 text file, its errors naming
what the file is for (``what``) and the path.

Only a regular file (or a link to one) is opened: a FIFO would block the command for ever, a
device would be read without end (``core/nodes.py``).
"""
from __future__ import annotations

from .nodes import require_readable_file


def read_input_text(path, what: str, kind: str) -> str:
    """The text of the ``kind`` file (e.g. "CSV", "TOML") at ``path``; ValueError naming
    ``what`` and the path when it is a directory, absent, not a regular file, not UTF-8 or
    unreadable."""
    p = require_readable_file(path, what, kind)
    try:
        return p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start}): a binary file?") from None
    except OSError as exc:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None
