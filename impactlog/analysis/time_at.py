"""Where to open a recording: an event (``impact:2``) or a time (``0.655``) of a trial, and a window
around it (what ``impactlog view --at`` and ``impactlog.stream.convert_to_rrd`` open at).

The events are the trial's ``events`` signal; where it has none (a DataLogger or MCAP log), or not
the kind asked for, those that ``analyze_trial`` detects (impacts and their phases).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from impactlog import names
from impactlog.analysis.events import EVENT_CODES, event_labels, events_signal
from impactlog.analysis.trial import analyze_trial
from impactlog.errors import ImpactlogError, ViewerError
from impactlog.robot import load_robot
from impactlog.store import Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

AT_BEFORE_S = 0.25
"""``--at``: the time selection starts this long before the event [s]."""
AT_AFTER_S = 0.35
"""``--at``: the time selection ends this long after the end of the event [s]."""
_AT_EVENT = re.compile(r"([A-Za-z_][\w-]*)(?::(\d+))?")
_AT_SECONDS = re.compile(r"([-+]?\d+(?:\.\d*)?|[-+]?\.\d+)\s*s?")


@dataclass(frozen=True)
class TimeAt:
    """Where ``--at`` opens a recording.

    Args:
        t_s: the time cursor [s] on the ``time`` timeline (the trial's clock).
        label: what is there, e.g. "impact 2 of 3 at 3.300 s (events signal)".
        selection_s: (start, end) [s] of the time selection around it (within the trial).
    """

    t_s: float
    label: str
    selection_s: tuple[float, float]


def _analysis_robot(trial: Trial, robot: RobotModel | None) -> RobotModel | None:
    """The robot model for the analysis: ``robot``, else the trial's (the tool speed gives the swing
    phases); None for a trial without joint angles (forces only)."""
    if names.Q not in trial:
        return None
    return robot if robot is not None else load_robot(trial.robot or "tetsu")


def trial_events(
    trial: Trial, *, robot: RobotModel | None = None, detect: bool = False
) -> tuple[list[tuple[str, float, float]], str]:
    """The events of a trial as (code, start [s], duration [s]) rows in time order, and their origin.

    Args:
        trial: the trial; its ``events`` signal is used when it has one.
        robot: RobotModel for the analysis (tool speed: swing phases); None: the trial's robot.
        detect: run ``impactlog.analysis`` detection even if the trial has events (rows of the codes the
            trial does not have are added).

    Raises:
        ViewerError: no events signal and the analysis fails (its message is included).
    """
    rows: list[tuple[str, float, float]] = []
    origin = []
    ev = trial.get(names.EVENTS)
    if ev is not None and ev.rows:
        dur = ev.column("duration_s") if "duration_s" in ev.columns else np.zeros(ev.rows)
        rows += [(c, float(t), float(d)) for c, t, d in zip(event_labels(ev), ev.t_s, dur, strict=True)]
        origin.append("events signal")
    if detect or not rows:
        try:
            rep = analyze_trial(trial, robot=_analysis_robot(trial, robot))
        except ImpactlogError as exc:
            if rows:
                return sorted(rows, key=lambda r: r[1]), " + ".join(origin)
            raise ViewerError(
                f"--at: the trial has no '{names.EVENTS}' signal and the impact analysis failed: {exc}"
            ) from None
        found = events_signal(rep.impacts, sensor=rep.sensor)
        if found.rows:
            dur = found.column("duration_s")
            have = {r[0] for r in rows}  # the trial's own events win over detected ones of the same code
            rows += [
                (c, float(t), float(d))
                for c, t, d in zip(event_labels(found), found.t_s, dur, strict=True)
                if c not in have
            ]
        origin.append(f"impact analysis on {rep.sensor}")
    return sorted(rows, key=lambda r: r[1]), " + ".join(origin)


def with_detected_events(trial: Trial, *, robot: RobotModel | None = None) -> tuple[Trial, str | None]:
    """The trial, plus the impacts and phases ``impactlog.analysis`` finds when it has no events.

    A DataLogger or MCAP log carries no events; without this the viewer's event lanes and markers
    stay empty. Nothing is added when the analysis cannot run on the trial.

    Returns:
        The trial (the same object when nothing was added) and a one-line note of what was done (None
        when the trial has its own events or the analysis found none).
    """
    if names.EVENTS in trial:
        return trial, None
    try:
        rep = analyze_trial(trial, robot=_analysis_robot(trial, robot))
    except ImpactlogError as exc:
        return trial, f"no events drawn: the impact analysis could not run ({exc})"
    found = events_signal(rep.impacts, sensor=rep.sensor)
    if not found.rows:
        return trial, None
    out = trial.with_signals([*trial, found])
    out.notes.append(f"events: {len(rep.impacts)} impact(s) detected on {rep.sensor} by impactlog.analysis")
    return out, f"events: {len(rep.impacts)} impact(s) and their phases detected on {rep.sensor}"


def resolve_at(trial: Trial, spec: str, *, robot: RobotModel | None = None) -> TimeAt:
    """Where ``--at SPEC`` puts the time cursor in ``trial``: ``EVENT[:N]`` (N-th, from 1) or ``SECONDS``.

    Raises:
        ViewerError: the spec does not parse, the event is not there (the message lists the events
            the trial has, with their counts), or the time is outside the trial.
    """
    t0, t1 = trial.t_start_ns / names.NS_PER_S, trial.t_end_ns / names.NS_PER_S
    text = str(spec).strip()
    if m := _AT_SECONDS.fullmatch(text):
        t, dur, label = float(m.group(1)), 0.0, f"{float(m.group(1)):.3f} s"
    elif m := _AT_EVENT.fullmatch(text):
        code, n = m.group(1), int(m.group(2) or 1)
        rows, origin = trial_events(trial, robot=robot)
        hits = [r for r in rows if r[0] == code]
        if not hits and code in EVENT_CODES and "analysis" not in origin:
            rows, origin = trial_events(trial, robot=robot, detect=True)
            hits = [r for r in rows if r[0] == code]
        if not 1 <= n <= len(hits):
            counts = {c: sum(1 for r in rows if r[0] == c) for c in dict.fromkeys(r[0] for r in rows)}
            have = ", ".join(f"{c} ({k})" for c, k in counts.items()) or "none"
            what = f"no '{code}' event" if not hits else f"only {len(hits)} '{code}' event(s), not {n}"
            raise ViewerError(f"--at {text}: {what} in the trial ({origin}); its events: {have}")
        _, t, dur = hits[n - 1]
        label = f"{code} {n} of {len(hits)} at {t:.3f} s ({origin})"
    else:
        raise ViewerError(
            f"--at: expected EVENT[:N] (e.g. impact:2, the 2nd impact) or SECONDS (e.g. 0.655), found '{text}'"
        )
    if not t0 <= t <= t1:
        raise ViewerError(f"--at {text}: {t:.3f} s is outside the trial, which runs from {t0:.3f} to {t1:.3f} s")
    sel = (max(t0, t - AT_BEFORE_S), min(t1, t + max(dur, 0.0) + AT_AFTER_S))
    if not sel[1] > sel[0]:
        sel = (t0, t1 if t1 > t0 else t0 + 1e-3)
    return TimeAt(t_s=float(t), label=label, selection_s=(float(sel[0]), float(sel[1])))
