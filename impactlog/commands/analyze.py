"""``impactlog analyze INPUT... [--design MOTION] [--json | --markdown FILE] [--plots DIR]``: impact metrics."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from impactlog import names
from impactlog.commands.common import add_input_options
from impactlog.store import Trial

if TYPE_CHECKING:  # impactlog.analysis imports SciPy: imported in run(), not by `impactlog analyze --help`
    from impactlog.analysis import AnalysisParams, ImpactReport
    from impactlog.analysis.source import SourceOptions

# DetectionParams().min_peak_force_n, spelled here for the same reason; tests/test_cli.py checks they agree
MIN_FORCE_HELP_N = 5.0


def source_options(args: argparse.Namespace) -> SourceOptions:
    """The analysis options of the flags `analyze` and `catalog build` share (robot, sensor, tool, thresholds)."""
    from impactlog.analysis.source import SourceOptions

    return SourceOptions(
        robot=args.robot,
        no_robot=args.no_robot,
        sensor=args.sensor,
        tool=args.tool,
        tool_mass_kg=args.tool_mass,
        min_force_n=args.min_force,
        direction_check=not args.no_direction_check,
        lenient=args.lenient,
    )


def _params(args: argparse.Namespace) -> AnalysisParams:
    return source_options(args).params()


def analyze_path(
    path: str, args: argparse.Namespace, *, design: Trial | None = None, other: Trial | None = None
) -> tuple[ImpactReport, Trial, Any]:
    """The report of one INPUT, with the trial and the robot used (``design`` and ``other``: the
    opened --design and --no-contact, shared by every INPUT)."""
    from impactlog.analysis.source import analyze_source

    return analyze_source(
        path, source_options(args), design=design, design_offset_s=args.design_offset, no_contact=other
    )


def run(args: argparse.Namespace) -> int:
    """Analyse every INPUT; print a table, JSON, or write a Markdown report with plots."""
    from impactlog import parsers
    from impactlog.analysis import events_signal, format_markdown, format_text, trial_arrays
    from impactlog.analysis.events import merge_events
    from impactlog.design import load_design

    reports: list[ImpactReport] = []
    design = load_design(args.design, robot=args.robot) if args.design else None  # once for every INPUT
    other = parsers.read(args.no_contact, robot=args.robot, lenient=args.lenient) if args.no_contact else None
    for i, path in enumerate(args.inputs):
        report, trial, robot = analyze_path(path, args, design=design, other=other)
        reports.append(report)
        plot_dir = None
        if args.plots or args.markdown:
            plot_dir = (
                Path(args.plots)
                if args.plots
                else Path(args.markdown).with_suffix("").parent / (Path(args.markdown).stem + "_plots")
            )
            if len(args.inputs) > 1:
                plot_dir = plot_dir / f"{i + 1:02d}_{Path(path).name}"
        images: list[Path] = []
        if plot_dir is not None:
            from impactlog.analysis.plots import write_plots

            arr = trial_arrays(trial, robot=robot, sensor=args.sensor, tool=args.tool, params=_params(args))
            images = write_plots(report, arr, plot_dir)
        if args.events_out:
            out = Path(args.events_out)
            if len(args.inputs) > 1:
                out = out / Path(path).name
            with_events = trial.with_signals(list(trial))
            ev = merge_events(trial.get(names.EVENTS), events_signal(report.impacts, sensor=report.sensor))
            with_events.add(ev, replace_existing=True)
            with_events.save(out)
            print(f"wrote {out} (events: {len(report.impacts)} impacts)", file=sys.stderr)
        if args.markdown:
            md = Path(args.markdown)
            text = format_markdown(report, images, relative_to=md.parent)
            mode = "w" if i == 0 else "a"
            md.parent.mkdir(parents=True, exist_ok=True)
            with md.open(mode, encoding="utf-8") as fh:
                fh.write(("\n" if i else "") + text)
    if args.json:
        data = reports[0].to_dict() if len(reports) == 1 else {"reports": [r.to_dict() for r in reports]}
        print(json.dumps(data, indent=2, allow_nan=False))
    elif args.markdown:
        print(f"wrote {args.markdown}")
    else:
        print("\n\n".join(format_text(r) for r in reports))
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="find every impact and measure it (force, impulse, tool speed, ZMP); compare with the design",
        description="Find every impact in the wrist F/T signal of each INPUT (a saved trial or any log the parsers "
        "read) and report its duration, peak force, impulse, tool speed before/after, ZMP margin and "
        "delay; with --design compare the designed and the measured motion; with --no-contact compare "
        "the ZMP response with a run without the collision.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT")
    p.add_argument("--design", metavar="MOTION", help="designed motion: a saved trial, a task .toml, or a .pos file")
    p.add_argument(
        "--design-offset",
        type=float,
        metavar="S",
        default=None,
        help="designed t=0 on the measured clock [s] (default: aligned by the joint velocities)",
    )
    p.add_argument("--no-contact", metavar="RUN", help="a run of the same motion without the collision")
    p.add_argument("--sensor", default=None, help="F/T sensor (default: rhsensor, lhsensor, or the only wrench)")
    p.add_argument("--tool", default=None, help="robot tool whose speed is measured (default: the robot's first)")
    p.add_argument("--tool-mass", type=float, metavar="KG", default=None, help="tool mass for the energies [kg]")
    p.add_argument(
        "--min-force",
        type=float,
        metavar="N",
        default=None,
        help=f"smallest peak force reported as an impact [N] (default {MIN_FORCE_HELP_N})",
    )
    p.add_argument(
        "--no-direction-check",
        action="store_true",
        help="keep forces that pull the robot along the tool's motion (wrench logged as the force ON the tool)",
    )
    p.add_argument("--no-robot", action="store_true", help="do not use a robot model (force and ZMP signal only)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print the report as JSON (keys in the README)")
    out.add_argument("--markdown", metavar="FILE", help="write a Markdown report with PNG plots")
    p.add_argument("--plots", metavar="DIR", help="write PNG plots (force, ZMP with polygon, speed) into DIR")
    p.add_argument(
        "--events-out", metavar="DIR", help="save the trial with the impacts and phases added to its 'events' signal"
    )
    add_input_options(p)
    p.set_defaults(func=run)
