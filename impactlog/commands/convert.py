"""``impactlog convert INPUT... -o OUT [--to FORMAT] [--lenient] [--robot M]``: any log into any target.

OUT is a trial directory (default), an ``.mcap``, a ``.seq``, a ``.csv``/``.tsv``, a pattern basename
(``--to hrpsys-seq``), a DataLogger basename (``--to datalogger``) or a Rerun ``.rrd`` recording (written
by ``impactlog.stream.convert_to_rrd``).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from impactlog.commands.common import add_input_options, open_input
from impactlog.errors import FormatError
from impactlog.store import Trial


def read_inputs(paths: list[str], *, robot: str | None, lenient: bool, mapping: str | None) -> Trial:
    """One Trial from the inputs: one path (file, basename, trial directory) or several files of one set."""
    from impactlog import parsers

    if len(paths) == 1 and mapping is None:
        return open_input(paths[0], robot=robot, lenient=lenient)
    return parsers.read(paths if len(paths) > 1 else paths[0], robot=robot, lenient=lenient, mapping=mapping)


def run(args: argparse.Namespace) -> int:
    """Read the inputs, write OUT, print what was written."""
    from impactlog import parsers

    if getattr(args, "each", False):  # one recording per input (stream helper): OUT dir or merged .rrd
        from impactlog.stream import convert_each_to_rrd

        for p in convert_each_to_rrd(args.inputs, args.output, args, jobs=args.jobs):
            print(f"wrote {p}")
        return 0
    with warnings.catch_warnings():  # the notes are printed below; no second copy on stderr
        warnings.simplefilter("ignore", parsers.ParserWarning)
        trial = read_inputs(args.inputs, robot=args.robot, lenient=args.lenient, mapping=args.mapping)
    out = str(args.output)
    if out.endswith(".rrd") or args.to == "rrd":
        # --- .rrd output: the stream helper's converter (Rerun lives there, not in the parsers) ---
        try:
            from impactlog.stream import convert_to_rrd  # type: ignore[attr-defined]
        except ImportError as exc:
            raise FormatError(f"cannot write '{out}': the Rerun streamer is not available ({exc})") from exc
        written = convert_to_rrd([trial], Path(out), args)
        paths = [Path(p) for p in (written or [out])] if isinstance(written, list | tuple) else [Path(out)]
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


def add_parser(sub: argparse._SubParsersAction) -> None:
    from impactlog import parsers

    names = ", ".join(f["name"] for f in parsers.formats() if f["write"])
    p = sub.add_parser(
        "convert",
        help="convert logs and motions between formats",
        description="Read INPUT (a DataLogger basename or files, a pattern set, .seq, .mcap, .csv, a "
        "trial directory) and write OUT: a trial directory (default), .mcap, .seq, .csv, "
        ".rrd, or a basename with --to hrpsys-seq / --to datalogger.",
    )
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
    add_input_options(p)
    from impactlog.commands.view import add_rrd_options  # .rrd options (stream helper)

    add_rrd_options(p)
    p.set_defaults(func=run)
