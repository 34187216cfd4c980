"""Recordings in ``.rrd`` files: written under a temporary name and renamed, one input or many.

``convert_to_rrd`` writes trials with a layout (``RrdOptions``: blueprint, speed, where to open,
a designed motion as the ghost, arrow scales, scene rate); ``convert_each_to_rrd`` does it for many
inputs (in worker processes), into a directory or merged into one file.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np
import rerun as rr
import rerun_cli
from tqdm import tqdm

from impactlog import blueprints, names, parsers
from impactlog.analysis.time_at import resolve_at
from impactlog.design.load import load_design
from impactlog.errors import ViewerError
from impactlog.robot import load_robot
from impactlog.simulate import self_collision_pairs
from impactlog.store import Signal, Trial
from impactlog.stream.scene_rate import SCENE_RATE_HZ
from impactlog.stream.trials import stream_trials

if TYPE_CHECKING:
    import rerun.blueprint as rrb

    from impactlog.robot import RobotModel
    from impactlog.stream.trials import StreamSummary


class Drawing(TypedDict):
    """What ``stream_trials`` and ``stream_windows`` take of ``RrdOptions`` (``RrdOptions.drawing``)."""

    force_scale: float | None
    torque_scale: float | None
    scene_rate_hz: float | None
    full: bool


@dataclass(frozen=True)
class RrdOptions:
    """How ``convert_to_rrd`` writes a recording (every field has the viewer's default).

    Args:
        blueprint: the layout embedded as the default (``impactlog.blueprints.names()``).
        speed: its default playback speed (1 = real time).
        at: open at an event (``impact:2``) or a time (``0.655`` s): a looped time selection around it
            (``impactlog.analysis.resolve_at``); None: from the start, paused.
        design: a designed motion drawn as the ghost: a task file, a motion file (see
            ``impactlog.design.read_design``) or a Trial; None: none (the ghost shows ``q_ref``).
        design_offset_s: shift of the designed motion on the log's clock [s]; None: aligned by the
            joint velocities.
        force_scale: force arrow length per newton [m/N]; None: fitted per kind of sensor to the trial.
        torque_scale: torque arrow length per newton metre [m/(N m)]; None: fitted likewise.
        scene_rate_hz: highest rate of the 3-D scene [Hz]; None: every sample
            (``impactlog.stream.scene_rate_hz`` turns ``--scene-rate`` into this).
        robot: the robot model: a RobotModel, a shipped name or a model path; None: the trial's robot.
            ``convert_each_to_rrd`` with several jobs needs a name or a path (sent to the workers).
        lenient: ``convert_each_to_rrd``: read damaged inputs leniently (rows skipped, counted).
        window_s: ``convert_log_to_rrd``: read and stream a log in windows of this many seconds (bounded
            memory; ``impactlog.stream.windows``); None: DataLogger sets from 64 MB
            (``parsers.windows.use_windows``); 0: never.
        full: what a review does without too (``stream_trials``' ``full``: the commanded ghost, the joint
            error at every sample).
    """

    blueprint: str = blueprints.DEFAULT
    speed: float = blueprints.DEFAULT_SPEED
    at: str | None = None
    design: str | os.PathLike[str] | Trial | None = None
    design_offset_s: float | None = None
    force_scale: float | None = None
    torque_scale: float | None = None
    scene_rate_hz: float | None = SCENE_RATE_HZ
    robot: str | os.PathLike[str] | RobotModel | None = None
    lenient: bool = False
    window_s: float | None = None
    full: bool = False

    def drawing(self) -> Drawing:
        """The keywords of the streamer (``stream_trials``, ``stream_windows``) these options set."""
        return Drawing(
            force_scale=self.force_scale,
            torque_scale=self.torque_scale,
            scene_rate_hz=self.scene_rate_hz,
            full=self.full,
        )

    def layout(self, at: Any = None) -> dict[str, Any]:
        """The keywords of the layout (``blueprints.get``) these options set: the speed, and with ``at`` (the
        ``--at`` resolved: ``analysis.resolve_at``) the time selection around it and its time."""
        kw: dict[str, Any] = {"speed": float(self.speed)}
        if at is not None:
            kw |= {"selection_s": at.selection_s, "focus_s": at.t_s}
        return kw


def convert_log_to_rrd(
    path: str | os.PathLike[str],
    out: str | Path,
    options: RrdOptions | None = None,
    *,
    mapping: Any = None,
    clock: str | None = None,
) -> tuple[Path, list[str]]:
    """Read the log ``path`` and write it to the ``.rrd`` file ``out``: in time windows (memory bounded by a
    window: ``impactlog.stream.windows``) when it is a DataLogger set or an MCAP bag of at least 64 MB
    or ``options.window_s`` asks for it, and the options need no whole log (no design); else read
    whole and written by ``convert_to_rrd``. ``mapping``, ``clock``: as for ``impactlog.parsers.read``.
    Either way the layout is the same: sent after the data with the plots' y ranges, and with ``at`` the
    time window around the event (in windows: the log's events, else those detected in each window).

    Returns:
        ``out`` and the notes of the read (skipped lines, assumptions), one line each.
    """
    # the windowed readers (~0.8 s) only for a log that may be read in windows
    from impactlog.parsers.windows import use_windows

    opt = RrdOptions() if options is None else options
    out = Path(out)
    if opt.design is not None or not use_windows(path, opt.window_s):
        trial = parsers.read(path, robot=opt.robot, lenient=opt.lenient, mapping=mapping, clock=clock)
        return convert_to_rrd([trial], out, opt), list(trial.notes)
    with rrd_file(out, out.stem, None) as rec:
        summary, notes = stream_log_windows(path, rec, opt, mapping=mapping, clock=clock, detect_events=bool(opt.at))
        # where to open, from what was streamed (the log's span, the events drawn)
        at = resolve_at(_span_trial(summary), opt.at) if opt.at else None
        send_layout(rec, opt.blueprint, summary.extents, **opt.layout(at))
    return out, notes


def stream_log_windows(
    path: str | os.PathLike[str],
    rec: rr.RecordingStream,
    opt: RrdOptions,
    *,
    mapping: Any = None,
    clock: str | None = None,
    detect_events: bool = False,
    progress: bool = True,
) -> tuple[StreamSummary, list[str]]:
    """Read the log ``path`` in windows of ``opt.window_s`` (default ``parsers.windows.WINDOW_S``) and send
    it to ``rec`` (``impactlog.stream.windows.stream_windows``; ``convert_log_to_rrd``'s and ``impactlog
    view``'s route for long logs): first the F/T sensors over the whole log (the arrows' scales), then
    every window with its margins. ``detect_events``: as for ``stream_windows``.

    Returns:
        The ``StreamSummary`` and the notes of the read, each once.
    """
    # the windowed readers and streamer only for a log read in windows
    from impactlog.parsers.windows import MARGIN_S, WINDOW_S, read_windows, read_wrench_peaks
    from impactlog.stream.windows import is_wrench_port, log_wrench_peaks, stream_windows

    window_s = float(opt.window_s) if opt.window_s else WINDOW_S
    robot = _robot_model(opt.robot)
    if robot is None:
        robot = load_robot(parsers.resolve_robot(None).robot or "tetsu")
    read = {
        "robot": opt.robot if opt.robot is not None else robot,
        "lenient": opt.lenient,
        "mapping": mapping,
        "clock": clock,
    }
    peaks = None
    if opt.force_scale is None or opt.torque_scale is None:  # arrows fitted to the whole log: its F/T ports first
        peaks = log_wrench_peaks(robot, read_wrench_peaks(path, window_s=window_s, ports=is_wrench_port, **read))
    notes: list[str] = []

    def windows() -> Any:
        for w in read_windows(path, window_s=window_s, margin_s=MARGIN_S, **read):
            notes.extend(n for n in w.trial.notes if n not in notes)
            yield w

    summary = stream_windows(
        windows(),
        recording=rec,
        robot=robot,
        peaks=peaks,
        progress=progress,
        detect_events=detect_events,
        **opt.drawing(),
    )
    return summary, notes


def _span_trial(summary: Any) -> Trial:
    """A trial holding what ``resolve_at`` needs of a log streamed in windows: its events (``summary.events``)
    and its span (two samples of a signal ``span``)."""
    t0, t1 = summary.span_ns
    span = Signal("span", np.array([t0, max(t1, t0 + 1)], dtype=np.int64), np.zeros((2, 1)), ("t",))
    signals = [span] if summary.events is None else [span, summary.events]
    return Trial(signals={s.name: s for s in signals})


def convert_to_rrd(trials: Sequence[Trial], out: str | Path, options: RrdOptions | None = None) -> Path:
    """Write ``trials`` (a measured one and optionally a designed one) to the ``.rrd`` file ``out``.

    ``options.blueprint`` is embedded as the default layout. The file is written to a temporary name
    and renamed, so a failure leaves nothing behind.

    Args:
        trials: the trials of one recording.
        out: the ``.rrd`` path; its stem is the recording id.
        options: layout, where to open, the designed motion, scales, scene rate, robot (see
            ``RrdOptions``); None: the defaults.

    Returns:
        ``out``.
    """
    opt = RrdOptions() if options is None else options
    out = Path(out)
    # --at EVENT[:N]|SECONDS: open there (a looped time selection)
    at = resolve_at(trials[0], opt.at) if opt.at and trials else None
    trials = list(trials)
    designed_only = opt.design is None and all(t.role == names.ROLE_DESIGNED for t in trials)
    alone = {"designed_only": True} if designed_only else {}  # the layouts that draw a robot take it
    blueprints.get(opt.blueprint, speed=float(opt.speed), **alone)  # a bad layout option fails before any work
    robot = _robot_model(opt.robot)
    if opt.design is not None:
        trials.append(
            opt.design
            if isinstance(opt.design, Trial)
            else load_design(opt.design, robot=robot, collision_pairs=self_collision_pairs)
        )
    with rrd_file(out, out.stem, None) as rec:
        summary = stream_trials(
            trials,
            recording=rec,
            robot=robot,
            design_offset_s=opt.design_offset_s,
            **opt.drawing(),
        )
        send_layout(rec, opt.blueprint, summary.extents, **opt.layout(at), **alone)
    return out


def send_layout(
    rec: rr.RecordingStream, name: str, extents: Mapping[str, tuple[float, float]], **opts: Any
) -> rrb.Blueprint:
    """Send the layout ``name`` built with ``opts`` and the y ranges of what was streamed (``extents``:
    ``StreamSummary.extents``) to ``rec`` as its default and active blueprint, once the data are sent (a
    layout written before them cannot know the plots' ranges). Returns the blueprint."""
    bp = blueprints.get(name, y_extents=extents, **opts)
    rec.send_blueprint(bp, make_active=True, make_default=True)
    return bp


@contextmanager
def rrd_file(out: str | Path, recording_id: str, blueprint: Any) -> Iterator[rr.RecordingStream]:
    """A recording written to the ``.rrd`` file ``out`` with ``blueprint`` as its default layout (None: none
    yet; ``send_layout`` sends it after the data).

    The file is written under a temporary name and renamed when the block ends without error, so a
    failure leaves nothing behind (and an older file of that name untouched).
    """
    out = Path(out)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id=recording_id)
    try:
        rec.save(str(tmp), default_blueprint=blueprint)
        yield rec
        rec.flush()
        rec.disconnect()
        os.replace(tmp, out)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise


def design_preview(
    trial: Trial, path: str | Path | None = None, *, recording_id: str = "design", recording: Any = None
) -> list[Path]:
    """The Rerun preview of a designed trial with the ``design`` layout: into ``recording`` if given,
    else into the ``.rrd`` file ``path`` (``impactlog.design.export.write_outputs``' ``preview``). It opens
    at the design's impact (``--at impact``: 100 ms ticks, the zero-length impact a visible tick) when the
    design has that event.

    Returns:
        ``[path]`` when a file was written, else ``[]``.

    Raises:
        ViewerError: neither a path nor a recording.
    """
    if recording is None and path is None:
        raise ViewerError("design preview: give a .rrd path or a recording")
    layout: dict[str, Any] = {}
    if trial.get(names.EVENTS) is not None:
        try:
            at = resolve_at(trial, "impact")
            layout = {"selection_s": at.selection_s, "focus_s": at.t_s}
        except ViewerError:
            layout = {}  # no impact event: from the start
    if recording is not None:
        summary = stream_trials([trial], recording=recording)
        send_layout(recording, "design", summary.extents, **layout)
        return []
    p = Path(str(path))
    with rrd_file(p, recording_id, None) as rec:
        summary = stream_trials([trial], recording=rec)
        send_layout(rec, "design", summary.extents, **layout)
    return [p]


def _convert_one(path: str, out: str, options: RrdOptions, clock: str | None = None) -> str:
    """One input -> one ``.rrd`` (a worker of ``convert_each_to_rrd``; long logs in windows)."""
    return str(convert_log_to_rrd(path, out, options, clock=clock)[0])


def convert_each_to_rrd(
    inputs: Sequence[str],
    out: str | Path,
    options: RrdOptions | None = None,
    *,
    jobs: int = 1,
    clock: str | None = None,
) -> list[Path]:
    """Convert every input (a log or a trial directory) to its own recording.

    Args:
        inputs: the inputs, one recording each (recording id = the input's file stem).
        out: a directory (created): one ``<stem>.rrd`` per input; or a ``.rrd`` path: every
            recording merged into that one file (``rerun rrd merge``; the viewer lists them).
        options: the options of ``convert_to_rrd`` (and ``lenient`` for reading the inputs).
        jobs: worker processes (inputs are independent).
        clock: the MCAP clock of every input (``impactlog.parsers.read``'s ``clock``; ``header`` or
            ``log`` for an input of another format is a FormatError).

    Raises:
        ViewerError: two inputs with the same stem, or the merge fails (its message is included).
    """
    opt = RrdOptions() if options is None else options
    out = Path(out)
    merged = out.suffix == ".rrd"
    stems = [Path(str(p).rstrip("/")).name.split(".")[0] or "recording" for p in inputs]
    dupes = sorted({s for s in stems if stems.count(s) > 1})
    if dupes:
        raise ViewerError(f"inputs with the same name would write the same recording: {', '.join(dupes)}")
    with tempfile.TemporaryDirectory(prefix="impactlog-rrd-", dir=out.parent if merged else None) as tmp:
        target = Path(tmp) if merged else out
        target.mkdir(parents=True, exist_ok=True)
        outs = [str(target / f"{s}.rrd") for s in stems]
        bar = tqdm(total=len(inputs), unit="file", disable=len(inputs) < 2, desc="rrd")
        if jobs > 1 and len(inputs) > 1:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(_convert_one, str(p), o, opt, clock) for p, o in zip(inputs, outs, strict=True)]
                for f in futures:
                    f.result()
                    bar.update()
        else:
            for p, o in zip(inputs, outs, strict=True):
                _convert_one(str(p), o, opt, clock)
                bar.update()
        bar.close()
        if not merged:
            return [Path(o) for o in outs]
        exe = Path(rerun_cli.__file__).parent / "rerun"
        part = out.with_name(f".{out.name}.{os.getpid()}.part")
        res = subprocess.run([str(exe), "rrd", "merge", *outs, "-o", str(part)], capture_output=True, text=True)
        if res.returncode != 0:
            part.unlink(missing_ok=True)
            raise ViewerError(f"rerun rrd merge failed for {out}: {res.stderr.strip().splitlines()[-1:]}")
        os.replace(part, out)
        return [out]


def _robot_model(robot: str | os.PathLike[str] | RobotModel | None) -> RobotModel | None:
    """The RobotModel of ``RrdOptions.robot`` (a name or path is loaded)."""
    if robot is None or not isinstance(robot, str | os.PathLike):
        return robot
    return load_robot(os.fspath(robot))
