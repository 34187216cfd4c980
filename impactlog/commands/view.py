"""``impactlog view INPUT... [--design MOTION] [--blueprint NAME] [--speed X]``: open logs in Rerun.

Takes Rerun's standard flags (``--save FILE.rrd``, ``--connect [--url URL]``, ``--serve``,
``--headless``, ``--stdout``). Without any of them a viewer is spawned; on a machine with no
display the recording is written to ``<input>.rrd`` instead, with a one-line message.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import rerun as rr

from impactlog import blueprints
from impactlog.commands.common import add_input_options, open_input
from impactlog.errors import ViewerError
from impactlog.names import ROLE_DESIGNED
from impactlog.store import Trial


def has_display() -> bool:
    """True when a native viewer window can open (always on macOS/Windows; X11/Wayland on Linux)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def wants_spawn(args: argparse.Namespace) -> bool:
    """True when none of Rerun's sink flags was given (the default: spawn a viewer)."""
    return not (args.stdout or args.serve or args.connect or args.save is not None or args.headless)


def open_sink(
    args: argparse.Namespace, *, recording_id: str, blueprint: Any, fallback_save: str | Path
) -> tuple[rr.RecordingStream, str]:
    """A recording attached to the sink Rerun's flags choose (``rr.script_setup`` without globals).

    Returns:
        The recording and a one-line description of where it goes.
    """
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id=recording_id)
    if args.stdout:
        rec.stdout(default_blueprint=blueprint)
        return rec, "stdout"
    if args.serve:
        url = rec.serve_grpc(default_blueprint=blueprint)
        rr.serve_web_viewer(open_browser=False, connect_to=url)
        return rec, f"serving the web viewer (gRPC {url})"
    if args.connect:
        rec.connect_grpc(args.url, default_blueprint=blueprint)
        return rec, f"connected to {args.url or 'the default viewer'}"
    if args.save is not None:
        rec.save(args.save, default_blueprint=blueprint)
        return rec, f"wrote {args.save}"
    if args.headless:
        return rec, "headless: nothing written"
    if not has_display():
        rec.save(str(fallback_save), default_blueprint=blueprint)
        msg = f"no display (DISPLAY/WAYLAND_DISPLAY unset): wrote {fallback_save} instead"
        return rec, f"{msg}; open it with `rerun {fallback_save}`"
    rec.spawn(default_blueprint=blueprint)
    return rec, "spawned a viewer"


def load_design(path: str, robot: str | None) -> Trial:
    """The designed motion: a task file (``.toml``, run through the designer) or any trial/log."""
    p = Path(path)
    if p.suffix == ".toml":
        from impactlog.design import design_trial

        trial = design_trial(p, robot=robot)
    else:
        trial = open_input(p, robot=robot)
    if trial.role != ROLE_DESIGNED:
        trial.role = ROLE_DESIGNED
    return trial


def stream_args(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of ``stream_trials`` from the command line."""
    out: dict[str, Any] = {"design_offset_s": args.design_offset}
    if args.force_scale is not None:
        out["force_scale"] = args.force_scale
    if args.torque_scale is not None:
        out["torque_scale"] = args.torque_scale
    return out


def run(args: argparse.Namespace) -> int:
    """Open every INPUT (one recording each) with the chosen layout."""
    from impactlog.stream import stream_trials

    bp = blueprints.get(args.blueprint, speed=args.speed)
    if args.save_blueprint:
        bp.save(blueprints.APPLICATION_ID, args.save_blueprint)
        print(f"wrote blueprint {args.save_blueprint}")
        if not args.inputs:
            return 0
    if not args.inputs:
        raise ViewerError("nothing to view: give at least one INPUT (a log or a trial directory)")
    if len(args.inputs) > 1 and (args.save is not None or args.serve or args.stdout):
        raise ViewerError(
            f"--save/--serve/--stdout take one INPUT, found {len(args.inputs)}; "
            f"use `impactlog convert INPUT... -o OUT.rrd` for several files"
        )
    design = load_design(args.design, args.robot) if args.design else None
    trials = [open_input(p, robot=args.robot, lenient=args.lenient) for p in args.inputs]
    robot = None
    if args.robot:
        from impactlog.robot import load_robot

        robot = load_robot(args.robot)
    for path, trial in zip(args.inputs, trials, strict=True):
        stem = Path(path.rstrip("/")).name.split(".")[0] or "recording"
        rec, where = open_sink(args, recording_id=stem, blueprint=bp, fallback_save=f"{stem}.rrd")
        summary = stream_trials([trial], recording=rec, robot=robot, design=design, **stream_args(args))
        rec.flush()
        if not args.serve:
            rec.disconnect()
        print(f"{path}: {where}")
        for note in summary.notes:
            print(f"  {note}")
    if args.serve:
        print("serving; press Ctrl-C to stop")
        try:
            import time

            while True:
                time.sleep(1)
        except KeyboardInterrupt:
            pass
    return 0


def add_rrd_options(p: argparse.ArgumentParser) -> None:
    """The ``.rrd`` options of ``impactlog convert``: layout, speed, design, one recording per input, jobs."""
    p.add_argument(
        "--blueprint",
        default=blueprints.DEFAULT,
        choices=blueprints.names(),
        help=f".rrd: embedded layout (default {blueprints.DEFAULT})",
    )
    p.add_argument("--speed", type=float, default=blueprints.DEFAULT_SPEED, help=".rrd: default playback speed")
    p.add_argument("--design", metavar="MOTION", default=None, help=".rrd: the designed motion, drawn as a ghost")
    p.add_argument(
        "--design-offset",
        type=float,
        default=None,
        metavar="SECONDS",
        help=".rrd: shift of the designed motion (default: least squares on the joint velocities)",
    )
    p.add_argument(
        "--each",
        action="store_true",
        help=".rrd: every INPUT is its own log and recording; OUT a directory (one .rrd each) "
        "or a .rrd file (all recordings merged into it)",
    )
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="with --each: N worker processes")


def add_view_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``view`` and ``demo``: layout, speed, scales and Rerun's sink flags."""
    p.add_argument(
        "--blueprint",
        default=blueprints.DEFAULT,
        choices=blueprints.names(),
        help=f"layout (default {blueprints.DEFAULT})",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=blueprints.DEFAULT_SPEED,
        help="default playback speed, e.g. 0.125 for slow motion through the impact",
    )
    p.add_argument(
        "--force-scale",
        type=float,
        default=None,
        metavar="M_PER_N",
        help="force arrow length per newton [m/N] (default 0.001)",
    )
    p.add_argument(
        "--torque-scale",
        type=float,
        default=None,
        metavar="M_PER_NM",
        help="torque arrow length per newton metre [m/(N m)] (default 0.01)",
    )
    p.add_argument(
        "--save-blueprint",
        metavar="FILE.rbl",
        default=None,
        help="also write the layout as a .rbl file (rerun run.rrd FILE.rbl applies it)",
    )
    rr.script_add_args(p)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="show logs, simulations and designed motions in the Rerun viewer",
        description="Stream each INPUT (any log the parsers read, or a trial directory) to "
        "Rerun: the robot, force/torque arrows, ZMP/GCoM/support polygon, "
        "plots and events, with the designed motion as a ghost.",
    )
    p.add_argument("inputs", nargs="*", metavar="INPUT")
    p.add_argument(
        "--design",
        metavar="MOTION",
        default=None,
        help="the designed motion: a task file (.toml), a trial directory or a pattern file",
    )
    p.add_argument(
        "--design-offset",
        type=float,
        default=None,
        metavar="SECONDS",
        help="shift of the designed motion on the log's clock (default: least squares on the joint velocities)",
    )
    add_view_options(p)
    add_input_options(p)
    p.set_defaults(func=run)
