"""The ``impactlog`` command: one entry point, one module per sub-command in ``impactlog.commands``.

Each command module defines ``add_arguments(parser)``, which registers its arguments and sets
``func(args) -> int``, on the parser made here from ``COMMANDS`` and ``DESCRIPTIONS``. Errors of
impactlog are printed as one line (exit 1); ``--debug`` shows the traceback; argparse reports usage
errors (exit 2).

Only the command that runs is imported: ``impactlog --help`` lists the commands from ``COMMANDS``
without importing any of them, and ``impactlog info ...`` imports ``impactlog.commands.info`` alone
(the command modules import Rerun, Pinocchio, SciPy or MuJoCo, ~0.2-0.7 s each, inside ``run``).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from impactlog import __version__
from impactlog.errors import ImpactlogError

# name -> the one line of `impactlog --help`, also the command's `help` (tests/test_cli.py checks the
# parsers carry it). Order is the order of the help. Add a command: a module in impactlog/commands/
# (`add_arguments(parser)`, `run(args)`) + a line here and one in DESCRIPTIONS.
COMMANDS: dict[str, str] = {
    "demo": "open the bundled sample (a simulated hammer blow) in the Rerun viewer",
    "info": "summarise a saved trial or a raw log",
    "robot": "describe a robot model: joints, limits, mass, half-sitting CoM, sensors, soles, tools",
    "convert": "convert logs and motions between formats",
    "view": "show logs, simulations and designed motions in the Rerun viewer",
    "design": "design an impact motion from a TOML task file and export it",
    "simulate": "simulate a designed motion in MuJoCo (closed loop) and record a trial",
    "analyze": "find every impact and measure it (force, impulse, tool speed, ZMP); compare with the design",
    "catalog": "a lab's archive: catalog every trial and impact under directories, query it with SQL, plot it",
    "optimize": "optimise an impact motion with the simulator in the loop (CMA-ES over the task's [optimize] table)",
}
# name -> the text of `impactlog NAME --help` below the usage; None: the command module's docstring,
# shown as written (a longer text with a task-file example).
DESCRIPTIONS: dict[str, str | None] = {
    "demo": (
        "Show the sample hammer blow with its designed motion as a ghost, the "
        "force/torque arrows, the ZMP and the plots. Without a display it writes "
        "demo.rrd instead."
    ),
    "info": (
        "Print the signals, columns, sample counts, rates, time span, units and "
        "metadata of each PATH (a saved trial directory or any log format read by "
        "impactlog.parsers)."
    ),
    "robot": (
        "Print the DOF, the joint table (name, axis, limits), the total mass, the CoM and waist "
        "height in half-sitting, and the sensor, sole and tool frames of a robot model."
    ),
    "convert": (
        "Read INPUT (a DataLogger basename or files, a pattern set, .seq, .mcap, .csv, a "
        "trial directory) and write OUT: a trial directory (default), .mcap, .seq, .csv, "
        ".rrd, or a basename with --to hrpsys-seq / --to datalogger."
    ),
    "view": (
        "Stream each INPUT (any log the parsers read, or a trial directory) to "
        "Rerun: the robot, force/torque arrows, ZMP/GCoM/support polygon, "
        "plots and events, with the designed motion as a ghost."
    ),
    "design": None,
    "simulate": (
        "Run MOTION_OR_TASK (a task .toml, designed on the fly, or a designed trial / pattern set) "
        "N times on the robot in MuJoCo, in the nailing scene, and record a 'simulated' trial: q dq tau q_ref, "
        "the four wrenches, IMU, base, ZMP, contact events, nail depth."
    ),
    "analyze": (
        "Find every impact in the wrist F/T signal of each INPUT (a saved trial or any log the parsers "
        "read) and report its duration, peak force, impulse, tool speed before/after, ZMP margin and "
        "delay; with --design compare the designed and the measured motion; with --no-contact compare "
        "the ZMP response with a run without the collision."
    ),
    "catalog": (
        "Build a catalog of every log under directories (any format impactlog reads): Parquet "
        "datasets trials, impacts (every metric of `impactlog analyze --json`) and errors, cached per source; "
        "query them with DuckDB SQL; plot two metrics. See docs/catalog.md."
    ),
    "optimize": None,
}


def command_of(argv: Sequence[str]) -> str | None:
    """The sub-command named in ``argv`` (the first word that is not an option), or None."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of the command line.

    Args:
        argv: the arguments it will parse. Only the command they name is imported and given its
            options; the others are listed by name and help line. None: every command in full.
    """
    parser = argparse.ArgumentParser(
        prog="impactlog",
        description="Design and analyse impact motions of humanoid robots.",
    )
    parser.add_argument("--version", action="version", version=f"impactlog {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = None if argv is None else command_of(argv)
    for name, line in COMMANDS.items():
        if argv is not None and name != wanted:
            sub.add_parser(name, help=line, add_help=False)  # listed, never parsed
            continue
        module = importlib.import_module(f"impactlog.commands.{name}")
        description = DESCRIPTIONS[name]
        p = sub.add_parser(
            name,
            help=line,
            description=module.__doc__ if description is None else description,
            formatter_class=argparse.RawDescriptionHelpFormatter if description is None else argparse.HelpFormatter,
        )
        module.add_arguments(p)
    return parser


def _note_once(show: Callable[..., None]) -> Callable[..., None]:
    """A ``warnings.showwarning`` that prints impactlog's warnings (ParserWarning and the other
    UserWarnings raised inside impactlog) as one ``note:`` line on stderr, each text once, without the
    Python source line; other warnings go to ``show``."""
    seen: set[str] = set()

    def note(message: Any, category: type[Warning], filename: str, lineno: int, *rest: Any, **kw: Any) -> None:
        if not (issubclass(category, UserWarning) and category.__module__.startswith("impactlog")):
            show(message, category, filename, lineno, *rest, **kw)
            return
        text = str(message)
        if text not in seen:
            seen.add(text)
            print(f"note: {text}", file=sys.stderr)

    return note


def _robot_options(args: argparse.Namespace) -> Any:
    """The ``--robot-mapping --strict --allow-outside-paths`` of a command as ``robot_options`` for its run."""
    if not hasattr(args, "robot_mapping"):
        return contextlib.nullcontext()
    # impactlog.robot (~0.5 s): only for a command that takes robot options
    from impactlog.robot.loader import robot_options

    return robot_options(
        mapping=args.robot_mapping, strict=bool(args.strict), allow_outside_paths=bool(args.allow_outside_paths)
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _note_once(warnings.showwarning)
            with _robot_options(args):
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
