"""``compare``: the designed motion as a ghost over the measured one | joint tracking error."""

from __future__ import annotations

import rerun.blueprint as rrb
from impactlog.blueprints import LayoutOptions
from impactlog.blueprints import _common as C

from impactlog import entities as E

PLOT_PX = 300
"""Width (points) of a tracking-error plot in the reference window (``_common.REFERENCE_WINDOW_PX``): 2 of
5 columns, two plots side by side."""
ROW_SHARES = (4, 3, 2)
"""Rows above the event view: the tracking-error grid (two rows), the joints (tabs), the tool speed."""
TAB_BAR_PX = 24.0
"""Height (points) of a tab container's tab bar."""
KEY_PX = 215.0
"""Height (points) of the joint colour key below the 3-D view (a table of 5 limbs)."""


def blueprint(opts: LayoutOptions) -> rrb.Blueprint:
    """Ghost over measured robot beside the joint error (designed - measured) and both joint angles.

    Args:
        opts: the layout's options (``designed_only``: this layout shows the designed robot either way).
    """
    overlay = C.robot_view(
        "designed (ghost) over measured",
        [
            f"+ {E.robot_root(E.MEASURED)}/**",
            f"+ {E.robot_root(E.DESIGNED)}/**",
            f"+ {E.FOOTPRINTS}",
            f"+ {E.EVENT_MARKERS}",
        ],
        C.side_eye(),
    )
    y_extents = opts.y_extents
    axis = C.plot_axis(opts.selection_s, opts.focus_s, plot_px=PLOT_PX)
    limbs = ("rarm", "larm", "rleg", "lleg")
    rows = C.with_events_row(ROW_SHARES)
    error = rrb.Grid(
        *C.limb_plots(
            "tracking error [rad]", [E.JOINTS_ERROR], axis, limbs, y_extents=y_extents, height_px=C.data_px(rows[0] / 2)
        ),
        grid_columns=2,
    )
    joints = rrb.Tabs(
        *C.limb_plots(
            "joints, designed (light) vs measured [rad]",
            [E.JOINTS_DESIGNED, E.JOINTS_MEASURED],
            axis,
            y_extents=y_extents,
            height_px=C.data_px(rows[1] - TAB_BAR_PX),
        ),
        active_tab=0,
    )
    plots = rrb.Vertical(
        error,
        joints,
        C.tool_speed_plot(axis, y_extents, C.data_px(rows[2])),
        C.events_view(axis),
        row_shares=rows,
    )
    left = rrb.Vertical(overlay, C.joint_key_view(), row_shares=[C.CONTENT_PX - KEY_PX, KEY_PX])
    return C.layout(rrb.Horizontal(left, plots, column_shares=[3, 2]), opts)
