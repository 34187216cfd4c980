"""A long log into one recording window by window: memory bounded by a window, not by the log.

``stream_windows`` runs ``stream_trials``' stages of a measured trial once per ``TrialWindow``
(``impactlog.parsers.windows``). Each window's trial carries a margin of samples on both sides; the
stages derive from all of it (the ZMP's low-pass, velocities, what changed, trails) and send only the
rows inside the window (``StreamContext.window``), so the recording holds what the whole log would
give. Two things are made global before the first window: the arrow scales (a first pass over the F/T
ports: their largest force and torque) and each signal's clock (its first sample and median step from
the first window: the 3-D scene picks the same samples in every window as on the whole log). Static
data (meshes, styles, scales) is sent by the first window only, and the recording is flushed after
every window so that Rerun's queue does not grow with the log.

Not windowed: a designed motion (its alignment and the blows need the whole log), an ``--at`` event.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
from tqdm import tqdm

from impactlog import entities as E
from impactlog import names
from impactlog.analysis.time_at import with_detected_events
from impactlog.errors import ViewerError
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial
from impactlog.stream.context import CHUNK_ROWS, SCENE_CLOCK, StreamContext
from impactlog.stream.robots import GHOST_RGBA, RobotEntities
from impactlog.stream.scene_rate import SCENE_RATE_HZ, SceneClock, scene_clock, scene_samples
from impactlog.stream.trials import StreamSummary, _pick, _stream_measured
from impactlog.stream.wrenches import arrow_scales, wrench_peaks

if TYPE_CHECKING:
    from impactlog.parsers.windows import TrialWindow
    from impactlog.robot import RobotModel


class _RowsOnly:
    """A recording whose static data the first window sent: later windows send their rows only."""

    def __init__(self, rec: rr.RecordingStream) -> None:
        self._rec = rec

    def log(self, path: str, *args: Any, static: bool = False, **kwargs: Any) -> None:
        if not static:
            self._rec.log(path, *args, **kwargs)

    def send_chunks(self, chunks: Any) -> None:  # the robot's meshes: static
        return None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._rec, name)


def stream_windows(
    windows: Iterable[TrialWindow],
    *,
    recording: rr.RecordingStream,
    robot: RobotModel | None = None,
    peaks: dict[str, tuple[float, float]] | None = None,
    force_scale: float | None = None,
    torque_scale: float | None = None,
    ghost_rgba: tuple[int, int, int, int] = GHOST_RGBA,
    torque_model: bool = True,
    scene_rate_hz: float | None = SCENE_RATE_HZ,
    chunk_rows: int = CHUNK_ROWS,
    progress: bool = False,
    total_s: float | None = None,
    full: bool = False,
    detect_events: bool = False,
) -> StreamSummary:
    """Send a measured (or simulated) log, given as windows, to ``recording`` (see the module).

    Args:
        windows: the log's ``TrialWindow`` in order (``impactlog.parsers.windows.read_windows``).
        recording: the Rerun recording.
        robot: the robot model; default ``load_robot(trial.robot or "tetsu")``.
        peaks: the log's ``wrench_peaks`` (``log_wrench_peaks`` over the windows); None: the first
            window's (arrows of a later, larger force may then be longer than ``FORCE_FIT_M``).
        force_scale, torque_scale, ghost_rgba, torque_model, scene_rate_hz, chunk_rows, full: as for
            ``stream_trials``.
        progress: a progress bar over the log's seconds on stderr.
        total_s: the log's length for the bar [s], if known.
        detect_events: a window without an ``events`` signal gets the impacts (and phases) that
            ``impactlog.analysis`` finds in it, margins included (``with_detected_events``); each event is
            drawn by the window it starts in (``--at impact:N`` on a long log).

    Returns:
        The summary of ``stream_trials`` (row counts summed over the windows).

    Raises:
        ViewerError: as ``stream_trials``; a window without joint angles.
    """
    if (force_scale is not None and not force_scale > 0) or (torque_scale is not None and not torque_scale > 0):
        raise ViewerError(f"arrow scales must be > 0, found force_scale={force_scale}, torque_scale={torque_scale}")
    entities: dict[str, int] = {}
    extents: dict[str, tuple[float, float]] = {}
    drawn_events: list[Signal] = []
    notes: list[str] = []
    log_notes: list[str] = []
    robots: dict[str, RobotEntities] = {}
    clocks: dict[str, SceneClock] = {}
    contacts: dict[str, Any] = {}  # the base-less copies' contact state, window to window
    scales = None
    first: Trial | None = None
    count, last_ns = 0, 0
    bar = tqdm(total=total_s, unit="s", desc="rrd", leave=False, disable=not progress)
    for w in windows:
        trial = w.trial
        log_notes.extend(trial.notes)
        if names.Q not in trial or _rows_from(trial[names.Q], w.lo_ns) == 0:
            if first is None:
                _pick(trial, None)  # the error a trial without joint angles gets
            continue  # past the last joint sample: nothing of the motion left to send
        if first is None:
            first = trial
            measured, designed = _pick(trial, None)
            if designed is not None or measured is None:
                raise ViewerError("a log read in windows streams a measured or simulated trial, not a design")
            if robot is None:
                robot = load_robot(trial.robot or "tetsu")
            clocks = _clocks(trial, scene_rate_hz)
            scales = arrow_scales(robot, trial, force_scale, torque_scale, peaks=peaks)
            recording.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        assert robot is not None and scales is not None
        rec: Any = recording if count == 0 else _RowsOnly(recording)
        ctx = StreamContext(
            rec, robot, first.start_ns, int(chunk_rows), window=(w.lo_ns, w.hi_ns), clocks=clocks, contacts=contacts
        )
        if detect_events and names.EVENTS not in trial:
            trial, _ = with_detected_events(trial, robot=robot)
        inside = _events_in(trial, w.lo_ns, w.hi_ns)
        if (ev := inside.get(names.EVENTS)) is not None and ev.rows:
            drawn_events.append(ev)
        _stream_measured(
            ctx,
            robots,
            inside,
            None,
            None,
            scales,
            scene_rate_hz,
            torque_model=torque_model,
            ghost_rgba=ghost_rgba,
            full=full,
        )
        for path, n in ctx.entities.items():
            entities[path] = entities.get(path, 0) + n
        for path, (lo, hi) in ctx.extents.items():  # each window's rows: the whole log's extents
            a, b = extents.get(path, (lo, hi))
            extents[path] = (min(a, lo), max(b, hi))
        notes.extend(n for n in ctx.notes if n not in notes and "picked by time" not in n)
        recording.flush()  # Rerun's queue holds one window at most
        last_ns = max(last_ns, _last_sample(trial, w.hi_ns))
        bar.update(max(0.0, min(w.hi_ns, last_ns) / names.NS_PER_S - bar.n))
        count += 1
    bar.close()
    if first is None:
        raise ViewerError("nothing to stream: the log has no joint samples")
    assert robot is not None and scales is not None  # set with the first window
    notes.append(
        f"read and streamed in {count} windows (derived quantities continuous across their edges); 3-D scene at "
        + ("every sample" if scene_rate_hz is None else f"at most {scene_rate_hz:g} Hz")
        + ", logged signals plotted at full rate"
    )
    lines = ["# impactlog recording", ""]
    lines.append(
        f"* **measured** ({first.role}): {', '.join(first.sources) or 'in memory'}, "
        f"{last_ns / names.NS_PER_S:.3f} s, {len(first)} signals"
    )
    lines.append(f"* robot: {robot.name}")
    lines += [f"* {n}" for n in notes]
    lines += [f"* note: {n}" for n in dict.fromkeys(log_notes)]
    recording.log(E.NOTES, rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
    return StreamSummary(
        robots=robots,
        entities=entities,
        design_offset_ns=None,
        force_scale=scales.force["feet"],
        torque_scale=scales.torque["feet"],
        notes=tuple(notes),
        arrow_scales=scales,
        extents=extents,
        events=_concat_events(drawn_events),
        span_ns=(int(first.t_start_ns), int(last_ns)),
    )


def _concat_events(parts: list[Signal]) -> Signal | None:
    """The events of the windows as one signal (each window's start inside it: disjoint, in order)."""
    if not parts:
        return None
    t = np.concatenate([p.t_ns for p in parts])
    order = np.argsort(t, kind="stable")
    values = np.concatenate([p.values for p in parts])[order]
    p0 = parts[0]
    return Signal(p0.name, t[order], values, p0.columns, unit=p0.unit, kind=p0.kind, attrs=dict(p0.attrs))


def log_wrench_peaks(robot: RobotModel, windows: Iterable[TrialWindow]) -> dict[str, tuple[float, float]]:
    """The largest force and torque per kind of F/T sensor over every window (``wrench_peaks``)."""
    peaks = {"feet": (0.0, 0.0), "hands": (0.0, 0.0)}
    for w in windows:
        for kind, (f, t) in wrench_peaks(robot, w.trial).items():
            peaks[kind] = (max(peaks[kind][0], f), max(peaks[kind][1], t))
    return peaks


def is_wrench_port(leaf: str) -> bool:
    """A DataLogger port leaf that can hold a force sensor's wrench (``rfsensor``...), for ``log_wrench_peaks``."""
    return leaf.endswith("sensor") and leaf not in ("gsensor", "accelerometer")


def _clocks(trial: Trial, scene_rate_hz: float | None) -> dict[str, SceneClock]:
    """Each signal's clock from the first window (it starts at the log's first sample), and the scene's."""
    clocks = {s.name: c for s in trial if (c := scene_clock(s.t_ns)) is not None}
    q = trial[names.Q].t_ns
    scene = q[scene_samples(q, scene_rate_hz, clock=clocks.get(names.Q))]
    c = scene_clock(scene)
    if c is not None:
        clocks[SCENE_CLOCK] = c
    return clocks


def _rows_from(sig: Signal, lo_ns: int) -> int:
    return int(sig.rows - np.searchsorted(sig.t_ns, lo_ns, side="left"))


def _last_sample(trial: Trial, hi_ns: int) -> int:
    """The last sample time before ``hi_ns`` of any signal of ``trial``."""
    out = 0
    for s in trial:
        k = int(np.searchsorted(s.t_ns, hi_ns, side="left"))
        if k:
            out = max(out, int(s.t_ns[k - 1]))
    return out


def _events_in(trial: Trial, lo_ns: int, hi_ns: int) -> Trial:
    """``trial`` with only the events that start inside the window (each is sent by one window)."""
    ev = trial.get(names.EVENTS)
    if ev is None:
        return trial
    return trial.with_signals([ev.window(lo_ns, hi_ns) if s.name == names.EVENTS else s for s in trial])
