"""``design``: the designer's preview: robot, ZMP margin, joint velocity against its limits."""

from __future__ import annotations

import rerun.blueprint as rrb
from impactlog.blueprints import LayoutOptions
from impactlog.blueprints import _common as C

from impactlog import entities as E

PLOT_PX = 600
"""Width (points) of the plots in the reference window (``_common.REFERENCE_WINDOW_PX``): 2 of 5 columns."""


def blueprint(opts: LayoutOptions) -> rrb.Blueprint:
    """The designed robot with ZMP / GCoM / polygon, beside the ZMP margin, joint velocities vs limits and
    the tool speed.

    Args:
        opts: the layout's options (``designed_only``: this layout shows the designed robot either way).
    """
    robot = C.robot_view(  # the designed motion only (not a measured robot), with the nail target
        "designed motion",
        [f"+ {E.robot_root(E.DESIGNED)}/**", f"+ {E.FLOOR}/**", C.NO_FLOOR_LABELS, f"+ {E.EVENT_MARKERS}"],
        C.side_eye(),
    )
    y_extents = opts.y_extents
    axis = C.plot_axis(opts.selection_s, opts.focus_s, plot_px=PLOT_PX)
    rows = C.with_events_row([3, 3, 2])
    plots = rrb.Vertical(
        C.zmp_margin_plot(axis, y_extents, C.data_px(rows[0])),
        C.scalar_plot(
            "joint velocity / limit (|x| > 1 is over the limit)", E.JOINT_VELOCITY, axis, y_extents, C.data_px(rows[1])
        ),
        C.tool_speed_plot(axis, y_extents, C.data_px(rows[2])),
        C.events_view(axis),
        row_shares=rows,
    )
    return C.layout(rrb.Horizontal(robot, plots, column_shares=[3, 2]), opts)
