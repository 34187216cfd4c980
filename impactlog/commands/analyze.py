"""``impactlog analyze INPUT... [--design MOTION] [--json | --markdown FILE] [--plots DIR]``: impact metrics."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from impactlog.commands.common import add_clock_option, add_input_options

if TYPE_CHECKING:  # impactlog.analysis imports SciPy: imported in run(), not by `impactlog analyze --help`
    from impactlog.analysis.source import SourceOptions

# DetectionParams().min_peak_force_n, spelled here for the same reason; tests/test_cli.py checks they agree
MIN_FORCE_HELP_N = 5.0


def source_options(args: argparse.Namespace) -> SourceOptions:
    """The analysis options of the flags `analyze` and `catalog build` share (robot, sensor, tool, thresholds)."""
    from impactlog.analysis.source import SourceOptions  # SciPy: not for `--help` (see run)

    return SourceOptions(
        robot=args.robot,
        no_robot=args.no_robot,
        sensor=args.sensor,
        tool=args.tool,
        tool_mass_kg=args.tool_mass,
        min_force_n=args.min_force,
        direction_check=not args.no_direction_check,
        lenient=args.lenient,
        clock=args.clock,
    )


def run(args: argparse.Namespace) -> int:
    """Analyse every INPUT; print a table, JSON, or write a Markdown report with plots."""
    # the library here, not at the top: `impactlog analyze --help` loads no numeric library (the
    # analysis, 2.5 s at load 7; tests/test_cli.py checks it)
    from impactlog import parsers
    from impactlog.analysis import format_text
    from impactlog.analysis.outputs import AnalyzeOptions, analyze_inputs

    design = None
    if args.design:
        # the designer and the simulator (MuJoCo) only with --design: 1.0 s of imports otherwise (the
        # 10-min analyze: 0.96 s less CPU, `python -c 'import impactlog.design, impactlog.simulate'`
        # 1.02 s alone at load 1.2; issue 22)
        from impactlog.design import load_design
        from impactlog.simulate import self_collision_pairs

        design = load_design(args.design, robot=args.robot, collision_pairs=self_collision_pairs)
    options = AnalyzeOptions(
        source=source_options(args),
        design=design,
        design_offset_s=args.design_offset,
        no_contact=parsers.read(args.no_contact, robot=args.robot, lenient=args.lenient, clock=args.clock)
        if args.no_contact
        else None,
        plots_dir=args.plots or None,
        markdown=args.markdown or None,
        events_out=args.events_out or None,
    )
    reports = analyze_inputs(args.inputs, options, note=lambda line: print(line, file=sys.stderr))
    if args.json:
        data = reports[0].to_dict() if len(reports) == 1 else {"reports": [r.to_dict() for r in reports]}
        print(json.dumps(data, indent=2, allow_nan=False))
    elif args.markdown:
        print(f"wrote {args.markdown}")
    else:
        print("\n\n".join(format_text(r) for r in reports))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog analyze`` (its parser, help line and description: ``impactlog.cli``)."""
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
    add_clock_option(p)
    p.set_defaults(func=run)
