"""``impactlog convert INPUT... -o OUT [--to FORMAT] [--lenient] [--robot M]``: any log into any target.

OUT is a trial directory (default), an ``.mcap``, a ``.seq``, a ``.csv``/``.tsv``, a pattern basename
(``--to hrpsys-seq``), a DataLogger basename (``--to datalogger``) or a Rerun ``.rrd`` recording (written
by ``impactlog.stream.convert_to_rrd`` with ``RrdOptions`` from the command line).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from impactlog.commands.common import add_clock_option, add_input_options
from impactlog.commands.view import add_rrd_options
from impactlog.errors import FormatError

if TYPE_CHECKING:
    from impactlog.stream import RrdOptions


def rrd_options(args: argparse.Namespace) -> RrdOptions:
    """``convert``'s ``.rrd`` options (``add_rrd_options``) as the streamer's ``RrdOptions``."""
    # the library when the command runs, not for `--help`: impactlog.stream (Rerun, ~3 s)
    from impactlog.stream import RrdOptions, scene_rate_hz

    return RrdOptions(
        blueprint=args.blueprint,
        speed=args.speed,
        at=args.at,
        design=args.design,
        design_offset_s=args.design_offset,
        scene_rate_hz=scene_rate_hz(args.scene_rate),
        robot=args.robot,
        lenient=args.lenient,
        window_s=getattr(args, "window", None),
        full=bool(getattr(args, "full", False)),
    )


def run(args: argparse.Namespace) -> int:
    """Read the inputs, write OUT, print what was written."""
    # the library here, not at the top: `impactlog convert --help` loads neither Rerun nor the readers'
    # numerics (tests/test_cli.py)
    from impactlog import parsers

    if args.each:  # one recording per input: OUT a directory or a merged .rrd
        # the library when the command runs, not for `--help`: impactlog.stream (Rerun, ~3 s)
        from impactlog.stream import convert_each_to_rrd

        for p in convert_each_to_rrd(args.inputs, args.output, rrd_options(args), jobs=args.jobs, clock=args.clock):
            print(f"wrote {p}")
        return 0
    out = str(args.output)
    if (out.endswith(".rrd") or args.to == "rrd") and len(args.inputs) == 1:
        from impactlog.stream import convert_log_to_rrd  # long logs in windows, at bounded memory

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", parsers.ParserWarning)
            path, notes = convert_log_to_rrd(
                args.inputs[0], Path(out), rrd_options(args), mapping=args.mapping, clock=args.clock
            )
        for note in notes:
            print(f"note: {note}")
        print(f"wrote {path}")
        return 0
    if len(args.inputs) == 1 and _writes_trial(out, args.to) and args.robot_prefix is None:
        # the library when the command runs, not for `--help`: the windowed readers (~0.8 s)
        from impactlog.parsers.windows import save_trial_windows, use_windows

        if use_windows(args.inputs[0], getattr(args, "window", None)):  # a long log: bounded memory
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", parsers.ParserWarning)
                path, notes = save_trial_windows(
                    args.inputs[0],
                    out,
                    window_s=args.window,
                    robot=args.robot,
                    lenient=args.lenient,
                    mapping=args.mapping,
                    clock=args.clock,
                )
            for note in notes:
                print(f"note: {note}")
            print(f"wrote {path}")
            return 0
    with warnings.catch_warnings():  # the notes are printed below; no second copy on stderr
        warnings.simplefilter("ignore", parsers.ParserWarning)
        trial = parsers.read(
            args.inputs if len(args.inputs) > 1 else args.inputs[0],
            robot=args.robot,
            lenient=args.lenient,
            mapping=args.mapping,
            clock=args.clock,
        )
    if out.endswith(".rrd") or args.to == "rrd":
        from impactlog.stream import convert_to_rrd  # Rerun lives in the streamer, not in the parsers

        paths = [convert_to_rrd([trial], Path(out), rrd_options(args))]
    else:
        options = {}
        if args.robot_prefix is not None:
            if args.to != "datalogger":
                raise FormatError("--robot-prefix only applies to --to datalogger")
            options["robot_prefix"] = args.robot_prefix
        paths = parsers.write(trial, out, format=args.to, **options)
    for note in trial.notes:
        print(f"note: {note}")
    for p in paths:
        print(f"wrote {p}")
    return 0


def _writes_trial(out: str, to: str | None) -> bool:
    """Whether ``parsers.write`` writes ``out`` (with ``--to``) as a trial directory."""
    # the library when the command runs, not for `--help`: each format's reader loads with it
    from impactlog import parsers

    if to is not None:
        return to == "trial"
    ext = Path(out).suffix.lstrip(".").lower()
    return not any(ext and ext in f["extensions"] for f in parsers.formats())


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog convert`` (its parser, help line and description: ``impactlog.cli``)."""
    # the library when the command runs, not for `--help`: each format's reader loads with it
    from impactlog import parsers

    names = ", ".join(f["name"] for f in parsers.formats() if f["write"])
    p.add_argument("inputs", nargs="+", metavar="INPUT")
    p.add_argument("-o", "--output", required=True, metavar="OUT")
    p.add_argument("--to", default=None, metavar="FORMAT", help=f"output format: {names}, rrd (default: from OUT)")
    p.add_argument("--mapping", default=None, metavar="TOML", help="topic / column mapping for MCAP and tables")
    p.add_argument(
        "--robot-prefix",
        default=None,
        metavar="RTC",
        help="RobotHardware instance name for --to datalogger (default RobotHardware0)",
    )
    p.add_argument(
        "--window",
        type=float,
        default=None,
        metavar="SECONDS",
        help="to .rrd or a trial directory: read (and stream) the log in windows of SECONDS (bounded memory; "
        "default: DataLogger sets and MCAP bags from 64 MB, 30 s windows); 0: read it whole",
    )
    p.add_argument(
        "--full",
        action="store_true",
        help="to .rrd: also the commanded joints (q_ref) as a ghost robot when no --design is given, and the "
        "joint error at every sample (default: at the scene rate; logged signals are always at their own rate)",
    )
    add_input_options(p)
    add_clock_option(p)
    add_rrd_options(p)
    p.set_defaults(func=run)
