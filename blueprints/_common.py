"""Pieces shared by the layouts: the time panel, trails, camera positions, view contents."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import rerun as rr
import rerun.blueprint as rrb
from impactlog.blueprints import DEFAULT_SPEED, LayoutOptions

from impactlog import entities as E
from impactlog.errors import ViewerError
from impactlog.names import FORCE_SENSORS, NS_PER_S

if TYPE_CHECKING:
    from rerun.encodings import EntityPathLike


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


def oblique_eye(distance: float = 2.7) -> rrb.EyeControls3D:
    """A camera behind the robot on its right, 45 degrees off the swing plane and a little above: for the
    torque arrows, whose largest component in a swing in the x-z plane is about y, the axis ``swing_eye``
    looks along (drawn there as a dot). From behind, the wall is beyond the robot, not in front of it."""
    d = distance / math.sqrt(2.0)
    return rrb.EyeControls3D(position=[0.15 - d, 0.1 - d, 1.3], look_target=[0.15, 0.1, 0.75], eye_up=[0.0, 0.0, 1.0])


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


REFERENCE_WINDOW_PX = (1600, 1000)
"""The viewer window (points) the layouts are sized for: the screenshots' size. The time windows below
keep their tick labels in windows down to ``WINDOW_FIT`` times this width (and in any wider one)."""
WINDOW_FIT = 0.85
LABEL_SPACING_PX = 80.0
"""How far apart (points) the 0.41 viewer's time axis draws tick labels at full strength (egui_plot's x
label spacing 60..80 px). Its ticks are powers of ten of a second only (10 ms, 100 ms, 1 s, 10 s) and a
tick is labelled only when the next one is that far away: a 0.6 s window in a 300 px plot gets one label
("+1s"), a 0.3 s window three ("+900 ms  +1s  +100 ms"). So every layout picks its plots' time window
from the width of its narrowest plot: at most ``width / LABEL_SPACING_PX`` ticks."""
AT_TICK_S = 0.1
"""Tick of the zoomed window of ``--at`` (an event) [s]."""
FOLLOW_TICK_S = 1.0
"""Tick of the window that follows the cursor without ``--at`` [s]."""


def window_ticks(plot_px: float) -> int:
    """How many labelled ticks fit across a plot ``plot_px`` points wide (at the reference window, with
    ``WINDOW_FIT`` to spare), at least 2."""
    return max(2, int(WINDOW_FIT * float(plot_px) / LABEL_SPACING_PX))


def at_window(selection_s: tuple[float, float], focus_s: float | None = None, *, plot_px: float) -> tuple[float, float]:
    """The plots' time window [s] with ``--at``: ``window_ticks(plot_px)`` ticks of ``AT_TICK_S`` inside
    (at most the selection's length), about a third of it before ``focus_s`` (the event; None: 40 % into
    the selection). Each end is a quarter tick beyond the outermost tick inside, so that the ticks just
    outside (drawn by the viewer up to a label's half-width into the plot) stay hidden."""
    t0, t1 = (float(x) for x in selection_s)
    focus = t0 + 0.4 * (t1 - t0) if focus_s is None else float(focus_s)
    n = min(window_ticks(plot_px), max(2, round((t1 - t0) / AT_TICK_S)))
    tick_ms = round(AT_TICK_S * 1e3)
    length_ms = (n - 0.5) * tick_ms
    start_ms = math.floor((focus * 1e3 - length_ms / 3.0 - 0.75 * tick_ms) / tick_ms) * tick_ms + 0.75 * tick_ms
    return start_ms / 1e3, (start_ms + length_ms) / 1e3


def follow_window(plot_px: float) -> tuple[float, float]:
    """The plots' time window without ``--at``, relative to the cursor [s]: ``window_ticks(plot_px)``
    seconds, a third of them before the cursor (a whole 10-s trial would get a single "+0s" label)."""
    n = window_ticks(plot_px)
    before = max(1, round(n / 3))
    return -before * FOLLOW_TICK_S, (n - before) * FOLLOW_TICK_S


def plot_axis(selection_s: tuple[float, float] | None, focus_s: float | None = None, *, plot_px: float) -> rrb.TimeAxis:
    """The x axis of every time series and event view of a layout: one window for all of them, so the
    cursor sits at the same place in each, sized so that the axis carries labelled ticks in seconds
    (``LABEL_SPACING_PX``) in plots ``plot_px`` points wide (the layout's narrowest plot in the reference
    window). With ``selection_s`` (``--at``: an event): the fixed window ``at_window`` around ``focus_s``
    (100 ms ticks; the time panel still loops over the whole selection). Without: ``follow_window``, a
    window that moves with the cursor (1 s ticks). Each view holds the range itself (0.41's
    ``LinkToGlobal`` would drop a view's own range); the user's zoom applies to one plot."""
    if selection_s is None:
        a, b = follow_window(plot_px)
        start = rrb.TimeRangeBoundary.cursor_relative(seconds=a)
        end = rrb.TimeRangeBoundary.cursor_relative(seconds=b)
    else:
        t0, t1 = at_window(selection_s, focus_s, plot_px=plot_px)
        start, end = rrb.TimeRangeBoundary.absolute(seconds=t0), rrb.TimeRangeBoundary.absolute(seconds=t1)
    return rrb.TimeAxis(view_range=rr.TimeRange(start=start, end=end))


Y_LABEL_PX = 25.0
"""How far apart (points) the 0.41 viewer's value axis ticks must be for their labels to be read: half
strength (egui_plot fades y labels in from 20 to 30 px apart); its value ticks are powers of ten only."""


MIN_Y_TICKS = 3
"""Labelled value ticks every plot with a known data extent gets at least (the spike and the baseline both read)."""
PLOT_CHROME_PX = 46.0
"""Height (points) of a time series view that is not its data area (title bar, time axis and its labels),
measured in a render: a 154-point view of the impact layout has a 108-point data area."""


def data_px(view_px: float) -> float:
    """Height (points) of the data area of a time series view ``view_px`` points high."""
    return max(1.0, float(view_px) - PLOT_CHROME_PX)


def readable_range(lo: float, hi: float, height_px: float, ticks: int = MIN_Y_TICKS) -> tuple[float, float]:
    """A y range for data from ``lo`` to ``hi`` in a plot ``height_px`` points high with at least ``ticks``
    labelled ticks: the data with 5 % margins, widened (at the nearer end each time) to the next multiple of
    the tick the viewer labels until ``ticks`` of them are inside, each end at least 0.15 of a tick past
    the outermost one inside (its label is not cut). A 12 N m spike over a flat baseline at 0 in a 110 px
    plot: the viewer's own range gets a single label ("0"); this one -10, 0, 10 (the viewer labels powers
    of ten only).

    Raises:
        ViewerError: ``lo`` or ``hi`` not finite, or ``height_px`` not > 0.
    """
    if not (math.isfinite(lo) and math.isfinite(hi)) or not height_px > 0:
        raise ViewerError(f"plot range: expected finite lo, hi and height > 0, found {lo}, {hi}, {height_px}")
    lo, hi = min(lo, hi), max(lo, hi)
    span = hi - lo if hi > lo else max(abs(hi), 1.0) * 0.1
    lo, hi = lo - 0.05 * span, hi + 0.05 * span
    for _ in range(8 * ticks):  # each pass adds a tick or coarsens it (then fewer passes are left to need)
        step = label_step(lo, hi, height_px)
        k0, k1 = math.ceil(lo / step), math.floor(hi / step)
        # an outer tick right at an end has its label half cut off: each end 0.15 tick past it
        lo, hi = min(lo, (k0 - 0.15) * step), max(hi, (k1 + 0.15) * step)
        if label_step(lo, hi, height_px) != step:
            continue  # that coarsened the tick: again with the new one
        if k1 - k0 + 1 >= ticks:
            break
        if lo - (k0 - 1) * step <= (k1 + 1) * step - hi:  # reach the nearer next tick
            lo = (k0 - 1.15) * step
        else:
            hi = (k1 + 1.15) * step
    return lo, hi


def label_step(lo: float, hi: float, height_px: float) -> float:
    """The value tick the 0.41 viewer labels in a range ``lo``..``hi`` drawn ``height_px`` points high: the
    smallest power of ten at least ``Y_LABEL_PX`` points apart."""
    return 10.0 ** math.ceil(math.log10(Y_LABEL_PX * (hi - lo) / height_px))


def labelled_ticks(lo: float, hi: float, height_px: float) -> list[float]:
    """The values the viewer labels on a y range ``lo``..``hi`` drawn ``height_px`` points high."""
    step = label_step(lo, hi, height_px)
    return [k * step for k in range(math.ceil(lo / step), math.floor(hi / step) + 1)]


def extent_of(
    y_extents: Mapping[str, tuple[float, float]] | None, paths: str | Sequence[str]
) -> tuple[float, float] | None:
    """The (min, max) over every entity of ``y_extents`` at or below any of ``paths`` (a view's origin or
    its contents); None when none has data."""
    roots = [paths] if isinstance(paths, str) else list(paths)
    found = [
        ext
        for key, ext in (y_extents or {}).items()
        if any(key == r or key.startswith(r.rstrip("/") + "/") for r in roots)
    ]
    if not found:
        return None
    return min(e[0] for e in found), max(e[1] for e in found)


LEGEND_ROW_PX = 23.0
"""Height (points) of one row of a plot legend, and ``LEGEND_PAD_PX`` its frame, measured in a render."""
LEGEND_PAD_PX = 12.0


def y_axis(
    paths: str | Sequence[str],
    y_extents: Mapping[str, tuple[float, float]] | None,
    height_px: float,
    *,
    legend_rows: int = 0,
) -> rrb.ScalarAxis | None:
    """The y axis of a plot of the entities at or below ``paths``: ``readable_range`` of their data extent
    (``y_extents``: ``StreamSummary.extents``, what the streamer sent); None (the viewer's own range)
    when it is not known (a layout built before the data, e.g. a ``.rbl`` file). ``legend_rows``: the plot
    has a legend of that many rows in a top corner: the range leaves that much room above the data, so the
    legend hides none of it."""
    ext = extent_of(y_extents, paths)
    if ext is None:
        return None
    lo, hi = ext
    a, b = readable_range(lo, hi, height_px)
    legend = legend_rows * LEGEND_ROW_PX + LEGEND_PAD_PX if legend_rows else 0.0
    if legend and legend < 0.8 * height_px and hi > lo:
        for _ in range(8):  # the top ``legend`` points free of data (the ticks may widen the range again)
            if (b - hi) / (b - a) * height_px >= legend:
                break
            a, b = readable_range(lo, a + (hi - a) * height_px / (height_px - legend), height_px)
    return rrb.ScalarAxis(range=(a, b))


XYZ_COLOURS = "xyz: RGB"
"""The colour rule of every x/y/z plot (x red, y green, z blue), said in the view's title (their legends
are hidden: they covered the start of the plot)."""


def xyz_plot(
    name: str, origin: str, axis: rrb.TimeAxis, *, note: str = "", axis_y: rrb.ScalarAxis | None = None
) -> rrb.TimeSeriesView:
    """A time series view of x/y/z components on the layout's time ``axis`` (``plot_axis``) and value axis
    ``axis_y`` (``y_axis``; None: the viewer's): the colour rule in its title, no legend over the data."""
    return rrb.TimeSeriesView(
        name=f"{name} ({note + ', ' if note else ''}{XYZ_COLOURS})",
        origin=origin,
        axis_x=axis,
        axis_y=axis_y,
        plot_legend=rrb.PlotLegend(visible=False),
    )


def scalar_plot(
    title: str, origin: str, axis: rrb.TimeAxis, y_extents: Mapping[str, tuple[float, float]] | None, height_px: float
) -> rrb.TimeSeriesView:
    """The series under ``origin`` on the layout's time ``axis``, no legend (the title says the colours),
    y range from ``y_extents`` for a data area ``height_px`` high (``y_axis``)."""
    return rrb.TimeSeriesView(
        axis_x=axis,
        axis_y=y_axis(origin, y_extents, height_px),
        name=title,
        origin=origin,
        plot_legend=rrb.PlotLegend(visible=False),
    )


def zmp_margin_plot(
    axis: rrb.TimeAxis, y_extents: Mapping[str, tuple[float, float]] | None, height_px: float
) -> rrb.TimeSeriesView:
    """The ZMP's margin to the support polygon (one series per kind of ZMP) on the layout's time ``axis``."""
    return scalar_plot(
        f"ZMP margin [m] (negative: outside; {MARGIN_COLOUR_KEY})", E.ZMP_MARGIN, axis, y_extents, height_px
    )


def tool_speed_plot(
    axis: rrb.TimeAxis, y_extents: Mapping[str, tuple[float, float]] | None, height_px: float
) -> rrb.TimeSeriesView:
    """The tool's velocity components and its speed |v| (white) on the layout's time ``axis``."""
    return xyz_plot(
        "tool speed [m/s]", E.TOOL_SPEED, axis, note="white |v|", axis_y=y_axis(E.TOOL_SPEED, y_extents, height_px)
    )


def limb_plots(
    title: str,
    series: Sequence[str],
    axis: rrb.TimeAxis,
    limbs: Sequence[str] = E.LIMBS,
    *,
    y_extents: Mapping[str, tuple[float, float]] | None = None,
    height_px: float = 100.0,
) -> list[rrb.TimeSeriesView]:
    """One time series view per limb of joint ``series`` (``entities.JOINTS_*``), without a legend (a
    limb's 6-8 joints, 12-16 series with the designed ones, made a legend taller than the plot: it hid
    the data); which colour is which joint is in the ``joint_key_view``. Y ranges from ``y_extents``
    (``y_axis``) for a data area ``height_px`` high."""
    out = []
    for limb in limbs:
        contents = [E.joint_limb_plot(s, limb) for s in series]
        out.append(
            rrb.TimeSeriesView(
                name=f"{title}: {limb}",
                origin=E.JOINT_PLOTS,
                contents=[f"+ {c}" for c in contents],
                axis_x=axis,
                axis_y=y_axis(contents, y_extents, height_px),
                plot_legend=rrb.PlotLegend(visible=False),
            )
        )
    return out


def joint_key_view() -> rrb.TextDocumentView:
    """The colour key of the limb plots (``entities.JOINT_KEY``, written by the streamer: per limb, its
    joints in the palette's order): their legend, in a view of its own."""
    return rrb.TextDocumentView(name="joint colours of the limb plots (designed: lighter)", origin=E.JOINT_KEY)


SCENE_CONTENTS = f"+ {E.SCENE}/**"
"""View contents: the task's wall, block, nail and nail target."""


CONTENT_PX = 935.0
"""Height (points) of the views' column in the reference window: 1000 less the top bar and the collapsed
time panel."""
EVENT_LANE_PX = 41.0
"""Height (points) of one lane of the 0.41 state timeline (its entity path, then its bar), measured in a render."""
EVENT_HEADER_PX = 72.0
"""The event view's title bar and time axis, and a margin below the last lane (points)."""
EVENT_LANES = 6
"""Lanes the event view has room for: one per kind of event; the simulated samples have 6 (blow,
designed_impact, impact, self_collision, swing_back_start, torque_saturation)."""


def events_px(lanes: int = EVENT_LANES) -> float:
    """Height (points) the event view needs to show ``lanes`` lanes without scrolling."""
    return EVENT_HEADER_PX + lanes * EVENT_LANE_PX


def with_events_row(shares: Sequence[float], lanes: int = EVENT_LANES) -> list[float]:
    """Row shares of a column of ``shares`` views above the event view: the event view gets ``events_px(lanes)``
    of the ``CONTENT_PX`` column, the others the rest in their proportions."""
    ev = events_px(lanes)
    total = float(sum(shares))
    return [round((CONTENT_PX - ev) * float(x) / total, 1) for x in shares] + [ev]


def events_view(axis: rrb.TimeAxis) -> rrb.StateTimelineView:
    """The state timeline of events (impacts, phases) on the layout's time ``axis``, like its plots."""
    return rrb.StateTimelineView(name="events", origin=E.EVENT_STATE, time_view=axis)


NO_FLOOR_SCALE = f"- {E.FLOOR_SCALE}"
"""View contents: no 10 cm bar (it lies flat on the floor: a side view sees it edge-on)."""
NO_FLOOR_LABELS = f"- {E.FLOOR_LABELS}/**"
"""View contents: no floor marker labels (offset for the top-down view; they pile up at the feet in a side view)."""

ZMP_COLOUR_KEY = "red F/T, yellow multibody, violet log, blue designed, green GCoM, white polygon"
MARGIN_COLOUR_KEY = "red F/T, yellow multibody, violet log, blue designed"
"""The colours of the ZMP margin plots (one series per kind of ZMP), said in their titles."""
"""The colours of the ZMP plots (and the floor markers), said in the titles instead of a legend over the data."""


def quiet_floor_labels() -> dict[EntityPathLike, rr.Points3D]:
    """Overrides that hide the floor markers' labels in a side view (they pile up at the feet; the
    top-down view keeps them)."""
    return {
        p: rr.Points3D.from_fields(show_labels=False)
        for p in (E.ZMP_FT, E.ZMP_MULTIBODY, E.ZMP_LOGGED, E.ZMP_DESIGNED, E.GCOM)
    }


def panels() -> list[rrb.BlueprintPanel | rrb.SelectionPanel]:
    """Side panels collapsed so that the views get the room."""
    return [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]


def robot_view(
    name: str, contents: Sequence[str], eye: rrb.EyeControls3D, *, quiet_labels: bool = True
) -> rrb.Spatial3DView:
    """A 3-D view from the world origin of ``contents`` and the scene (``SCENE_CONTENTS``: table, nail),
    without the floor's scale bar; ``quiet_labels``: the floor markers' labels hidden (``quiet_floor_labels``)."""
    return rrb.Spatial3DView(
        name=name,
        origin="/",
        contents=[*contents, SCENE_CONTENTS, NO_FLOOR_SCALE],
        overrides=quiet_floor_labels() if quiet_labels else None,
        eye_controls=eye,
    )


def layout(main: rrb.Container, opts: LayoutOptions) -> rrb.Blueprint:
    """The blueprint of a layout whose views are ``main``: the time panel of ``opts`` (speed, selection),
    the side panels collapsed."""
    return rrb.Blueprint(main, time_panel(opts.speed, opts.selection_s), *panels(), collapse_panels=False)
