"""``compare``: the designed motion as a ghost over the measured one | joint tracking error."""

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
    """Ghost over measured robot beside the joint error (designed - measured) and both joint angles.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] to open playing in a loop (an event); None: paused.
        designed_only: the recording holds a designed motion alone (accepted by every layout; this one
            shows the designed robot either way).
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
    limbs = ("rarm", "larm", "rleg", "lleg")
    error = rrb.Grid(*C.limb_plots("tracking error [rad]", [E.JOINTS_ERROR], selection_s, limbs), grid_columns=2)
    joints = rrb.Tabs(
        *C.limb_plots(
            "joints, designed (light) vs measured [rad]", [E.JOINTS_DESIGNED, E.JOINTS_MEASURED], selection_s
        ),
        active_tab=0,
    )
    plots = rrb.Vertical(
        error,
        joints,
        C.xyz_plot("tool speed [m/s]", E.TOOL_SPEED, selection_s, note="white |v|"),
        C.events_view(selection_s),
        row_shares=[4, 3, 2, 3],  # the event lanes: four kinds (a DataLogger sample's detected phases) need ~210 px
    )
    return rrb.Blueprint(
        rrb.Horizontal(overlay, plots, column_shares=[3, 2]),
        C.time_panel(speed, selection_s),
        *C.panels(),
        collapse_panels=False,
    )
