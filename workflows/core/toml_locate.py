"""Find the line of a key in TOML source text, for error messages.

``tomllib`` parses a document into plain dicts and forgets where each key
was written. :func:`key_lines` re-reads the text line by line and maps every
key path it can see (table headers, ``key = value`` lines, dotted keys, keys
of one-line inline tables) to the 1-based line it starts on; array-of-tables
entries get their index, e.g. ``("override", 1, "timeout_s")``.
:func:`locate` returns the line of the longest known prefix of a path, so an
error about ``grid.height_m[3]`` points at the ``height_m = [...]`` line.

It is a locator, not a parser: the text has already been parsed by
``tomllib``, so malformed input is never seen here.
"""
from __future__ import annotations

import re

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _read_key(s: str, i: int) -> tuple[list[str], int] | None:
    """Parse a (possibly dotted, possibly quoted) key at s[i:]; return (parts, end)."""
    parts: list[str] = []
    n = len(s)
    while True:
        while i < n and s[i] in " \t":
            i += 1
        if i >= n:
            return None
        if s[i] in "\"'":
            q = s[i]
            j = i + 1
            buf = []
            while j < n and s[j] != q:
                if q == '"' and s[j] == "\\" and j + 1 < n:
                    buf.append(s[j + 1])
                    j += 2
                    continue
                buf.append(s[j])
                j += 1
            if j >= n:
                return None
            parts.append("".join(buf))
            i = j + 1
        else:
            m = _BARE.match(s, i)
            if not m:
                return None
            parts.append(m.group(0))
            i = m.end()
        while i < n and s[i] in " \t":
            i += 1
        if i < n and s[i] == ".":
            i += 1
            continue
        return parts, i


def _skip_string(s: str, i: int) -> int:
    """Index after the one-line string starting at s[i] (a quote)."""
    q = s[i]
    j = i + 1
    while j < len(s) and s[j] != q:
        if q == '"' and s[j] == "\\":
            j += 1
        j += 1
    return j + 1


def _depth_change(s: str) -> int:
    """Net bracket depth change of a value fragment, ignoring strings and comments."""
    d = 0
    i = 0
    while i < len(s):
        c = s[i]
        if c in "\"'":
            i = _skip_string(s, i)
            continue
        if c == "#":
            break
        if c in "[{":
            d += 1
        elif c in "]}":
            d -= 1
        i += 1
    return d


def _assignment(s: str, i: int):
    """(key parts, index of its "=") of the ``key = value`` starting at ``s[i]``, or None when none does."""
    got = _read_key(s, i)
    if not got:
        return None
    parts, j = got
    return (parts, j) if j < len(s) and s[j] == "=" else None


def _inline_keys(s: str, prefix: tuple, line: int, out: dict) -> None:
    """Record the keys of a one-line inline table value ``{ a = 1, b.c = 2 }``."""
    i = s.find("{")
    if i < 0:
        return
    i += 1
    while i < len(s):
        got = _assignment(s, i)
        if got is None:
            return
        parts, j = got
        path = prefix + tuple(parts)
        out.setdefault(path, line)
        # skip the value up to the next top-level comma or the closing brace
        depth = 0
        k = j + 1
        while k < len(s):
            c = s[k]
            if c in "\"'":
                k = _skip_string(s, k)
                continue
            if c in "[{":
                if c == "{" and depth == 0:
                    _inline_keys(s[k:], path, line, out)
                depth += 1
            elif c in "]}":
                if depth == 0:
                    return
                depth -= 1
            elif c == "," and depth == 0:
                break
            k += 1
        i = k + 1


def key_lines(text: str) -> dict[tuple, int]:
    """Map key paths to the 1-based line where they are written."""
    out: dict[tuple, int] = {}
    table: tuple = ()
    aot_count: dict[tuple, int] = {}
    depth = 0  # open brackets of a multi-line value
    in_ml_string: str | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw
        if in_ml_string:
            if in_ml_string in line:
                in_ml_string = None
            continue
        if depth > 0:
            depth += _depth_change(line)
            continue
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if stripped.startswith("[["):
            got = _read_key(stripped, 2)
            if got:
                base = tuple(got[0])
                idx = aot_count.get(base, -1) + 1
                aot_count[base] = idx
                table = base + (idx,)
                out.setdefault(base, lineno)
                out.setdefault(table, lineno)
            continue
        if stripped.startswith("["):
            got = _read_key(stripped, 1)
            if got:
                # a sub-table of the latest array-of-tables entry, if any
                parts = tuple(got[0])
                for base, idx in aot_count.items():
                    if parts[: len(base)] == base:
                        parts = base + (idx,) + parts[len(base):]
                        break
                table = parts
                out.setdefault(table, lineno)
            continue
        got = _assignment(line, 0)
        if got is None:
            continue
        parts, j = got
        path = table + tuple(parts)
        out.setdefault(path, lineno)
        value = line[j + 1:]
        vs = value.lstrip()
        if vs.startswith('"""') or vs.startswith("'''"):
            q = vs[:3]
            if vs.count(q) < 2:
                in_ml_string = q
            continue
        if vs.startswith("{"):
            _inline_keys(vs, path, lineno, out)
        depth = max(0, _depth_change(value))
    return out


def locate(text: str, path) -> int | None:
    """Line of ``path`` (a tuple of keys and array indices), or of its longest known prefix."""
    lines = key_lines(text)
    path = tuple(path)
    for n in range(len(path), 0, -1):
        if path[:n] in lines:
            return lines[path[:n]]
    return None


def format_path(path) -> str:
    """A key path as the TOML file writes it.

    >>> format_path(("override", 1, "match", "seed"))
    'override[1].match.seed'
    """
    s = ""
    for p in path:
        if isinstance(p, int):
            s += f"[{p}]"
        else:
            s += ("." if s else "") + str(p)
    return s
