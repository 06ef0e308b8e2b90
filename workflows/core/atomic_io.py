"""Atomic file writes: a temporary file in the target's directory, then ``os.replace``.

A reader (or a crash) never sees a half-written result: the file is either the old one
or the complete new one.
"""
from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path


def write_text_atomic(path, text: str, mode: int | None = None) -> Path:
    """Write ``text`` to ``path`` atomically (parent directories created; ``mode``: permission bits
    set before the file appears, e.g. 0o755 for a script); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        if mode is not None:
            os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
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
