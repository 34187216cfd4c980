"""``compare``: the designed motion as a ghost over the measured one | joint tracking error."""

from __future__ import annotations

import rerun.blueprint as rrb
from impactlog.blueprints import _common as C

from impactlog import entities as E


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
) -> rrb.Blueprint:
    """Ghost over measured robot beside the joint error (designed - measured) and both joint angles.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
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
        ],
        eye_controls=C.side_eye(),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            axis_x=C.plot_axis(selection_s),
            name="joint tracking error: designed - measured [rad]",
            origin=E.JOINTS_ERROR,
            plot_legend=rrb.PlotLegend(visible=False),
        ),
        rrb.TimeSeriesView(
            axis_x=C.plot_axis(selection_s),
            name="joints: designed vs measured [rad]",
            plot_legend=rrb.PlotLegend(visible=False),
            origin=E.JOINT_PLOTS,
            contents=[f"+ {E.JOINTS_DESIGNED}", f"+ {E.JOINTS_MEASURED}"],
        ),
        rrb.TimeSeriesView(axis_x=C.plot_axis(selection_s), name="tool speed [m/s]", origin=E.TOOL_SPEED),
        C.events_view(selection_s),
        row_shares=[3, 3, 2, 3],  # the event lanes: four kinds (a DataLogger sample's detected phases) need ~210 px
    )
    return rrb.Blueprint(
        rrb.Horizontal(overlay, plots, column_shares=[3, 2]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
