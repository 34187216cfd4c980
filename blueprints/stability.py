"""``stability``: top-down floor view (support polygon, ZMP, GCoM) | ZMP plots against the polygon bounds."""

from __future__ import annotations

import rerun.blueprint as rrb
from impactlog.blueprints import LayoutOptions
from impactlog.blueprints import _common as C

from impactlog import entities as E

PLOT_PX = 760
"""Width (points) of the plots in the reference window (``_common.REFERENCE_WINDOW_PX``): half of it."""


def blueprint(opts: LayoutOptions) -> rrb.Blueprint:
    """The floor seen from above with the ZMP / GCoM trails, beside ZMP x, y (with bounds) and the margin.

    Args:
        opts: the layout's options (``designed_only``: this layout shows the designed robot either way).
    """
    floor = rrb.Spatial3DView(
        name="floor (top-down)",
        origin="/",
        contents=[f"+ {E.FLOOR}/**", f"+ {E.EVENT_MARKERS}"],
        eye_controls=C.top_eye(),
    )
    robot = C.robot_view(
        "robot",
        [f"+ {E.robot_root(E.MEASURED)}/**", f"+ {E.robot_root(E.DESIGNED)}/**", f"+ {E.FLOOR}/**", C.NO_FLOOR_LABELS],
        C.side_eye(2.3),
    )
    y_extents = opts.y_extents
    axis = C.plot_axis(opts.selection_s, opts.focus_s, plot_px=PLOT_PX)
    rows = C.with_events_row([3, 3, 2])
    plots = rrb.Vertical(
        *(
            C.scalar_plot(
                f"ZMP {a} [m] and polygon bounds: {C.ZMP_COLOUR_KEY}",
                E.zmp_plot(a),
                axis,
                y_extents,
                C.data_px(rows[0]),
            )
            for a in "xy"
        ),
        C.zmp_margin_plot(axis, y_extents, C.data_px(rows[2])),
        C.events_view(axis),
        row_shares=rows,
    )
    return C.layout(rrb.Horizontal(rrb.Vertical(floor, robot, row_shares=[3, 2]), plots, column_shares=[1, 1]), opts)
