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


def swing_eye(distance: float = 2.7) -> rrb.EyeControls3D:
    """Camera on the robot's right, looking along +y: perpendicular to the swing plane (x-z: a blow in
    front of the robot, towards +x), so the swing is seen without foreshortening; framed on the robot
    from the feet to the raised hammer (about 1.7 m) and the wall ahead of it."""
    return rrb.EyeControls3D(position=[0.25, -distance, 0.85], look_target=[0.25, 0.2, 0.8], eye_up=[0.0, 0.0, 1.0])


def side_eye(distance: float = 2.7) -> rrb.EyeControls3D:
    """The default 3-D camera: ``swing_eye``."""
    return swing_eye(distance)


def top_eye(height: float = 0.6) -> rrb.EyeControls3D:
    """Camera above the feet looking down, x (forward) up in the picture, following the GCoM: the feet, the
    ZMPs and the 10 cm scale bar fill the view."""
    return rrb.EyeControls3D(
        position=[0.0, 0.0, height], look_target=[0.001, 0.0, 0.0], eye_up=[1.0, 0.0, 0.0], tracking_entity=E.GCOM
    )


def wrench_contents(group: str, sensors: Sequence[str] = FORCE_SENSORS) -> list[str]:
    """View contents: the ``force`` or ``torque`` components of every sensor."""
    return [f"+ {E.wrench_component_plot(s, group)}" for s in sensors]


def plot_axis(selection_s: tuple[float, float] | None) -> rrb.TimeAxis:
    """The x axis of every time series and event view: the stacked plots share one time range, so the
    cursor sits at the same place in each. Zoomed on ``selection_s`` (start, end) [s] (an event, ``--at``),
    the window the time panel loops over, in every view (the 0.41 viewer's ``LinkToGlobal`` would drop
    the views' own range); None: the whole trial, linked (``LinkToGlobal``: zooming one zooms all)."""
    if selection_s is None:
        return rrb.TimeAxis(link="LinkToGlobal")
    t0, t1 = (float(x) for x in selection_s)
    return rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=t0), end=rrb.TimeRangeBoundary.absolute(seconds=t1)
        ),
    )


XYZ_COLOURS = "xyz: RGB"
"""The colour rule of every x/y/z plot (x red, y green, z blue), said in the view's title (their legends
are hidden: they covered the start of the plot)."""


def xyz_plot(name: str, origin: str, selection_s: tuple[float, float] | None, *, note: str = "") -> rrb.TimeSeriesView:
    """A time series view of x/y/z components: the colour rule in its title, no legend over the data."""
    return rrb.TimeSeriesView(
        name=f"{name} ({note + ', ' if note else ''}{XYZ_COLOURS})",
        origin=origin,
        axis_x=plot_axis(selection_s),
        plot_legend=rrb.PlotLegend(visible=False),
    )


def limb_plots(
    title: str, series: Sequence[str], selection_s: tuple[float, float] | None, limbs: Sequence[str] = E.LIMBS
) -> list[rrb.TimeSeriesView]:
    """One time series view per limb of joint ``series`` (``entities.JOINTS_*``), each with its legend in
    the top-left corner (a limb has at most 8 joints)."""
    return [
        rrb.TimeSeriesView(
            name=f"{title}: {limb}",
            origin=E.JOINT_PLOTS,
            contents=[f"+ {E.joint_limb_plot(s, limb)}" for s in series],
            axis_x=plot_axis(selection_s),
            plot_legend=rrb.PlotLegend(corner="LeftTop", visible=True),
        )
        for limb in limbs
    ]


SCENE_CONTENTS = f"+ {E.SCENE}/**"
"""View contents: the task's wall, block, nail and nail target."""


def events_view(selection_s: tuple[float, float] | None = None) -> rrb.StateTimelineView:
    """The state timeline of events (impacts, phases), zoomed like the plots (``plot_axis``)."""
    return rrb.StateTimelineView(name="events", origin=E.EVENT_STATE, time_view=plot_axis(selection_s))


NO_FLOOR_SCALE = f"- {E.FLOOR_SCALE}"
"""View contents: no 10 cm bar (it lies flat on the floor: a side view sees it edge-on)."""

ZMP_COLOUR_KEY = "red F/T, yellow multibody, violet log, blue designed, green GCoM, white polygon"
"""The colours of the ZMP plots (and the floor markers), said in the titles instead of a legend over the data."""


def quiet_floor_labels() -> dict[str, object]:
    """Overrides that hide the floor markers' labels in a side view (they pile up at the feet; the
    top-down view keeps them)."""
    return {
        p: rr.Points3D.from_fields(show_labels=False)
        for p in (E.ZMP_FT, E.ZMP_MULTIBODY, E.ZMP_LOGGED, E.ZMP_DESIGNED, E.GCOM)
    }


def panels() -> list[rrb.BlueprintPanel | rrb.SelectionPanel]:
    """Side panels collapsed so that the views get the room."""
    return [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]
