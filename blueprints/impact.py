"""``impact``: the force model | the torque model | the wrench plots (the analysis layout)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import rerun.blueprint as rrb
from impactlog.blueprints import _common as C

from impactlog import entities as E
from impactlog.names import FORCE_SENSORS

PLOT_PX = 300
"""Width (points) of a wrench plot in the reference window (``_common.REFERENCE_WINDOW_PX``): 2 of 5
columns, two plots side by side."""
PLOT_H_PX = 108
"""Height (points) of a wrench plot's data area in the reference window (4 rows above the event view),
measured in a render."""


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
    focus_s: float | None = None,
    sensors: Sequence[str] = FORCE_SENSORS,
    designed_only: bool = False,
    y_extents: Mapping[str, tuple[float, float]] | None = None,
) -> rrb.Blueprint:
    """Two 3-D views of the measured robot (force arrows | torque arrows) beside the wrench plots.

    Args:
        speed: default playback speed (1.0 = real time; 0.0625 = 1/16 for the impact phase).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        focus_s: the event's time [s] in the selection (``--at``): the plots' window is placed around it.
        sensors: F/T sensor names whose components are plotted.
        designed_only: the recording holds a designed motion alone (``.pos``, ``.seq``, a task): the
            views draw its robot (else the measured one, without the ghost).
        y_extents: (min, max) of each wrench plot's data by its entity (``StreamSummary.extents``): y ranges
            with at least three labelled ticks (``_common.readable_range``); None: the viewer's.
    """
    robot = E.robot_root(E.DESIGNED if designed_only else E.MEASURED)
    force = rrb.Spatial3DView(
        name="force model",
        origin="/",
        contents=[
            f"+ {robot}/**",
            f"+ {E.FORCES}/**",
            f"+ {E.FLOOR}/**",
            C.NO_FLOOR_LABELS,
            f"+ {E.EVENT_MARKERS}",
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,
            f"+ {E.WRENCH_SCALE_NOTE}",
        ],
        overrides=C.quiet_floor_labels(),
        eye_controls=C.side_eye(),
    )
    torque = rrb.Spatial3DView(
        name="torque model",
        origin="/",
        contents=[
            f"+ {E.robot_root(E.DESIGNED) if designed_only else E.robot_root(E.TORQUE_MODEL)}/**",
            f"+ {E.TORQUES}/**",
            f"+ {E.FOOTPRINTS}",
            f"+ {E.EVENT_MARKERS}",
            C.SCENE_CONTENTS,
            C.NO_FLOOR_SCALE,
        ],
        eye_controls=C.oblique_eye(3.3),  # the y torques (a swing in the x-z plane) point along the side view
    )
    axis = C.plot_axis(selection_s, focus_s, plot_px=PLOT_PX)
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
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Horizontal(force, torque), plots, column_shares=[3, 2]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
