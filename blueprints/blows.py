"""``blows``: the blows of a catalog overlaid, time 0 = contact (``impactlog view --catalog``).

One 3-D view holds a robot per blow (the first shown, the others hidden: tick one in the blueprint
panel to see it), beside four plots where every blow is one series of its own colour (the legend is in
the force plot): wrist force magnitude, tool speed, ZMP x and ZMP y.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import rerun.blueprint as rrb
from impactlog.blueprints import LayoutOptions
from impactlog.blueprints import _common as C

from impactlog import entities as E

if TYPE_CHECKING:
    from rerun.encodings import EntityPathLike

PLOT_PX = 440
"""Width (points) of a plot in the reference window (``_common.REFERENCE_WINDOW_PX``): 3 of 5 columns,
two plots side by side."""

BLOW_WINDOW_S = (-0.4, 0.6)
"""The window of every blow around its contact at 0 [s] (``impactlog.catalog.blows.DEFAULT_WINDOW_S``)."""

TITLES = {"force": "wrist force |F| [N]", "tool_speed": "tool speed [m/s]", "zmp_x": "ZMP x [m]", "zmp_y": "ZMP y [m]"}


def blueprint(
    opts: LayoutOptions,
    *,
    blows: Sequence[str] = (),
    shown: Sequence[str] | None = None,
    window_s: tuple[float, float] = BLOW_WINDOW_S,
) -> rrb.Blueprint:
    """The robots of the blows beside the four overlaid plots.

    Args:
        opts: the layout's options (``selection_s`` is around the contact; ``y_extents`` from
            ``BlowsSummary.extents``; ``designed_only`` changes nothing: the blows are measured or simulated).
        blows: the blows' keys (``b01``...); their robots are listed in the 3-D view.
        shown: keys whose robot is visible at first (default: the first blow's).
        window_s: (start, end) [s] of the blows' samples around their contact at 0: without a selection
            the plots show a part of it about the contact (labelled 100 ms ticks, ``_common.at_window``).
    """
    selection_s, y_extents = opts.selection_s, opts.y_extents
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
    axis = C.plot_axis(
        window_s if selection_s is None else selection_s, 0.0 if selection_s is None else opts.focus_s, plot_px=PLOT_PX
    )
    plots = [  # one legend (the colours are the same in the four plots), above the force plot's data
        rrb.TimeSeriesView(
            name=TITLES[q],
            origin=f"{E.BLOW_PLOTS}/{q}",
            axis_x=axis,
            axis_y=C.y_axis(
                f"{E.BLOW_PLOTS}/{q}", y_extents, C.data_px(C.CONTENT_PX / 2), legend_rows=len(blows) if i == 0 else 0
            ),
            plot_legend=rrb.PlotLegend("RightTop", visible=True) if i == 0 else rrb.PlotLegend(visible=False),
        )
        for i, q in enumerate(E.BLOW_QUANTITIES)
    ]
    return rrb.Blueprint(
        rrb.Horizontal(robots, rrb.Grid(*plots, grid_columns=2), column_shares=[2, 3]),
        C.time_panel(opts.speed, selection_s),
        rrb.BlueprintPanel(state="expanded"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )
