"""The ``rockfrag`` command line: one parser, a sub-command per module of this folder."""
from __future__ import annotations

import argparse
import sys

from .. import __version__
from . import accuracy, analyze, calibrate, run, stability, study, sweep, validate

#: the sub-commands, in the order ``--help`` shows them; each module exposes ``add_parser(subparsers)``,
#: whose parser sets ``func`` (called with the parsed args, returning an exit code)
COMMANDS = (study, run, sweep, analyze, calibrate, validate, accuracy, stability)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rockfrag",
        description="Rockfall impact fragmentation workbench (YADE DEM + replacement breakage).",
    )
    parser.add_argument("--version", action="version", version=f"rockfrag {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("rockfrag: interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:  # bad input: a clear one-line message, no traceback
        print(f"rockfrag {args.command}: error: {exc}", file=sys.stderr)
        return 2
