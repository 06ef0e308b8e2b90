"""Atomic file writes: a temporary file in the target's directory, then ``os.replace``.

A reader (or a crash) never sees a half-written result: the file is either the old one
or the complete new one. Only a regular file is ever replaced: a FIFO, a device node, a
socket, a directory or a symbolic link at the target is refused (:class:`NotARegularFile`,
a ValueError naming the path) before anything is written, and looked at again just before
the rename (``core/nodes.py``).
"""
from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path

from .nodes import NotARegularFile, require_writable_target

__all__ = ["NotARegularFile", "replace_into", "write_bytes_atomic", "write_csv_atomic", "write_json_atomic",
           "write_text_atomic", "write_with_atomic"]


def replace_into(tmp, path) -> Path:
    """``os.replace(tmp, path)`` once nothing but a regular file (or nothing) stands at ``path``;
    else ``tmp`` is removed and NotARegularFile raised."""
    try:
        require_writable_target(path)
    except NotARegularFile:
        os.unlink(tmp)
        raise
    os.replace(tmp, path)
    return Path(path)


def write_text_atomic(path, text: str, mode: int | None = None) -> Path:
    """Write ``text`` to ``path`` atomically (parent directories created; ``mode``: permission bits
    set before the file appears, e.g. 0o755 for a script); returns the path."""
    return _write_atomic(path, text, "w", mode)


def write_bytes_atomic(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (parent directories created); returns the path."""
    return _write_atomic(path, data, "wb", None)


def _write_atomic(path, data, open_mode: str, mode: int | None) -> Path:
    path = Path(path)
    require_writable_target(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, open_mode) as fh:
            fh.write(data)
        if mode is not None:
            os.chmod(tmp, mode)
        replace_into(tmp, path)
    except OSError as exc:   # a full disk: the error names the file that was being written
        if os.path.exists(tmp):
            os.unlink(tmp)
        if exc.filename is None:
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_with_atomic(path, write) -> Path:
    """``write(tmp)`` writes the file at a temporary path beside ``path`` (for a library that
    writes only to a named file, e.g. meshio's VTU writer), then it replaces ``path`` atomically;
    the temporary file is removed on any error. Returns the path."""
    path = Path(path)
    require_writable_target(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        replace_into(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename in (None, tmp):   # a full disk: named by the target
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise
    return path


def write_json_atomic(path, obj, **dumps_kwargs) -> Path:
    """``obj`` as indented JSON (sorted keys, ``default=str`` unless given), atomically."""
    dumps_kwargs.setdefault("indent", 2)
    dumps_kwargs.setdefault("sort_keys", True)
    dumps_kwargs.setdefault("default", str)
    return write_text_atomic(path, json.dumps(obj, **dumps_kwargs) + "\n")


def write_csv_atomic(df, path, header_comment: str | None = None, float_format: str | None = "%.6g") -> Path:
    """A DataFrame as CSV (no index; ``header_comment`` lines first, each as ``# line``), atomically."""
    buf = io.StringIO()
    if header_comment:
        for line in header_comment.splitlines():
            buf.write(f"# {line}\n")
    df.to_csv(buf, index=False, float_format=float_format)
    return write_text_atomic(path, buf.getvalue())
