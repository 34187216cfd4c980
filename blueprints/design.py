"""``design``: the designer's preview: robot, ZMP margin, joint velocity against its limits."""

from __future__ import annotations

from collections.abc import Mapping

import rerun.blueprint as rrb
from impactlog.blueprints import _common as C

from impactlog import entities as E

PLOT_PX = 600
"""Width (points) of the plots in the reference window (``_common.REFERENCE_WINDOW_PX``): 2 of 5 columns."""


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
    focus_s: float | None = None,
    designed_only: bool = False,
    y_extents: Mapping[str, tuple[float, float]] | None = None,
) -> rrb.Blueprint:
    """The designed robot with ZMP / GCoM / polygon, beside the ZMP margin, joint velocities vs limits and
    the tool speed.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        focus_s: the event's time [s] in the selection (``--at``): the plots' window is placed around it.
        designed_only: the recording holds a designed motion alone (accepted by every layout; this one
            shows the designed robot either way).
        y_extents: (min, max) of the plots' data by entity (``StreamSummary.extents``): y ranges with at
            least three labelled ticks (``_common.readable_range``); None: the viewer's.
    """
    robot = rrb.Spatial3DView(
        name="designed motion",
        origin="/",
        contents=[
            f"+ {E.robot_root(E.DESIGNED)}/**",  # the designed motion only (not a measured robot)
            f"+ {E.FLOOR}/**",
            C.NO_FLOOR_LABELS,
            f"+ {E.EVENT_MARKERS}",
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,  # with the nail target
        ],
        overrides=C.quiet_floor_labels(),
        eye_controls=C.side_eye(),
    )
    axis = C.plot_axis(selection_s, focus_s, plot_px=PLOT_PX)
    rows = C.with_events_row([3, 3, 2])
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            axis_x=axis,
            axis_y=C.y_axis(E.ZMP_MARGIN, y_extents, C.data_px(rows[0])),
            name=f"ZMP margin [m] (negative: outside; {C.MARGIN_COLOUR_KEY})",
            origin=E.ZMP_MARGIN,
            plot_legend=rrb.PlotLegend(visible=False),
        ),
        rrb.TimeSeriesView(
            axis_x=axis,
            axis_y=C.y_axis(E.JOINT_VELOCITY, y_extents, C.data_px(rows[1])),
            name="joint velocity / limit (|x| > 1 is over the limit)",
            origin=E.JOINT_VELOCITY,
            plot_legend=rrb.PlotLegend(visible=False),
        ),
        C.tool_speed_plot(axis, y_extents, C.data_px(rows[2])),
        C.events_view(axis),
        row_shares=rows,
    )
    return rrb.Blueprint(
        rrb.Horizontal(robot, plots, column_shares=[3, 2]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
