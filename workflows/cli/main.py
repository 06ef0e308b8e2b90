"""The ``rockfrag`` command line: one parser, a sub-command per module of this folder."""
from __future__ import annotations

import argparse
import sys

from .. import __version__
from . import accuracy, analyze, calibrate, calibrate_field, render, run, stability, study, sweep, validate

#: the sub-commands, in the order ``--help`` shows them; each module exposes ``add_parser(subparsers)``,
#: whose parser sets ``func`` (called with the parsed args, returning an exit code)
COMMANDS = (study, run, sweep, analyze, render, calibrate, calibrate_field, validate, accuracy, stability)
#: commands whose ``--out`` names a file (every other command's ``--out`` is a directory)
OUT_IS_FILE = ("render",)


class Parser(argparse.ArgumentParser):
    """argparse without abbreviated options (``--hei`` is not taken for ``--height``) and with
    one-line errors; every sub-command's parser is of this class (``add_subparsers`` passes it on)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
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
    args, extra = parser.parse_known_args(argv)
    if extra:   # named by the sub-command they were given to; options are never abbreviated
        prog = " ".join(["rockfrag"] + [x for x in (getattr(args, "command", None), getattr(args, "scene_kind", None))
                                        if x])
        print(f"{prog}: error: unrecognized arguments: {' '.join(extra)} (options are not abbreviated; see "
              f"{prog} --help)", file=sys.stderr)
        return 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        out = getattr(args, "out", None)
        if out is not None:  # before any work: an --out that cannot be made is one line, not a traceback
            from ..core.outpaths import usable_dir, usable_file

            (usable_file if args.command in OUT_IS_FILE else usable_dir)(out, "--out")
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("rockfrag: interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:  # bad input: a clear one-line message, no traceback
        print(f"rockfrag {args.command}: error: {exc}", file=sys.stderr)
        return 2
