"""User CSV tables read with errors that name the file, the row and the column.

Rows are 1-based data rows (as a spreadsheet shows them after the header); ``#`` starts
a comment line; cells may have spaces after the comma.
"""
from __future__ import annotations

import csv
import io

import numpy as np
import pandas as pd

from .inpaths import read_input_text


def show_cell(value) -> str:
    """A cell value for an error message: numbers as plain numbers, text quoted."""
    if isinstance(value, (int, float, np.integer, np.floating)):
        return f"{float(value):g}"
    return repr(value)


def check_header(text: str, src: str) -> None:
    """ValueError naming ``src`` when the header line of CSV ``text`` (its first line that is not a
    ``#`` comment) names a column twice: pandas would keep both, as ``name`` and ``name.1``, and a
    reader would take one of them in silence."""
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            names = [c.strip() for c in next(csv.reader([line]))]
            twice = sorted({c for c in names if names.count(c) > 1})
            if twice:
                raise ValueError(f"{src}: column {twice[0]!r} is given twice in the header; give each column once")
            return


def read_csv_table(path, what: str = "file") -> pd.DataFrame:
    """The CSV at ``path`` with stripped column names; ValueError (naming ``what`` and the
    path) when it is absent, unreadable, names a column twice or has no data rows."""
    text = read_input_text(path, what, "CSV")
    check_header(text, f"{what} {str(path)!r}")
    try:
        df = pd.read_csv(io.StringIO(text), comment="#", skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ValueError(f"{what} {str(path)!r} is not a readable CSV: {exc}") from exc
    df.columns = [str(c).strip() for c in df.columns]
    if len(df) == 0:
        raise ValueError(f"{what} {str(path)!r} has no data rows")
    return df


def require_columns(df: pd.DataFrame, cols, src: str) -> None:
    """ValueError naming the missing columns of ``df`` and the ones found."""
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise ValueError(
            f"{src}: missing column(s) {', '.join(repr(c) for c in missing)}; "
            f"found {', '.join(repr(c) for c in df.columns)}"
        )


def numeric_column(df: pd.DataFrame, col: str, src: str) -> np.ndarray:
    """Column ``col`` as floats; ValueError naming file, row and column for a non-number or NaN."""
    raw = df[col]
    vals = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(vals)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{src}: row {i + 1}, column {col!r}: expected a finite number, got {show_cell(raw.iloc[i])}"
        )
    return vals


def fail_row(src: str, col: str, vals: np.ndarray, bad: np.ndarray, what: str):
    """Raise ValueError for the first row where ``bad`` holds: file, row, column, value."""
    i = int(np.flatnonzero(bad)[0])
    raise ValueError(f"{src}: row {i + 1}, column {col!r}: {what}, got {vals[i]:g}")
