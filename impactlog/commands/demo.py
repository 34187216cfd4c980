"""``impactlog demo [--save demo.rrd] [--blueprint impact] [--speed X] [--at EVENT[:N]|SECONDS|none]``.

Shows the bundled sample in Rerun, opening on its first impact in 1/8 slow motion (``--at impact
--speed 0.125``; the time selection around the impact plays in a loop; ``--at none`` opens at the
start, paused).

Opens the sample in ``sample_logs/`` (a simulated hammer blow and the motion it was designed from)
with the impact layout. Where the samples are not there (an installed wheel), it makes the same
kind of data on the spot: the shipped robot's joint-space blow (``impactlog.simulate.blow``) run
through the MuJoCo simulator (``impactlog.simulate``). On a machine with no display it writes
``demo.rrd`` and says so in one line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from impactlog.commands.view import (
    add_view_options,
    finish_stream,
    layout_options,
    open_sink,
    serve_until_interrupted,
    stream_args,
)
from impactlog.errors import ViewerError
from impactlog.names import ROLE_DESIGNED
from impactlog.store import MANIFEST, Trial, is_trial_dir

DEMO_AT = "impact"
"""Where the demo opens without ``--at``: the first impact (``--at none``: the start, paused)."""
DEMO_SPEED = 0.125
"""The demo's default playback speed: 1/8 slow motion through the impact."""
SAMPLE_DIR = Path(__file__).resolve().parents[2] / "sample_logs"
"""``sample_logs/`` of a source checkout (absent from an installed wheel)."""


def find_samples(root: Path = SAMPLE_DIR) -> tuple[Path | None, Path | None]:
    """The sample trial directories: (measured or simulated, designed); None where there is none.

    Trial directories directly in ``root`` or one level below are considered, in name order; one
    whose name mentions "nail" is preferred for the measured side.
    """
    if not root.is_dir():
        return None, None
    dirs = sorted(
        p
        for p in [*root.iterdir(), *(q for d in root.iterdir() if d.is_dir() for q in d.iterdir())]
        if p.is_dir() and is_trial_dir(p)
    )
    measured: list[Path] = []
    designed: list[Path] = []
    for d in dirs:
        role = json.loads((d / MANIFEST).read_text()).get("role")
        (designed if role == ROLE_DESIGNED else measured).append(d)
    measured.sort(key=lambda p: ("nail" not in p.name.lower(), p.name))
    return (measured[0] if measured else None), (designed[0] if designed else None)


def demo_trials() -> tuple[list[Trial], str]:
    """The demo's trials and a one-line description of where they come from."""
    measured, designed = find_samples()
    if measured is not None:
        trials = [Trial.load(measured)] + ([Trial.load(designed)] if designed is not None else [])
        shown = ", ".join(str(p.relative_to(SAMPLE_DIR.parent)) for p in (measured, designed) if p is not None)
        return trials, f"sample: {shown}"
    # MuJoCo and the simulator (3.9 s at load 7) only without sample_logs/ (an installed wheel)
    from impactlog.robot import load_robot
    from impactlog.simulate import NailScene, SimulationOptions, simulate
    from impactlog.simulate.blow import simple_blow

    robot = load_robot()
    blow = simple_blow(robot)
    sim = simulate(
        robot,
        blow.motion,
        scene=NailScene(nail_point=blow.nail_point),
        options=SimulationOptions(blows=1, progress=False),
    )
    sim.sources = ["impactlog.simulate (simple_blow, 1 blow)"]
    blow.motion.sources = ["impactlog.simulate.blow.simple_blow"]
    return [sim, blow.motion], "no sample_logs/: simulated the shipped robot's hammer blow (impactlog.simulate) instead"


def run(args: argparse.Namespace) -> int:
    """Stream the demo trials to the viewer (or to demo.rrd without a display)."""
    # the library (Rerun, SciPy) here, not at the top: `impactlog demo --help` loads neither (see view)
    from impactlog import blueprints
    from impactlog.analysis import resolve_at
    from impactlog.stream import stream_trials

    trials, origin = demo_trials()
    at = None
    spec = DEMO_AT if args.at is None else args.at
    if spec.strip().lower() not in ("none", "off", ""):
        try:
            at = resolve_at(trials[0], spec)
        except ViewerError as exc:
            if args.at is not None:
                raise
            print(f"impactlog demo: not opening at the first impact: {exc}")
    layout = layout_options(args, at)
    bp = blueprints.get(args.blueprint, **layout)
    if args.save_blueprint:
        bp.save(blueprints.APPLICATION_ID, args.save_blueprint)
    rec, where = open_sink(args, recording_id="demo", blueprint=bp, fallback_save="demo.rrd")
    # the samples' designed motion is aligned by its joints (the demo has no --design-offset)
    summary = stream_trials(trials, recording=rec, design_offset_s=None, **stream_args(args))
    finish_stream(
        args, rec, summary, layout, f"impactlog demo: {origin}; {where}", None if at is None else (at, spec, "demo")
    )
    if args.serve:
        serve_until_interrupted()
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``impactlog demo`` (its parser, help line and description: ``impactlog.cli``)."""
    add_view_options(p)
    # the demo opens on the first impact in slow motion (--at none: from the start, paused)
    p.set_defaults(func=run, speed=DEMO_SPEED)
