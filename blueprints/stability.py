"""``stability``: top-down floor view (support polygon, ZMP, GCoM) | ZMP plots against the polygon bounds."""

from __future__ import annotations

import rerun.blueprint as rrb
from impactlog.blueprints import _common as C

from impactlog import entities as E


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
    designed_only: bool = False,
) -> rrb.Blueprint:
    """The floor seen from above with the ZMP / GCoM trails, beside ZMP x, y (with bounds) and the margin.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        designed_only: the recording holds a designed motion alone (accepted by every layout; this one
            shows the designed robot either way).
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
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,
        ],
        overrides=C.quiet_floor_labels(),
        eye_controls=C.side_eye(2.3),
    )
    plots = rrb.Vertical(
        *(
            rrb.TimeSeriesView(
                axis_x=C.plot_axis(selection_s),
                name=f"ZMP {a} [m] and polygon bounds: {C.ZMP_COLOUR_KEY}",
                origin=E.zmp_plot(a),
                plot_legend=rrb.PlotLegend(visible=False),
            )
            for a in "xy"
        ),
        rrb.TimeSeriesView(
            axis_x=C.plot_axis(selection_s),
            name="ZMP margin [m] (negative: outside)",
            origin=E.ZMP_MARGIN,
            plot_legend=rrb.PlotLegend(visible=False),
        ),
        C.events_view(selection_s),
        row_shares=[3, 3, 2, 3],  # the event lanes: four kinds (a DataLogger sample's detected phases) need ~210 px
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(floor, robot, row_shares=[3, 2]), plots, column_shares=[1, 1]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
