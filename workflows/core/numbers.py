"""Numbers written by a user, parsed strictly: ASCII decimal forms only.

Python's ``float`` and ``int`` read more than a user means: ``float("0_5")`` is 5.0 (underscores
group digits), ``float("١")`` and ``float("０.５")`` read Arabic-Indic and full-width digits, and
``int("1" * 400)`` is a number no seed or count can be. Here a number is ``[+-]digits[.digits][e[+-]digits]``
in the digits 0-9 (an integer: ``[+-]digits``), or ``nan`` / ``inf`` spelled out (refused later
as not finite where a finite number is needed); anything else is a ValueError naming ``what``
and the text. Integers are limited to :data:`MAX_INT_DIGITS` digits before they are converted.
"""
from __future__ import annotations

import math
import re

_FLOAT = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INT = re.compile(r"[+-]?[0-9]+")
_WORDS = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
#: longest integer read (digits): 2^63 has 19; a count or seed of more digits is refused unread
MAX_INT_DIGITS = 30
#: the largest seed or integer setting (int64: params.json, the manifests and numpy's seeds take it)
MAX_INT64 = 2 ** 63 - 1


def is_decimal_text(text: str, integer: bool = False) -> bool:
    """True if ``text`` (stripped) is an ASCII decimal number (an integer with ``integer``)."""
    t = str(text).strip()
    return bool((_INT if integer else _FLOAT).fullmatch(t) or (not integer and _WORDS.fullmatch(t)))


def _must(what: str | None) -> str:
    return f"{what} must be" if what else "expected"


def _shown(text) -> str:
    t = str(text)
    return repr(t if len(t) <= 40 else t[:40] + "...")


def parse_float(text, what: str | None, finite: bool = True) -> float:
    """``text`` as a float (ASCII decimal, module doc); ValueError naming ``what`` otherwise, and
    when the value is not finite (``1e400``, ``inf``, ``nan``) unless ``finite`` is False."""
    if isinstance(text, bool):
        raise ValueError(f"{_must(what)} a number, got {text!r}")
    if isinstance(text, (int, float)):
        v = float(text)
    else:
        t = str(text).strip()
        if not (_FLOAT.fullmatch(t) or _WORDS.fullmatch(t)):
            raise ValueError(f"{_must(what)} a decimal number (ASCII digits 0-9, optionally '.' and 'e'; no '_'), "
                             f"got {_shown(text)}")
        v = float(t)
    if finite and not math.isfinite(v):
        raise ValueError(f"{_must(what)} a finite number, got {_shown(text)}")
    return v


def parse_int(text, what: str | None) -> int:
    """``text`` as an integer (ASCII digits, at most :data:`MAX_INT_DIGITS` of them); ValueError naming ``what``."""
    if isinstance(text, bool):
        raise ValueError(f"{_must(what)} an integer, got {text!r}")
    if isinstance(text, int):
        return text
    t = str(text).strip()
    if not _INT.fullmatch(t):
        raise ValueError(f"{_must(what)} an integer (ASCII digits 0-9, no '_'), got {_shown(text)}")
    if len(t.lstrip("+-")) > MAX_INT_DIGITS:
        raise ValueError(f"{_must(what)} an integer of at most {MAX_INT_DIGITS} digits, got one of "
                         f"{len(t.lstrip('+-'))} digits")
    return int(t)


def in_range(v, what: str, lo=None, hi=None, why: str = "", shown=None) -> None:
    """ValueError naming ``what`` (and ``why``) when ``v`` lies outside [lo, hi]."""
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = " and ".join(x for x in ((f">= {lo:,}" if isinstance(lo, int) else f">= {lo:g}") if lo is not None else "",
                                       (f"<= {hi:,}" if isinstance(hi, int) else f"<= {hi:g}") if hi is not None else "")
                           if x)
        raise ValueError(f"{what} must be {rng}{f' ({why})' if why else ''}, got {shown if shown is not None else v!r}")
