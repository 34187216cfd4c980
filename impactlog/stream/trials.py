"""``stream_trials``: a measured (or simulated) trial and/or a designed one into one recording.

Picks the trials by role, aligns the design on the measured clock, and runs the stages in the order
that keeps Rerun's writer busy: the logged signals' plots first (Rerun encodes them in its own
threads while the scene is computed), the floor in a worker thread, then robots, arrows, floor,
tool, events and the task's scene. Nothing here computes physics: ``impactlog.kinematics``,
``impactlog.dynamics`` and ``impactlog.analysis`` do.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import rerun as rr
from tqdm import tqdm

from impactlog import entities as E
from impactlog import names
from impactlog.analysis.design_comparison import design_offset_s
from impactlog.analysis.time_at import with_detected_events
from impactlog.errors import AnalysisError, ViewerError
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial
from impactlog.stream.blows import blow_offsets_ns, repeat_design
from impactlog.stream.context import CHUNK_ROWS, StreamContext
from impactlog.stream.events import stream_events
from impactlog.stream.floor import Floor, compute_floor, stream_designed_zmp, stream_floor
from impactlog.stream.motion import joint_signal, prepare_motion
from impactlog.stream.plots import stream_joint_plots, stream_other_signals, stream_tool_speed, stream_velocity_limits
from impactlog.stream.robots import GHOST_RGBA, TORQUE_MODEL_RGBA, RobotEntities, hide_outside, stream_robot
from impactlog.stream.scene import stream_task_scene
from impactlog.stream.scene_rate import SCENE_RATE_HZ
from impactlog.stream.wrenches import ArrowScales, arrow_scales, stream_wrenches

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


PROGRESS_ROWS = 100_000
"""Trials longer than this many samples show a progress bar while streaming."""


@dataclass(frozen=True)
class StreamSummary:
    """What ``stream_trials`` wrote.

    Args:
        robots: per robot copy, its entities.
        entities: every entity path that received temporal data, with its row count.
        design_offset_ns: shift applied to the designed trial to align it with the measured one.
        force_scale: force arrow scale of the feet [m/N] (``arrow_scales`` has every kind's).
        torque_scale: torque arrow scale of the feet [m/(N m)].
        notes: what was skipped or assumed, one line each.
        arrow_scales: the arrow scales of every kind of sensor.
        extents: per plotted entity, the (min, max) of its values (``StreamContext.extents``): the layouts'
            y ranges (``blueprints.get(..., y_extents=summary.extents)``).
        events: a log streamed in windows (``stream_windows``): the events drawn (its own, or detected per
            window), for ``--at`` once it is streamed; None otherwise.
        span_ns: ``stream_windows``: the first and last sample time of the log [ns]; None otherwise.
    """

    robots: Mapping[str, RobotEntities]
    entities: Mapping[str, int]
    design_offset_ns: int | None
    force_scale: float
    torque_scale: float
    notes: tuple[str, ...] = ()
    arrow_scales: ArrowScales | None = None
    extents: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    events: Signal | None = None
    span_ns: tuple[int, int] | None = None


def stream_trials(
    trials: Trial | Sequence[Trial],
    *,
    recording: rr.RecordingStream,
    robot: RobotModel | None = None,
    design: Trial | None = None,
    design_offset_s: float | None = None,
    force_scale: float | None = None,
    torque_scale: float | None = None,
    ghost_rgba: tuple[int, int, int, int] = GHOST_RGBA,
    torque_model: bool = True,
    scene_rate_hz: float | None = SCENE_RATE_HZ,
    chunk_rows: int = CHUNK_ROWS,
    progress: bool | None = None,
    full: bool = False,
) -> StreamSummary:
    """Send a measured (or simulated) trial and/or a designed one to ``recording``.

    Args:
        trials: one trial or several; at most one measured/simulated and one designed (by ``role``).
        recording: the Rerun recording to log into (a file sink, a viewer...).
        robot: the robot model; default ``load_robot(trial.robot or "tetsu")``.
        design: the designed motion (same as passing it in ``trials`` with role ``designed``).
        design_offset_s: shift of the designed trial on the measured clock [s]; default: found by
            ``align_offset_ns`` (least squares on the joint velocities; ``q_ref`` if the log has it).
        force_scale: force arrow length per newton [m/N] for every sensor; None: per kind of sensor (feet,
            hands), fitted so that the trial's longest arrow of that kind is at most ``FORCE_FIT_M``.
        torque_scale: torque arrow length per newton metre [m/(N m)]; None: fitted likewise.
        ghost_rgba: colour of the designed robot when it is drawn beside a measured one (alpha < 255).
        torque_model: draw the second copy of the measured robot that carries the torque arrows.
        scene_rate_hz: highest rate of the 3-D scene and of what is computed from the motion (robot
            poses, arrows, ZMP, GCoM, support polygon, tool speed): faster trials are shown at every
            k-th sample (exact samples). The logged signals are plotted at their full rate.
            None: every sample.
        chunk_rows: rows per ``send_columns`` block.
        progress: show a progress bar over the stages on stderr; None: for trials of more than
            ``PROGRESS_ROWS`` samples.
        full: also what a review does without (issue 22's size cut): a log's commanded joints (``q_ref``)
            drawn as a ghost robot when no design is given, and the joint error plotted at every sample
            (default: at the scene rate; every logged signal is plotted at its own rate either way).

    Returns:
        A summary of the entities written (paths, row counts, alignment offset, notes).

    Raises:
        ViewerError: no trial, two trials of the same kind, or a trial without joint angles.
    """
    measured, designed = _pick(trials, design)
    if (force_scale is not None and not force_scale > 0) or (torque_scale is not None and not torque_scale > 0):
        raise ViewerError(f"arrow scales must be > 0, found force_scale={force_scale}, torque_scale={torque_scale}")
    if len(ghost_rgba) != 4 or not all(0 <= int(c) <= 255 for c in ghost_rgba):
        raise ViewerError(f"ghost_rgba must be 4 integers in 0..255 (r, g, b, alpha), found {tuple(ghost_rgba)}")
    primary = measured if measured is not None else designed
    assert primary is not None  # _pick guarantees one
    if robot is None:
        robot = load_robot(primary.robot or "tetsu")
    ctx = StreamContext(recording, robot, primary.start_ns, int(chunk_rows))

    if progress or (
        progress is None
        and max(t[names.Q_REF if names.Q not in t else names.Q].rows for t in (measured, designed) if t is not None)
        > PROGRESS_ROWS
    ):
        ctx.bar = tqdm(  # on stderr; when not asked for, off when stderr is not a terminal
            total=8 if measured is not None else 2,
            desc="rrd",
            unit="stage",
            leave=False,
            disable=None if progress is None else not progress,
        )
    recording.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    offset_ns: int | None = None
    spans: list[tuple[int, int]] | None = None
    scales = arrow_scales(robot, primary, force_scale, torque_scale)
    robots: dict[str, RobotEntities] = {}
    task: Trial | None = None
    if measured is not None:
        if designed is not None:
            offset_ns = (
                int(round(design_offset_s * names.NS_PER_S))
                if design_offset_s is not None
                else align_offset_ns(measured, designed)
            )
            ctx.notes.append(f"designed motion shifted by {offset_ns / names.NS_PER_S:+.4f} s onto the measured clock")
            task = designed  # its meta and events state the task's scene (the copies at every blow do not)
            designed, spans = _at_every_blow(ctx, measured, designed, offset_ns)
        _stream_measured(
            ctx,
            robots,
            measured,
            designed,
            spans,
            scales,
            scene_rate_hz,
            torque_model=torque_model,
            ghost_rgba=ghost_rgba,
            full=full,
            task=task,
        )
    else:
        assert designed is not None
        d, ds = prepare_motion(ctx, designed, "designed", signal=joint_signal(designed), scene_rate_hz=scene_rate_hz)
        floor = _in_thread(compute_floor, robot, designed, ds)
        robots[E.DESIGNED] = stream_robot(ctx, E.DESIGNED, ds, None)  # alone: drawn solid
        stream_floor(ctx, floor.result())
        ctx.step("floor")
        stream_joint_plots(ctx, None, d)
        stream_tool_speed(ctx, ds)
        stream_velocity_limits(ctx, d)
        stream_events(ctx, designed, ds)
        stream_task_scene(ctx, designed)
        stream_other_signals(ctx, designed)
        ctx.step("signals")
    _log_notes(ctx, measured, designed)
    if ctx.bar is not None:
        ctx.bar.close()
    return StreamSummary(
        robots=robots,
        entities=dict(ctx.entities),
        design_offset_ns=offset_ns,
        force_scale=scales.force["feet"],
        torque_scale=scales.torque["feet"],
        notes=tuple(ctx.notes),
        arrow_scales=scales,
        extents=dict(ctx.extents),
    )


def _stream_measured(
    ctx: StreamContext,
    robots: dict[str, RobotEntities],
    measured: Trial,
    designed: Trial | None,
    spans: list[tuple[int, int]] | None,
    scales: ArrowScales,
    scene_rate_hz: float | None,
    *,
    torque_model: bool,
    ghost_rgba: tuple[int, int, int, int],
    full: bool = False,
    task: Trial | None = None,
) -> None:
    """The stages of a measured (or simulated) trial, with a designed one aligned on its clock or not
    (``stream_trials``; ``impactlog.stream.windows`` runs them once per window of a long log). ``task``:
    the designed trial as given, whose task scene is drawn when the measured one states none (default
    ``designed``)."""
    robot = ctx.robot
    m, ms = prepare_motion(ctx, measured, "measured", scene_rate_hz=scene_rate_hz)
    floor = _in_thread(compute_floor, robot, measured, ms)
    # the logged signals' plots first: Rerun encodes and writes their chunks in its own threads while
    # the scene below is computed (sent last, they were still being written after the scene was done)
    stream_other_signals(ctx, measured, drawn_as_design=names.Q_REF if designed is None else None)
    ctx.step("joints")
    robots[E.MEASURED] = stream_robot(ctx, E.MEASURED, ms, None)
    ctx.step("robot")
    if torque_model:  # its meshes ride on the measured copy's frames: no second set of transforms
        robots[E.TORQUE_MODEL] = stream_robot(ctx, E.TORQUE_MODEL, ms, TORQUE_MODEL_RGBA, moved_by=robots[E.MEASURED])
    d = None
    ghost = (int(ghost_rgba[0]), int(ghost_rgba[1]), int(ghost_rgba[2]), int(ghost_rgba[3]))
    if designed is not None:
        d, ds = prepare_motion(ctx, designed, "designed", signal=joint_signal(designed), scene_rate_hz=scene_rate_hz)
        robots[E.DESIGNED] = stream_robot(ctx, E.DESIGNED, ds, ghost)
        hide_outside(ctx, robots[E.DESIGNED], ds, ms.t_ns, spans)
        stream_designed_zmp(ctx, ds, designed)
        stream_velocity_limits(ctx, d)
    elif names.Q_REF in measured:
        # the commanded ghost draws joints only (no tool speed, no velocity limits): no dq to differentiate
        d, ds = prepare_motion(
            ctx, measured, "commanded", signal=names.Q_REF, scene_rate_hz=scene_rate_hz, velocities=False
        )
        if full:
            robots[E.DESIGNED] = stream_robot(ctx, E.DESIGNED, ds, ghost)
            ctx.notes.append("no designed motion given: the ghost shows the commanded joints (q_ref)")
        else:  # q_ref follows q within millimetres: a second robot of transforms was 1/5 of the file
            ctx.notes.append(
                "no designed motion given: no ghost; the commanded joints (q_ref) are plotted beside the measured "
                "ones (full: the commanded ghost too)"
            )
    ctx.step("ghost")
    stream_joint_plots(
        ctx, m, d, error_rate_hz=None if full else scene_rate_hz
    )  # 1 kHz plots too: before the floor's computations, as above
    ctx.step("joint plots")
    stream_wrenches(ctx, measured, ms, scales, scene_rate_hz)
    ctx.step("wrenches")
    stream_floor(ctx, floor.result())
    ctx.step("floor")
    stream_tool_speed(ctx, ms)
    ctx.step("tool")
    stream_events(ctx, measured, ms)
    scene_of = task if task is not None else designed
    if not stream_task_scene(ctx, measured) and scene_of is not None:
        stream_task_scene(ctx, scene_of)
    ctx.step("signals")


def _at_every_blow(
    ctx: StreamContext, measured: Trial, designed: Trial, offset_ns: int
) -> tuple[Trial, list[tuple[int, int]] | None]:
    """The design shifted onto the log's clock, repeated at each of the log's impacts (``stream.blows``);
    a log without events gets those ``impactlog.analysis`` detects."""
    if names.EVENTS not in measured:
        measured, _ = with_detected_events(measured, robot=ctx.robot)
    offsets, note = blow_offsets_ns(measured, designed, offset_ns)
    if note is None:
        return designed.shifted(offset_ns), None
    ctx.notes.append(note)
    keep = [joint_signal(designed), names.DQ, names.BASE, names.ZMP_REF]
    return repeat_design(designed, offsets, keep)


def _in_thread(fn: Callable[..., Floor], robot: RobotModel, *args: Any) -> Future[Floor]:
    """Run ``fn(robot, *args)`` in a worker thread: the floor's numpy work (ZMPs, CoM, hulls) releases the
    GIL, so it runs while this thread hands the plots and transforms to Rerun."""
    for attr in ("tree", "mass", "frame_names", "_parent_link", "_half_base"):  # built once, not raced
        getattr(robot, attr, None)
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="impactlog-floor")
    try:
        return pool.submit(fn, robot, *args)
    finally:
        pool.shutdown(wait=False)


def align_offset_ns(measured: Trial, designed: Trial) -> int:
    """Shift [ns] that puts the designed motion on the measured clock (designed t = 0 at this time).

    The analysis' alignment, ``impactlog.analysis.design_comparison.design_offset_s``: least squares on the joint
    velocities of the joints both trials have (``q_ref`` on the measured side when the log has it).

    Raises:
        ViewerError: no joint in common, or the designed motion does not move (pass an explicit offset).
    """
    try:
        offset_s, _ = design_offset_s(measured, designed)
    except AnalysisError as exc:
        raise ViewerError(
            f"cannot align the designed motion: {exc}; pass an explicit offset (--design-offset SECONDS)"
        ) from None
    return int(round(offset_s * names.NS_PER_S))


def _pick(trials: Trial | Sequence[Trial], design: Trial | None) -> tuple[Trial | None, Trial | None]:
    items = [trials] if isinstance(trials, Trial) else list(trials)
    if design is not None:
        items.append(design)
    measured = [t for t in items if t.role != names.ROLE_DESIGNED]
    designed = [t for t in items if t.role == names.ROLE_DESIGNED]
    if not items:
        raise ViewerError("nothing to stream: expected at least one trial (measured, simulated or designed)")
    if len(measured) > 1 or len(designed) > 1:
        raise ViewerError(
            f"one recording shows one measured and one designed motion; found "
            f"{len(measured)} measured/simulated and {len(designed)} designed trials "
            f"(sources: {', '.join(s for t in items for s in t.sources) or 'in memory'}); "
            f"stream the others into their own recordings"
        )
    for t in items:
        if names.Q not in t and not (t.role == names.ROLE_DESIGNED and names.Q_REF in t):
            raise ViewerError(
                f"a {t.role} trial needs joint angles '{names.Q}' to draw the robot; it has: "
                f"{', '.join(t.signals) or '(none)'} ({', '.join(t.sources) or 'in memory'})"
            )
    return (measured[0] if measured else None), (designed[0] if designed else None)


def _log_notes(ctx: StreamContext, measured: Trial | None, designed: Trial | None) -> None:
    lines = ["# impactlog recording", ""]
    for label, t in (("measured", measured), ("designed", designed)):
        if t is not None:
            lines.append(
                f"* **{label}** ({t.role}): {', '.join(t.sources) or 'in memory'}, "
                f"{t.duration_s:.3f} s, {len(t)} signals"
            )
    lines.append(f"* robot: {ctx.robot.name}")
    lines += [f"* {n}" for n in ctx.notes]
    for t in (measured, designed):
        if t is not None:
            lines += [f"* note: {n}" for n in t.notes]
    ctx.rec.log(E.NOTES, rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
