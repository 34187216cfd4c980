"""``impactlog view INPUT... [--design MOTION] [--blueprint NAME] [--speed X] [--at EVENT[:N]|SECONDS]``.

Opens logs in Rerun. ``--at impact:2`` (or ``--at 0.655``) opens each recording at that event: the
layout's time panel selects a window around it and plays it in a loop (a Rerun 0.41 blueprint cannot
place the time cursor), and a viewer this command reaches (spawned, ``--connect``) gets its cursor
put exactly on the event, paused. The events are the trial's ``events`` signal, else those that
``impactlog.analysis`` detects.

Takes Rerun's standard flags (``--save FILE.rrd``, ``--connect [--url URL]``, ``--serve``,
``--headless``, ``--stdout``). Without any of them a viewer is spawned; on a machine with no
display the recording is written to ``<input>.rrd`` instead, with a one-line message.

The library (Rerun ~0.7 s, Pinocchio, SciPy) is imported inside the functions that run, not at the
top: ``impactlog view --help`` and ``impactlog demo --help`` then need none of it (0.57-0.70 s instead
of 0.8-0.9 s, measured when the layouts became lazy; tests/test_cli.py checks that none is loaded).
"""

from __future__ import annotations

import argparse
import atexit
import os
import signal
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from impactlog import blueprints, names, viewer
from impactlog import entities as E
from impactlog.commands.common import add_clock_option, add_input_options, add_rerun_args, add_viewer_address_args
from impactlog.errors import ViewerError

if TYPE_CHECKING:
    import rerun as rr

    from impactlog.analysis import TimeAt
    from impactlog.stream import StreamSummary

MAX_BLOWS = 12
"""Default of ``--max-blows`` (``impactlog.catalog.blows.DEFAULT_MAX_BLOWS``, spelled here so that ``--help``
does not import the catalog; tests/test_catalog_view.py checks they agree)."""
DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``RecordingStream.spawn()`` / ``connect_grpc()`` find the viewer by default."""


def seek_viewer(url: str | None, recording_id: str, t_s: float, *, timeout_s: float = 10.0) -> str:
    """Put the time cursor of a running viewer on ``t_s`` [s] of the recording ``recording_id``, paused.

    Uses Rerun's experimental ``ViewerClient``; waits up to ``timeout_s`` for the recording to arrive.

    Returns:
        A one-line note of what was done (or why not: a failure here never fails the command).
    """
    try:
        # rerun.experimental only to move a running viewer's cursor
        from rerun.experimental import ViewerClient

        client = ViewerClient.connect(url or DEFAULT_VIEWER_URL)
        deadline = time.monotonic() + timeout_s
        while True:
            state = client.get_state()
            recs = [
                r
                for r in state.recordings
                if recording_id in str(r.store_id) and any(t.name == E.TIMELINE for t in r.timelines)
            ]
            if recs:
                break
            if time.monotonic() > deadline:
                return (
                    f"the viewer at {url or DEFAULT_VIEWER_URL} did not show recording '{recording_id}' "
                    f"within {timeout_s:.0f} s: cursor not moved"
                )
            time.sleep(0.1)
        client.set_time(
            E.TIMELINE,
            duration=np.timedelta64(round(t_s * names.NS_PER_S), "ns"),
            play_state="paused",
            recording=recs[-1].store_id,
        )
        return f"time cursor at {t_s:.3f} s, paused"
    except Exception as exc:  # the viewer API is experimental: a failed seek only leaves the selection
        return f"could not move the viewer's time cursor ({type(exc).__name__}: {exc})"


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

    ``blueprint`` is the layout a live viewer (spawned, ``--connect``, ``--serve``) shows while the data
    arrive; a file or stdout gets none here: the caller sends the final layout, with the plots' y ranges,
    after the data (``impactlog.stream.send_layout``), so the file holds one blueprint.

    Returns:
        The recording and a one-line description of where it goes.
    """
    import rerun as rr  # here, not at the top: `impactlog view --help` need not load Rerun

    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id=recording_id)
    if args.stdout:
        rec.stdout()
        return rec, "stdout"
    if args.serve:
        served = viewer.serve_web_viewer(
            rec, blueprint=blueprint, bind=args.bind, grpc_port=args.grpc_port, web_port=args.web_port
        )
        atexit.register(served.stop)
        return rec, f"serving on {args.bind}: open {served.web_url} (gRPC {served.grpc_url})"
    if args.connect:
        rec.connect_grpc(args.url, default_blueprint=blueprint)
        return rec, f"connected to {args.url or 'the default viewer'}"
    if args.save is not None:
        rec.save(args.save)
        return rec, f"wrote {args.save}"
    if args.headless:
        return rec, "headless: nothing written"
    if not has_display():
        rec.save(str(fallback_save))
        msg = f"no display (DISPLAY/WAYLAND_DISPLAY unset): wrote {fallback_save} instead"
        return rec, f"{msg}; open it with `rerun {fallback_save}`"
    exe = viewer.find_viewer()
    if exe is None:
        rec.save(str(fallback_save))
        return (
            rec,
            f"no Rerun viewer executable (not beside {sys.executable}, not on PATH): wrote {fallback_save} instead",
        )
    served = viewer.spawn_viewer(rec, blueprint=blueprint, bind=args.bind, port=args.grpc_port, executable=exe)
    return rec, f"spawned a viewer on {args.bind}:{args.grpc_port}" if served.process else f"sent to {served.grpc_url}"


def add_scene_rate_option(p: argparse.ArgumentParser) -> None:
    """``--scene-rate HZ``: the highest rate of the 3-D scene (the plots of logged signals stay at full rate)."""
    p.add_argument(
        "--scene-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="highest rate of the 3-D scene and of what is computed from the motion (robots, arrows, "
        "ZMP, polygon, tool speed): every k-th sample, exact samples (default 200; 0 = every sample); "
        "the logged signals are plotted at their full rate",
    )


def stream_args(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of ``stream_trials`` from the view options (``add_view_options``)."""
    from impactlog.stream import scene_rate_hz  # Rerun: not for `--help` (see the module docstring)

    out: dict[str, Any] = {"scene_rate_hz": scene_rate_hz(args.scene_rate)}
    if args.force_scale is not None:
        out["force_scale"] = args.force_scale
    if args.torque_scale is not None:
        out["torque_scale"] = args.torque_scale
    return out


def close_sink(args: argparse.Namespace, rec: Any) -> None:
    """Flush the recording; disconnect it unless ``--serve`` keeps serving it."""
    rec.flush()
    if not args.serve:
        rec.disconnect()


def print_lines(head: str, lines: Iterable[str]) -> None:
    """``head``, then each line indented by two spaces (a command's summary)."""
    print(head)
    for line in lines:
        print(f"  {line}")


def at_note(args: argparse.Namespace, at: TimeAt, recording_id: str) -> str:
    """Move a reachable viewer's cursor to ``at`` (spawned or ``--connect``); the line to print."""
    sel = f"selection {at.selection_s[0]:.3f}-{at.selection_s[1]:.3f} s playing in a loop"
    if args.connect or (wants_spawn(args) and has_display()):
        url = args.url if args.connect else viewer.grpc_url(args.bind, args.grpc_port)
        return f"{at.label}; {sel}; " + seek_viewer(url, recording_id, at.t_s)
    return f"{at.label}; {sel} when opened (a blueprint cannot hold the cursor position)"


def layout_options(args: argparse.Namespace, at: TimeAt | None, **more: Any) -> dict[str, Any]:
    """The options of the ``--blueprint`` layout: ``--speed``, opening on ``at`` (a time selection around it,
    playing in a loop) when given, and ``more`` (``designed_only``)."""
    return {
        "speed": args.speed,
        "selection_s": None if at is None else at.selection_s,
        "focus_s": None if at is None else at.t_s,
        **more,
    }


def finish_stream(
    args: argparse.Namespace,
    rec: Any,
    summary: StreamSummary,
    layout: dict[str, Any],
    head: str,
    at: tuple[TimeAt, str, str] | None,
) -> None:
    """After ``stream_trials``: send the layout with the plots' y ranges (``send_layout``), close the sink
    (``close_sink``), print ``head`` and the stream's notes, and, for ``at`` = (the time, the ``--at``
    text, the recording id), where the recording opens (``at_note``)."""
    from impactlog.stream import send_layout  # Rerun: not for `--help` (see the module docstring)

    send_layout(rec, args.blueprint, summary.extents, **layout)  # with the plots' y ranges
    close_sink(args, rec)
    print_lines(head, summary.notes)
    if at is not None:
        print(f"  --at {at[1]}: {at_note(args, at[0], at[2])}")


def run(args: argparse.Namespace) -> int:
    """Open every INPUT (one recording each) with the chosen layout."""
    # the library (Rerun, Pinocchio, SciPy) here, not at the top: see the module docstring
    from impactlog import parsers
    from impactlog.analysis import resolve_at, with_detected_events
    from impactlog.design import load_design
    from impactlog.parsers.windows import use_windows
    from impactlog.robot import load_robot
    from impactlog.simulate import self_collision_pairs
    from impactlog.stream import stream_trials

    if args.catalog:
        return run_catalog(args)
    if args.where is not None:
        raise ViewerError("--where selects blows of a catalog: give it with --catalog CATALOG")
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
    design = load_design(args.design, robot=args.robot, collision_pairs=self_collision_pairs) if args.design else None
    if design is None and not args.at and len(args.inputs) == 1 and use_windows(args.inputs[0], None):
        return _view_windows(args)  # a long DataLogger set or MCAP bag: read and streamed in windows
    trials = [parsers.read(p, robot=args.robot, lenient=args.lenient, clock=args.clock) for p in args.inputs]
    robot = load_robot(args.robot) if args.robot else None
    ats = [resolve_at(t, args.at, robot=robot) if args.at else None for t in trials]  # errors before any output
    for path, trial, at in zip(args.inputs, trials, ats, strict=True):
        stem = Path(path.rstrip("/")).name.split(".")[0] or "recording"
        alone = design is None and trial.role == names.ROLE_DESIGNED  # the layouts then draw the designed robot
        layout = layout_options(args, at, **({"designed_only": True} if alone else {}))
        tbp = blueprints.get(args.blueprint, **layout)
        rec, where = open_sink(args, recording_id=stem, blueprint=tbp, fallback_save=f"{stem}.rrd")
        trial, events_note = with_detected_events(trial, robot=robot)
        if events_note:
            print(f"  {events_note}")
        summary = stream_trials(
            [trial], recording=rec, robot=robot, design=design, design_offset_s=args.design_offset, **stream_args(args)
        )
        finish_stream(args, rec, summary, layout, f"{path}: {where}", None if at is None else (at, args.at, stem))
    if args.serve:
        serve_until_interrupted()
    return 0


def _view_windows(args: argparse.Namespace) -> int:
    """One long log read and streamed in windows (``impactlog.stream.stream_log_windows``: memory bounded by
    a window), the impacts and phases detected window by window; the layout as for a log read whole."""
    # the library when the command runs, not for `--help`: impactlog.stream (Rerun, ~3 s)
    from impactlog.stream import RrdOptions, scene_rate_hz, stream_log_windows

    path = args.inputs[0]
    stem = Path(path.rstrip("/")).name.split(".")[0] or "recording"
    layout = layout_options(args, None)
    rec, where = open_sink(
        args, recording_id=stem, blueprint=blueprints.get(args.blueprint, **layout), fallback_save=f"{stem}.rrd"
    )
    opt = RrdOptions(
        robot=args.robot,
        lenient=args.lenient,
        force_scale=args.force_scale,
        torque_scale=args.torque_scale,
        scene_rate_hz=scene_rate_hz(args.scene_rate),
    )
    summary, _ = stream_log_windows(path, rec, opt, clock=args.clock, detect_events=True, progress=False)
    finish_stream(args, rec, summary, layout, f"{path}: {where}", None)
    if args.serve:
        serve_until_interrupted()
    return 0


def run_catalog(args: argparse.Namespace) -> int:
    """``--catalog CATALOG [--where SQL]``: the selected blows overlaid, time 0 = contact, one recording."""
    # the library when the command runs, not for `--help`: impactlog.catalog (~2 s), impactlog.stream (Rerun, ~3 s)
    from impactlog.catalog.blows import select_blows
    from impactlog.stream import send_layout
    from impactlog.stream.catalog_blows import stream_blows

    if args.inputs:
        raise ViewerError(
            f"--catalog shows the blows of a catalog; give no INPUT with it (found {', '.join(args.inputs)})"
        )
    sel = select_blows(args.catalog, args.where, limit=args.max_blows)
    bp = blueprints.get("blows", speed=args.speed, blows=[b.key for b in sel.blows])
    if args.save_blueprint:
        bp.save(blueprints.APPLICATION_ID, args.save_blueprint)
        print(f"wrote blueprint {args.save_blueprint}")
    rec, where = open_sink(args, recording_id="blows", blueprint=bp, fallback_save="blows.rrd")
    summary = stream_blows(sel, recording=rec, scene_rate_hz=stream_args(args)["scene_rate_hz"])
    send_layout(rec, "blows", summary.extents, speed=args.speed, blows=[b.key for b in sel.blows])
    close_sink(args, rec)
    more = f" (the first {len(sel.blows)}: --max-blows N for more)" if sel.matched > len(sel.blows) else ""
    print_lines(f"{args.catalog}: {sel.matched} blows match{more}; {where}", [*summary.labels, *summary.notes])
    if args.serve:
        serve_until_interrupted()
    return 0


def serve_until_interrupted() -> None:
    """Keep the process (and so the served web viewer) alive until Ctrl-C (or SIGTERM)."""
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # exit handlers stop the served viewer
    print("serving; press Ctrl-C to stop", flush=True)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        pass


def add_layout_options(p: argparse.ArgumentParser, *, layout: str, speed: str) -> None:
    """``--blueprint`` and ``--speed``, their help lines ``layout`` (the default is added) and ``speed``."""
    p.add_argument(
        "--blueprint",
        default=blueprints.DEFAULT,
        choices=blueprints.names(),
        help=f"{layout} (default {blueprints.DEFAULT})",
    )
    p.add_argument("--speed", type=float, default=blueprints.DEFAULT_SPEED, help=speed)


def add_rrd_options(p: argparse.ArgumentParser) -> None:
    """The ``.rrd`` options of ``impactlog convert``: layout, speed, design, one recording per input, jobs."""
    add_layout_options(p, layout=".rrd: embedded layout", speed=".rrd: default playback speed")
    p.add_argument(
        "--at",
        metavar="EVENT[:N]|SECONDS",
        default=None,
        help=".rrd: open at an event (impact:2) or a time (0.655): a looped time selection around it",
    )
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
    add_scene_rate_option(p)


def add_view_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``view`` and ``demo``: layout, speed, scales and Rerun's sink flags."""
    add_layout_options(
        p, layout="layout", speed="default playback speed, e.g. 0.125 for slow motion through the impact"
    )
    p.add_argument(
        "--force-scale",
        type=float,
        default=None,
        metavar="M_PER_N",
        help="force arrow length per newton [m/N] for every sensor (default: fitted per kind, feet and "
        "hands, so that the trial's longest arrow fits the view)",
    )
    p.add_argument(
        "--torque-scale",
        type=float,
        default=None,
        metavar="M_PER_NM",
        help="torque arrow length per newton metre [m/(N m)] for every sensor (default: fitted per kind)",
    )
    p.add_argument(
        "--at",
        metavar="EVENT[:N]|SECONDS",
        default=None,
        help="open at an event (impact:2 = the 2nd impact; any code of the events signal, or of the "
        "analysis: swing contact impact swing_back) or a time (0.655): a time selection around it "
        "plays in a loop, and a spawned/connected viewer's cursor is put there",
    )
    add_scene_rate_option(p)
    p.add_argument(
        "--save-blueprint",
        metavar="FILE.rbl",
        default=None,
        help="also write the layout as a .rbl file (rerun run.rrd FILE.rbl applies it)",
    )
    add_rerun_args(p)
    add_viewer_address_args(p)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog view`` (its parser, help line and description: ``impactlog.cli``)."""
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
    cat = p.add_argument_group("blows of a catalog (impactlog catalog build)")
    cat.add_argument(
        "--catalog",
        metavar="CATALOG",
        default=None,
        help="overlay the blows of a catalog, aligned at contact (time 0): wrist force, tool speed, ZMP, "
        "and a robot per blow (layout 'blows'; INPUT is not given)",
    )
    cat.add_argument(
        "--where",
        metavar="SQL",
        default=None,
        help="SQL condition selecting the blows (i. = impacts, t. = trials), e.g. "
        "\"i.tool_speed_before_mps > 1 AND t.role = 'measured'\"",
    )
    cat.add_argument(
        "--max-blows",
        type=int,
        default=MAX_BLOWS,
        metavar="N",
        help=f"show at most N blows, the first by source and blow number (default {MAX_BLOWS})",
    )
    add_view_options(p)
    add_input_options(p)
    add_clock_option(p)
    p.set_defaults(func=run)
