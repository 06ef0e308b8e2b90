"""The ``rockfrag`` command line: a thin shell over ``workflows.commands.*``."""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from . import __version__
from .commands import COMMANDS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rockfrag",
        description="Rockfall impact fragmentation workbench (YADE DEM + replacement breakage).",
    )
    parser.add_argument("--version", action="version", version=f"rockfrag {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        modname = f"workflows.commands.{name}"
        if importlib.util.find_spec(modname) is None:
            continue  # command not built yet
        importlib.import_module(modname).add_parser(sub)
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


if __name__ == "__main__":
    sys.exit(main())
