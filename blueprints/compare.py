"""``compare``: the designed motion as a ghost over the measured one | joint tracking error."""

from __future__ import annotations

from collections.abc import Mapping

import rerun.blueprint as rrb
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


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
    focus_s: float | None = None,
    designed_only: bool = False,
    y_extents: Mapping[str, tuple[float, float]] | None = None,
) -> rrb.Blueprint:
    """Ghost over measured robot beside the joint error (designed - measured) and both joint angles.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        focus_s: the event's time [s] in the selection (``--at``): the plots' window is placed around it.
        designed_only: the recording holds a designed motion alone (accepted by every layout; this one
            shows the designed robot either way).
        y_extents: (min, max) of the plots' data by entity (``StreamSummary.extents``): y ranges with at
            least three labelled ticks (``_common.readable_range``); None: the viewer's.
    """
    overlay = rrb.Spatial3DView(
        name="designed (ghost) over measured",
        origin="/",
        contents=[
            f"+ {E.robot_root(E.MEASURED)}/**",
            f"+ {E.robot_root(E.DESIGNED)}/**",
            f"+ {E.FOOTPRINTS}",
            f"+ {E.EVENT_MARKERS}",
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,
        ],
        overrides=C.quiet_floor_labels(),
        eye_controls=C.side_eye(),
    )
    axis = C.plot_axis(selection_s, focus_s, plot_px=PLOT_PX)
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
    return rrb.Blueprint(
        rrb.Horizontal(left, plots, column_shares=[3, 2]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
