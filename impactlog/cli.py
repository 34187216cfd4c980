"""The ``impactlog`` command: one entry point, one module per sub-command in ``impactlog.commands``.

Each command module defines ``add_parser(subparsers)`` which registers its arguments and sets
``func(args) -> int``. Errors of impactlog are printed as one line (exit 1); ``--debug`` shows the
traceback; argparse reports usage errors (exit 2).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from impactlog import __version__
from impactlog.errors import ImpactlogError

# Order is the order of `impactlog --help`. Add a command: a module in impactlog/commands/ + a name here.
COMMANDS = ("demo", "info", "robot", "convert", "view", "design", "simulate", "analyze")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command."""
    parser = argparse.ArgumentParser(
        prog="impactlog",
        description="Design and analyse impact motions of humanoid robots.",
    )
    parser.add_argument("--version", action="version", version=f"impactlog {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"impactlog.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"impactlog.commands.{name}":
                continue  # command not built yet
            raise
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ImpactlogError as exc:
        if args.debug:
            raise
        print(f"impactlog: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("impactlog: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `impactlog info ... | head`: the reader left; nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
