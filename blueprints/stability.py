"""``stability``: top-down floor view (support polygon, ZMP, GCoM) | ZMP plots against the polygon bounds."""

from __future__ import annotations

from collections.abc import Mapping

import rerun.blueprint as rrb
from impactlog.blueprints import _common as C

from impactlog import entities as E

PLOT_PX = 760
"""Width (points) of the plots in the reference window (``_common.REFERENCE_WINDOW_PX``): half of it."""


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
    focus_s: float | None = None,
    designed_only: bool = False,
    y_extents: Mapping[str, tuple[float, float]] | None = None,
) -> rrb.Blueprint:
    """The floor seen from above with the ZMP / GCoM trails, beside ZMP x, y (with bounds) and the margin.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        focus_s: the event's time [s] in the selection (``--at``): the plots' window is placed around it.
        designed_only: the recording holds a designed motion alone (accepted by every layout; this one
            shows the designed robot either way).
        y_extents: (min, max) of the plots' data by entity (``StreamSummary.extents``): y ranges with at
            least three labelled ticks (``_common.readable_range``); None: the viewer's.
    """
    floor = rrb.Spatial3DView(
        name="floor (top-down)",
        origin="/",
        contents=[f"+ {E.FLOOR}/**", f"+ {E.EVENT_MARKERS}"],
        eye_controls=C.top_eye(),
    )
    robot = rrb.Spatial3DView(
        name="robot",
        origin="/",
        contents=[
            f"+ {E.robot_root(E.MEASURED)}/**",
            f"+ {E.robot_root(E.DESIGNED)}/**",
            f"+ {E.FLOOR}/**",
            C.NO_FLOOR_LABELS,
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,
        ],
        overrides=C.quiet_floor_labels(),
        eye_controls=C.side_eye(2.3),
    )
    axis = C.plot_axis(selection_s, focus_s, plot_px=PLOT_PX)
    rows = C.with_events_row([3, 3, 2])
    plots = rrb.Vertical(
        *(
            rrb.TimeSeriesView(
                axis_x=axis,
                axis_y=C.y_axis(E.zmp_plot(a), y_extents, C.data_px(rows[0])),
                name=f"ZMP {a} [m] and polygon bounds: {C.ZMP_COLOUR_KEY}",
                origin=E.zmp_plot(a),
                plot_legend=rrb.PlotLegend(visible=False),
            )
            for a in "xy"
        ),
        rrb.TimeSeriesView(
            axis_x=axis,
            axis_y=C.y_axis(E.ZMP_MARGIN, y_extents, C.data_px(rows[2])),
            name=f"ZMP margin [m] (negative: outside; {C.MARGIN_COLOUR_KEY})",
            origin=E.ZMP_MARGIN,
            plot_legend=rrb.PlotLegend(visible=False),
        ),
        C.events_view(axis),
        row_shares=rows,
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(floor, robot, row_shares=[3, 2]), plots, column_shares=[1, 1]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
