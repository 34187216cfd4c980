"""Events: one lane per kind on a state timeline, a text log, and markers just above the tool for the
short ones (impacts)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import rerun as rr

from impactlog import entities as E
from impactlog import kinematics, names
from impactlog.store import Trial
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import Motion, motion_at

EVENT_MARKER_S = 0.15
"""How long an event's marker in the 3-D views stays visible after an instantaneous event [s]."""
EVENT_TICK_S = 0.003
"""Width of a zero-length event on its lane [s]: a tick, about the narrowest the 0.41 viewer draws in the
0.6 s window of `--at` (a 1 ms bar did not show); the lanes otherwise show true durations."""
EVENT_MARKER_MAX_S = 0.25
"""Events up to this long (impacts) get a marker in the 3-D views; longer ones (phases) only a lane [s]."""
EVENT_COLOR = (255, 80, 200)
EVENT_MARKER_LIFT_M = 0.08
"""The marker of an event is drawn this far above the tool [m]: at an impact the tool is at the nail,
and the marker's label ("impact") would be written over the nail target's."""


def stream_events(ctx: StreamContext, trial: Trial, m: Motion) -> None:
    ev = trial.get(names.EVENTS)
    if ev is None or ev.rows == 0:
        return
    codes = ev.attrs.get("codes", [])
    code_col = ev.column("code").astype(int)
    dur = ev.column("duration_s") if "duration_s" in ev.columns else np.zeros(ev.rows)
    labels = [
        str(codes[c])
        if isinstance(codes, Sequence) and 0 <= c < len(codes)
        else str(codes.get(str(c), c))
        if isinstance(codes, Mapping)
        else str(c)
        for c in code_col
    ]
    # state timeline: one lane per kind of event, its name from the start to the end (its true
    # duration; a zero-length event a tick of EVENT_TICK_S); at equal times a clear comes first
    t0 = ev.t_ns
    dur = np.nan_to_num(np.asarray(dur, dtype=np.float64), nan=0.0).clip(min=0.0)
    t1 = t0 + np.maximum(np.round(dur * names.NS_PER_S).astype(np.int64), int(EVENT_TICK_S * names.NS_PER_S))
    lab_arr = np.array(labels, dtype=object)
    for label in dict.fromkeys(labels):
        sel = np.flatnonzero(lab_arr == label)
        times = np.concatenate([t0[sel], t1[sel]])
        is_start = np.concatenate([np.ones(sel.size, int), np.zeros(sel.size, int)])
        order = np.lexsort((is_start, times))
        path = f"{E.EVENT_STATE}/{label}"
        ctx.rec.send_columns(
            path,
            indexes=ctx.index(times[order]),
            columns=rr.StateChange.columns(state=[label] * sel.size).partition(is_start[order]),
        )
        ctx.entities[path] = int(times.shape[0])
    ctx.rec.send_columns(
        E.EVENT_LOG,
        indexes=ctx.index(t0),
        columns=rr.TextLog.columns(text=[f"{lab} ({d * 1e3:.1f} ms)" for lab, d in zip(labels, dur, strict=True)]),
    )
    ctx.entities[E.EVENT_LOG] = ev.rows
    # markers at the tool (else at the base) for the short events (impacts), from their start to their end
    short = np.flatnonzero(dur <= EVENT_MARKER_MAX_S)
    if short.size == 0:
        return
    tools = list(ctx.robot.tools.values())
    q, base = motion_at(ctx.robot, trial, m, t0[short])
    pos = kinematics.frame_pose(ctx.robot, tools[0].frame, q, base)[:, :3, 3] if tools else base[:, :3]
    pos = pos + np.array([0.0, 0.0, EVENT_MARKER_LIFT_M])
    shown_ns = np.maximum(np.round(dur[short] * names.NS_PER_S).astype(np.int64), int(EVENT_MARKER_S * names.NS_PER_S))
    mt = np.concatenate([t0[short], t0[short] + shown_ns])
    order = np.argsort(mt, kind="stable")
    show = np.concatenate([np.ones(short.size, bool), np.zeros(short.size, bool)])[order]
    idx = np.concatenate([np.arange(short.size), np.arange(short.size)])[order][show]
    ctx.rec.log(E.EVENT_MARKERS, rr.Points3D.from_fields(colors=[EVENT_COLOR], radii=0.025), static=True)
    ctx.rec.send_columns(
        E.EVENT_MARKERS,
        indexes=ctx.index(mt[order]),
        columns=rr.Points3D.columns(positions=pos[idx], labels=[labels[short[i]] for i in idx]).partition(
            show.astype(int)
        ),
    )
    ctx.entities[E.EVENT_MARKERS] = int(mt.shape[0])
