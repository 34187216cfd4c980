"""The blows of a catalog overlaid in one recording, time 0 = contact (``impactlog view --catalog``).

Every selected blow (``impactlog.catalog.blows.select_blows``) gets its own colour, four series
(wrist force magnitude, tool speed, ZMP x, ZMP y) under ``/plots/blows/<quantity>/<key>`` and, when
it was analysed with a robot, its robot (``/blows/<key>``, tinted with that colour) moving through
the window. Nothing is computed here: the arrays are the analysis's (``trial_arrays``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from impactlog import entities as E
from impactlog import names
from impactlog.catalog.blows import BlowSelection
from impactlog.stream.context import CHUNK_ROWS, StreamContext
from impactlog.stream.motion import joint_signal, prepare_motion
from impactlog.stream.robots import stream_robot
from impactlog.stream.scene_rate import SCENE_RATE_HZ

#: one colour per blow (matplotlib's tab10, then tab10 darker), cycled past 20 blows
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
    (16, 60, 90), (128, 64, 7), (22, 80, 22), (107, 20, 20), (74, 52, 95),
    (70, 43, 38), (114, 60, 97), (64, 64, 64), (94, 95, 17), (12, 95, 104),
)  # fmt: skip


@dataclass(frozen=True)
class BlowsSummary:
    """What was sent: the blows' keys and labels, which have a robot, notes, and the plots' (min, max) by
    entity (``StreamContext.extents``: the layout's y ranges)."""

    keys: tuple[str, ...]
    labels: tuple[str, ...]
    robots: tuple[str, ...]
    notes: tuple[str, ...]
    extents: Mapping[str, tuple[float, float]] = field(default_factory=dict)


def stream_blows(
    selection: BlowSelection, *, recording: rr.RecordingStream, scene_rate_hz: float | None = SCENE_RATE_HZ
) -> BlowsSummary:
    """Send the selected blows to ``recording`` (plots at full rate, robots at ``scene_rate_hz``)."""
    notes: list[str] = []
    robots: list[str] = []
    extents: dict[str, tuple[float, float]] = {}
    for i, b in enumerate(selection.blows):
        rgb = PALETTE[i % len(PALETTE)]
        ctx = StreamContext(rec=recording, robot=b.robot, start_ns=None, chunk_rows=CHUNK_ROWS)
        t_ns = np.round(b.t_s * names.NS_PER_S).astype(np.int64)
        series = {"force": b.force_n, "tool_speed": b.tool_speed_mps}
        if b.zmp_xy is not None:
            series |= {"zmp_x": b.zmp_xy[:, 0], "zmp_y": b.zmp_xy[:, 1]}
        for q in E.BLOW_QUANTITIES:
            v = series.get(q)
            if v is not None:
                ctx.scalars(E.blow_plot(q, b.key), t_ns, v, [b.label], colors=[rgb])
        if b.robot is not None and joint_signal(b.trial) in b.trial:
            _, scene = prepare_motion(
                ctx, b.trial, b.label, signal=joint_signal(b.trial), scene_rate_hz=scene_rate_hz, velocities=False
            )
            stream_robot(ctx, E.blow_copy(b.key), scene, (*rgb, 255))
            robots.append(b.key)
        missing = [q for q in E.BLOW_QUANTITIES if series.get(q) is None]
        if missing:
            notes.append(f"{b.label}: no {', '.join(missing)} (analysed without them)")
        notes += [f"{b.label}: {n}" for n in ctx.notes if "held at half-sitting" in n or "no 'base'" in n]
        extents |= ctx.extents  # one entity per blow
    text = [
        f"{len(selection.blows)} of {selection.matched} blows matching {selection.where or '(all)'}"
        + (f" (at most {selection.limit}: --max-blows)" if selection.matched > len(selection.blows) else ""),
        "time 0 = each blow's contact; one colour per blow:",
        *(f"- {b.label}: peak {b.peak_force_n:.1f} N, tool speed {b.tool_speed_before_mps or float('nan'):.3f} m/s, "
          f"{b.source}" for b in selection.blows),
        *notes,
    ]  # fmt: skip
    recording.log(E.NOTES, rr.TextDocument("\n".join(text), media_type=rr.MediaType.MARKDOWN), static=True)
    return BlowsSummary(
        keys=tuple(b.key for b in selection.blows),
        labels=tuple(b.label for b in selection.blows),
        robots=tuple(robots),
        notes=tuple(notes),
        extents=extents,
    )
