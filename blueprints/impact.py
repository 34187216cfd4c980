"""``impact``: the force model | the torque model | the wrench plots (the analysis layout)."""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb
from impactlog.blueprints import LayoutOptions
from impactlog.blueprints import _common as C

from impactlog import entities as E
from impactlog.names import FORCE_SENSORS

PLOT_PX = 300
"""Width (points) of a wrench plot in the reference window (``_common.REFERENCE_WINDOW_PX``): 2 of 5
columns, two plots side by side."""
PLOT_H_PX = 108
"""Height (points) of a wrench plot's data area in the reference window (4 rows above the event view),
measured in a render."""


def blueprint(opts: LayoutOptions, *, sensors: Sequence[str] = FORCE_SENSORS) -> rrb.Blueprint:
    """Two 3-D views of the measured robot (force arrows | torque arrows) beside the wrench plots.

    Args:
        opts: the layout's options (``designed_only``: the views draw the designed robot, else the measured
            one, without the ghost).
        sensors: F/T sensor names whose components are plotted.
    """
    designed_only, y_extents = opts.designed_only, opts.y_extents
    robot = E.robot_root(E.DESIGNED if designed_only else E.MEASURED)
    force = C.robot_view(
        "force model",
        [
            f"+ {robot}/**",
            f"+ {E.FORCES}/**",
            f"+ {E.FLOOR}/**",
            C.NO_FLOOR_LABELS,
            f"+ {E.EVENT_MARKERS}",
            f"+ {E.WRENCH_SCALE_NOTE}",
        ],
        C.side_eye(),
    )
    torque = C.robot_view(
        "torque model",
        [
            f"+ {E.robot_root(E.DESIGNED) if designed_only else E.robot_root(E.TORQUE_MODEL)}/**",
            f"+ {E.TORQUES}/**",
            f"+ {E.FOOTPRINTS}",
            f"+ {E.EVENT_MARKERS}",
        ],
        C.oblique_eye(3.3),  # the y torques (a swing in the x-z plane) point along the side view
        quiet_labels=False,
    )
    axis = C.plot_axis(opts.selection_s, opts.focus_s, plot_px=PLOT_PX)
    grid = [
        C.xyz_plot(
            f"{s} {group} [{unit}]",
            E.wrench_component_plot(s, group),
            axis,
            axis_y=C.y_axis(E.wrench_component_plot(s, group), y_extents, PLOT_H_PX),
        )
        for s in sensors
        for group, unit in (("force", "N"), ("torque", "N m"))
    ]
    plots = rrb.Vertical(rrb.Grid(*grid, grid_columns=2), C.events_view(axis), row_shares=C.with_events_row([1]))
    return C.layout(rrb.Horizontal(rrb.Horizontal(force, torque), plots, column_shares=[3, 2]), opts)
