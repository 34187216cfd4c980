"""``blows``: the blows of a catalog overlaid, time 0 = contact (``impactlog view --catalog``).

One 3-D view holds a robot per blow (the first shown, the others hidden: tick one in the blueprint
panel to see it), beside four plots where every blow is one series of its own colour (the legend is in
the force plot): wrist force magnitude, tool speed, ZMP x and ZMP y.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import rerun.blueprint as rrb
from impactlog.blueprints import _common as C

from impactlog import entities as E

if TYPE_CHECKING:
    from rerun.encodings import EntityPathLike

TITLES = {"force": "wrist force |F| [N]", "tool_speed": "tool speed [m/s]", "zmp_x": "ZMP x [m]", "zmp_y": "ZMP y [m]"}


def blueprint(
    *,
    speed: float = C.DEFAULT_SPEED,
    selection_s: tuple[float, float] | None = None,
    blows: Sequence[str] = (),
    shown: Sequence[str] | None = None,
) -> rrb.Blueprint:
    """The robots of the blows beside the four overlaid plots.

    Args:
        speed: default playback speed (1.0 = real time).
        selection_s: (start, end) [s] around the contact to open playing in a loop; None: paused.
        blows: the blows' keys (``b01``...); their robots are listed in the 3-D view.
        shown: keys whose robot is visible at first (default: the first blow's).
    """
    visible = set(blows[:1] if shown is None else shown)
    hidden: dict[EntityPathLike, rrb.EntityBehavior] = {
        E.robot_root(E.blow_copy(k)): rrb.EntityBehavior(visible=False) for k in blows if k not in visible
    }
    robots = rrb.Spatial3DView(
        name="robots (one per blow: show it in the blueprint panel)",
        origin="/",
        contents=["+ /**", f"- {E.PLOTS}/**", f"- {E.NOTES}"],  # the blow_<key> robots, whatever the keys
        overrides=hidden,
        eye_controls=C.side_eye(),
    )
    plots = [  # one legend (the colours are the same in the four plots), where the force plot is empty
        rrb.TimeSeriesView(
            name=TITLES[q],
            origin=f"{E.BLOW_PLOTS}/{q}",
            axis_x=C.plot_axis(selection_s),
            plot_legend=rrb.PlotLegend("RightTop", visible=True) if i == 0 else rrb.PlotLegend(visible=False),
        )
        for i, q in enumerate(E.BLOW_QUANTITIES)
    ]
    return rrb.Blueprint(
        rrb.Horizontal(robots, rrb.Grid(*plots, grid_columns=2), column_shares=[2, 3]),
        C.time_panel(speed, selection_s),
        rrb.BlueprintPanel(state="expanded"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )
