"""argparse ``type=`` functions that read numbers strictly (``core/numbers.py``: ASCII decimal
digits only, no underscores, finite), so ``--block-size 0_5`` or ``--velocity ١`` is one line
naming the option, never a number Python's ``float`` made of it."""
from __future__ import annotations

import argparse

from ..core.numbers import parse_float, parse_int


def decimal(text: str) -> float:
    """A finite decimal number."""
    try:
        return parse_float(text, None)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def integer(text: str) -> int:
    """An integer in ASCII digits (at most 30 of them)."""
    try:
        return parse_int(text, None)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
