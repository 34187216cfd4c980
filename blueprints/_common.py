"""Pieces shared by the layouts: the time panel, trails, camera positions, view contents."""

from __future__ import annotations

from collections.abc import Sequence

import rerun as rr
import rerun.blueprint as rrb
from impactlog.blueprints import DEFAULT_SPEED

from impactlog import entities as E
from impactlog.errors import ViewerError
from impactlog.names import FORCE_SENSORS, NS_PER_S


def time_panel(speed: float = DEFAULT_SPEED, selection_s: tuple[float, float] | None = None) -> rrb.TimePanel:
    """The time panel on the ``time`` timeline at ``speed`` × real time (0.125 = 1/8 slow motion).

    Args:
        speed: playback speed multiplier.
        selection_s: (start, end) [s] of a time selection (an event, ``impactlog view --at``): the
            recording opens playing that window in a loop, so the cursor is inside it at once (a
            Rerun 0.41 blueprint cannot place the cursor itself). None: paused, no selection.

    Raises:
        ViewerError: speed not > 0, or an empty / reversed selection.
    """
    if not speed > 0:
        raise ViewerError(f"playback speed must be > 0 (1.0 = real time, 0.125 = 1/8), found {speed}")
    if selection_s is None:
        return rrb.TimePanel(timeline=E.TIMELINE, playback_speed=float(speed), play_state="paused", state="collapsed")
    t0, t1 = (float(x) for x in selection_s)
    if not t1 > t0:
        raise ViewerError(f"time selection must end after it starts, found {t0:.6g} .. {t1:.6g} s")
    return rrb.TimePanel(
        timeline=E.TIMELINE,
        playback_speed=float(speed),
        play_state="playing",
        loop_mode="selection",
        time_selection=rrb.components.AbsoluteTimeRange(round(t0 * NS_PER_S), round(t1 * NS_PER_S)),
        state="collapsed",
    )


def trail(seconds: float = E.TRAIL_S) -> rrb.VisibleTimeRange:
    """A visible time range from ``seconds`` before the cursor up to the cursor."""
    return rrb.VisibleTimeRange(
        E.TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-seconds),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )


def floor_trails(seconds: float = E.TRAIL_S) -> dict[str, rrb.VisibleTimeRanges]:
    """Per-entity overrides that draw the ZMP and GCoM with a short trail."""
    return {p: rrb.VisibleTimeRanges(trail(seconds)) for p in (E.ZMP_FT, E.ZMP_MULTIBODY, E.ZMP_LOGGED, E.GCOM)}


def side_eye(distance: float = 2.9, height: float = 1.35) -> rrb.EyeControls3D:
    """Camera in front-right of a robot standing at the origin, looking at its chest (a hammer blow in
    front of the robot, around 1.4 m high, stays in the picture)."""
    return rrb.EyeControls3D(
        position=[distance * 0.72, -distance * 0.69, height], look_target=[0.2, 0.0, 0.8], eye_up=[0.0, 0.0, 1.0]
    )


def top_eye(height: float = 1.2) -> rrb.EyeControls3D:
    """Camera above the feet looking down, x (forward) up in the picture, following the GCoM."""
    return rrb.EyeControls3D(
        position=[0.0, 0.0, height], look_target=[0.001, 0.0, 0.0], eye_up=[1.0, 0.0, 0.0], tracking_entity=E.GCOM
    )


def wrench_contents(group: str, sensors: Sequence[str] = FORCE_SENSORS) -> list[str]:
    """View contents: the ``force`` or ``torque`` components of every sensor."""
    return [f"+ {E.wrench_component_plot(s, group)}" for s in sensors]


def time_axis_window(before_s: float, after_s: float) -> rrb.TimeAxis:
    """A plot x axis that follows the cursor: ``before_s`` before it to ``after_s`` after it."""
    return rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.cursor_relative(seconds=-before_s),
            end=rrb.TimeRangeBoundary.cursor_relative(seconds=after_s),
        )
    )


def plot_axis(selection_s: tuple[float, float] | None) -> rrb.TimeAxis | None:
    """The x axis of the time series views: zoomed on ``selection_s`` (start, end) [s] (an event,
    ``--at``), so the plots show the same window the time panel loops over; None: the whole trial."""
    if selection_s is None:
        return None
    t0, t1 = (float(x) for x in selection_s)
    return rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=t0), end=rrb.TimeRangeBoundary.absolute(seconds=t1)
        )
    )


SCENE_CONTENTS = f"+ {E.SCENE}/**"
"""View contents: the task's wall, block and nail (a simulated trial's scene)."""


def events_view(selection_s: tuple[float, float] | None = None) -> rrb.StateTimelineView:
    """The state timeline of events (impacts, phases), zoomed like the plots (``plot_axis``)."""
    return rrb.StateTimelineView(name="events", origin=E.EVENT_STATE, time_view=plot_axis(selection_s))


def panels() -> list[rrb.BlueprintPanel | rrb.SelectionPanel]:
    """Side panels collapsed so that the views get the room."""
    return [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]
