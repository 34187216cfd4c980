"""``impactlog simulate MOTION_OR_TASK -o OUT [--blows N] [--no-nail] [--rate 200] [--datalogger BASENAME]
[--mcap FILE] [--seed S]``: run a designed motion in MuJoCo and record what the robot would log."""

from __future__ import annotations

import argparse
import time

from impactlog.commands.common import add_robot_options
from impactlog.errors import SimulationError
from impactlog.store import Trial


def run(args: argparse.Namespace) -> int:
    """Load the robot and the motion, simulate, write the outputs, print a summary."""
    # the library when the command runs, not for `--help`: impactlog.simulate (MuJoCo, ~2 s)
    from impactlog.robot import load_robot
    from impactlog.simulate import NailScene, SimulationOptions, simulate, summarize
    from impactlog.simulate.outputs import load_motion, write_datalogger, write_mcap

    inp = load_motion(args.motion, robot=load_robot(args.robot) if args.robot else None)
    robot = inp.robot if inp.robot is not None else load_robot()
    scene = inp.scene or NailScene()
    if args.nail_point is not None:
        scene = NailScene(nail_point=tuple(args.nail_point))
    if inp.scene is None and args.nail_point is None and not args.no_nail:
        print(
            f"note: '{args.motion}' does not say where the nail is; using {scene.nail_point} m "
            "(give --nail-point X Y Z)"
        )
    if args.no_nail:
        scene = scene.without_nail()
    options = SimulationOptions(
        blows=args.blows,
        rate_hz=args.rate,
        seed=args.seed,
        noise=not args.no_noise,
        start_s=_start_time(args.start, inp.motion),
        stabilizer=args.stabilizer == "on",
        self_collision=args.self_collision,
        swing_back=(args.swing_back or inp.swing_back).replace("-", "_"),
        progress=not args.quiet,
    )
    t0 = time.perf_counter()
    trial = simulate(robot, inp.motion, scene=scene, options=options)
    wall = time.perf_counter() - t0
    trial.sources = [inp.source]
    paths = [trial.save(args.output)]
    if args.datalogger:
        paths += write_datalogger(trial, args.datalogger, robot=robot)
    if args.mcap:
        paths += write_mcap(trial, args.mcap)
    for line in summarize(trial).lines(wall):
        print(line)
    for p in paths:
        print(f"wrote {p}")
    return 0


def _start_time(text: str, motion: Trial) -> float:
    """``--start``: seconds, or the name of an event of the motion (its first occurrence)."""
    # the library when the command runs, not for `--help`: impactlog.simulate (MuJoCo, ~2 s)
    from impactlog.simulate import event_times

    try:
        return float(text)
    except ValueError:
        pass
    times = event_times(motion, text)
    if times.size == 0:
        ev = motion.get("events")
        codes = ", ".join(ev.attrs.get("codes", [])) if ev is not None else ""
        raise SimulationError(
            f"--start {text!r}: not a time in seconds nor an event of the motion; its events: {codes or '(none)'}"
        )
    return float(times[0])


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog simulate`` (its parser, help line and description: ``impactlog.cli``)."""
    p.add_argument("motion", metavar="MOTION_OR_TASK")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="trial directory to write")
    p.add_argument("--blows", type=int, default=1, metavar="N", help="repetitions of the motion (default 1)")
    p.add_argument("--no-nail", action="store_true", help="no nail and no block: the swing in the air")
    p.add_argument("--rate", type=float, default=200.0, metavar="HZ", help="recording rate (default 200)")
    p.add_argument(
        "--datalogger",
        default=None,
        metavar="BASENAME",
        help="also write hrpsys-simulator DataLogger files BASENAME.<robot>(Robot)0_q ...",
    )
    p.add_argument("--mcap", default=None, metavar="FILE", help="also write a ROS 2 MCAP file")
    p.add_argument(
        "--start",
        default="0",
        metavar="S|EVENT",
        help="motion time to start from, in s or an event name such as impact_start (default 0)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the sensor noise (default 0)")
    p.add_argument("--no-noise", action="store_true", help="no sensor noise")
    p.add_argument(
        "--nail-point",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="nail head position in the world [m] (default: the task's impact target)",
    )
    p.add_argument("--robot", default=None, metavar="MODEL", help="robot model (default: the task's robot, else tetsu)")
    add_robot_options(p)
    p.add_argument(
        "--stabilizer",
        choices=("on", "off"),
        default="on",
        help="the balance controller (hrpsys Stabilizer class: TPCC + ankle damping control) in the loop (default on)",
    )
    p.add_argument(
        "--swing-back",
        choices=("on-contact", "timed"),
        default=None,
        help="start the swing-back when the wrist F/T detects the contact, or at the designed time "
        "(default: the task's [swing_back] trigger, else timed)",
    )
    p.add_argument(
        "--self-collision",
        choices=("contact", "report", "off"),
        default="contact",
        help="the links collide (contact), their contacts are only reported as events (report), or off",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
