"""``design``: the designer's preview: robot, ZMP margin, joint velocity against its limits."""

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
    """The designed robot with ZMP / GCoM / polygon, beside the ZMP margin, joint velocities vs limits and
    the tool speed.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        designed_only: the recording holds a designed motion alone (accepted by every layout; this one
            shows the designed robot either way).
    """
    robot = rrb.Spatial3DView(
        name="designed motion",
        origin="/",
        contents=[
            f"+ {E.robot_root(E.DESIGNED)}/**",  # the designed motion only (not a measured robot)
            f"+ {E.FLOOR}/**",
            f"+ {E.EVENT_MARKERS}",
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,  # with the nail target
        ],
        overrides=C.quiet_floor_labels(),
        eye_controls=C.side_eye(),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            axis_x=C.plot_axis(selection_s), name="ZMP margin [m] (negative: outside)", origin=E.ZMP_MARGIN
        ),
        rrb.TimeSeriesView(
            axis_x=C.plot_axis(selection_s),
            name="joint velocity / limit (|x| > 1 is over the limit)",
            origin=E.JOINT_VELOCITY,
            plot_legend=rrb.PlotLegend(visible=False),
        ),
        C.xyz_plot("tool speed [m/s]", E.TOOL_SPEED, selection_s, note="white |v|"),
        C.events_view(selection_s),
        row_shares=[3, 3, 2, 3],  # the event lanes: four kinds (a DataLogger sample's detected phases) need ~210 px
    )
    return rrb.Blueprint(
        rrb.Horizontal(robot, plots, column_shares=[3, 2]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
