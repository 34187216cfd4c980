"""Impact analysis of a Trial: gather the arrays (force, tool velocity, ZMP, polygon) and measure.

``analyze_arrays`` runs on plain arrays (no robot needed); ``analyze_trial`` takes a Trial and,
with a robot model, rotates the wrist force into the world, computes the tool velocity from the
measured joints (Jacobian x filtered dq), the ZMP from the foot wrenches and the support polygon.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from impactlog import names
from impactlog.analysis.arrays import AnalysisParams, analyze_arrays, detect_with_motion
from impactlog.analysis.compare import (
    DesignComparison,
    ZmpComparison,
    align_offset_s,
    compare_zmp_responses,
)
from impactlog.analysis.design_comparison import compare_design
from impactlog.analysis.detection import ForceStage, force_rejection, force_stage
from impactlog.analysis.events import swing_phases
from impactlog.analysis.report import ImpactReport
from impactlog.analysis.trial_arrays import ArraySource, TrialArrays
from impactlog.analysis.zmp_polygon import zmp_and_polygon
from impactlog.errors import AnalysisError
from impactlog.robot.model import RobotModel
from impactlog.spatial import row_norms
from impactlog.store import Trial


def analyze_trial(
    trial: Trial,
    *,
    robot: RobotModel | None = None,
    sensor: str | None = None,
    tool: str | None = None,
    design: Trial | None = None,
    design_offset_s: float | None = None,
    no_contact: Trial | None = None,
    params: AnalysisParams | None = None,
    source: str = "",
    around_impacts: bool = True,
) -> ImpactReport:
    """Find and measure every impact of a trial; compare with a design and a run without the collision.

    Args:
        trial: the measured (or simulated) trial; needs ``wrench/<sensor>``; ``q`` (and ``dq``,
            ``base``, the foot wrenches or ``zmp``) for the tool speed and the ZMP.
        robot: the robot the joints belong to (None: force and ZMP metrics only).
        sensor: F/T sensor (default: ``rhsensor``, ``lhsensor``, or the only wrench).
        tool: robot tool whose speed is measured (default: the robot's first tool).
        design: the designed motion (a Trial with ``q`` and a contact time in its events or meta).
        design_offset_s: designed t = 0 on the measured clock [s]; None aligns by the joints.
        no_contact: a run of the same motion without the collision.
        params: windows and thresholds.
        source: name of the input for the report.
        around_impacts: compute the tool velocity and the ZMP only where the metrics read them (around
            each candidate impact, over its swing and swing-back; see :func:`fill_around_impacts`), not
            over the whole log; the report is the same (False: over the whole log; always so with
            ``no_contact``).
    """
    p = params or AnalysisParams()
    lazy = around_impacts and no_contact is None  # the base's rows only where the spans read them
    src = ArraySource(trial, robot=robot, sensor=sensor, tool=tool, params=p, lazy_base=lazy)
    stage = None
    if around_impacts and no_contact is None:
        stage = force_stage(src.t, src.force, p.detection)
        fill_around_impacts(src, stage, p)
    else:
        src.fill_all()
    arr = src.arrays()
    rep = analyze_arrays(
        arr.t_s,
        arr.force,
        tool_velocity=arr.tool_velocity,
        tool_velocity_after=arr.tool_velocity_after,
        zmp_xy=arr.zmp_xy,
        polygon=arr.polygon,
        tool_mass_kg=arr.tool_mass_kg,
        params=p,
        source=source or (trial.sources[0] if trial.sources else "trial"),
        sensor=src.sensor,
        force_frame=arr.force_frame,
        robot=robot.name if robot is not None else "",
        tool=arr.tool,
        speed_source=arr.speed_source,
        zmp_source=arr.zmp_source,
        notes=arr.notes,
        stage=stage,
    )
    notes = list(rep.notes)
    dcmp: DesignComparison | None = None
    if design is not None:
        dcmp, dn = compare_design(trial, design, rep, robot=robot, offset_s=design_offset_s)
        notes += dn
    zcmp: ZmpComparison | None = None
    if no_contact is not None:
        zcmp = compare_no_contact(trial, arr, rep, no_contact, robot=robot)
    return replace(rep, design=dcmp, no_contact=zcmp, notes=tuple(notes))


def compare_no_contact(
    trial: Trial, arr: TrialArrays, report: ImpactReport, other: Trial, *, robot: RobotModel | None = None
) -> ZmpComparison:
    """ZMP response of ``trial`` (first impact) vs ``other``, a run of the same motion without the collision."""
    if not report.impacts:
        raise AnalysisError("no impact found, so there is no response to compare with the run without collision")
    if arr.zmp_xy is None:
        raise AnalysisError("the trial has no ZMP (zmp signal, or foot wrenches with a robot) to compare")
    sensor = report.sensor if names.wrench(report.sensor) in other else None
    clock = other[names.wrench(sensor)].t_ns if sensor else None
    if clock is None:
        zs = other.get(names.ZMP)
        if zs is None:
            raise AnalysisError("the run without collision has no ZMP and no wrench to compute it")
        clock = zs.t_ns
    z_other, _, _, _ = zmp_and_polygon(other, clock, robot)
    if z_other is None:
        raise AnalysisError("the run without collision has no ZMP (zmp signal, or foot wrenches with a robot)")
    # the commands when both runs have them (the same motion: exact), else the measured joints
    key = names.Q_REF if (names.Q_REF in trial and names.Q_REF in other) else names.Q
    qa, qb = trial.get(key), other.get(key)
    t_c = report.impacts[0].t_contact_s
    if qa is not None and qb is not None:
        joints = [c for c in qa.columns if c in qb.columns]
        # the swing of this impact only (a log may hold several blows, and the runs differ after contact)
        win = qa.select(joints).window(round((t_c - 1.5) * names.NS_PER_S), round(t_c * names.NS_PER_S))
        if win.rows < 8:
            raise AnalysisError(f"too few joint samples before the contact at {t_c:.3f} s to align the runs")
        off = align_offset_s(qb.t_s, qb.select(joints).values, win.t_s, win.values)
    else:
        off = 0.0  # without joints both runs are taken to share the clock (ZmpComparison.aligned_by says so)
    axis, source = swing_axis(arr, t_c)
    cmp = compare_zmp_responses(
        arr.t_s, arr.zmp_xy, t_c, clock / names.NS_PER_S, z_other, t_c + off, axis=axis, axis_source=source
    )
    return replace(cmp, aligned_by=f"joints ({key})" if qa is not None and qb is not None else "same clock")


def swing_axis(arr: TrialArrays, t_contact_s: float) -> tuple[tuple[float, float] | None, str]:
    """The horizontal direction the tool moves in just before contact, the axis ZMP excursions are signed along.

    Taken from the (causally filtered) tool velocity in the world at the last sample before contact when
    its horizontal part is at least a fifth of the speed; else (no robot, a force in a sensor frame, a
    vertical blow) None with "world x".

    Returns:
        ((x, y) unit axis or None, its description).
    """
    v = arr.tool_velocity
    if v is None or arr.force_frame != "world":
        return None, "world x"
    i = max(int(np.searchsorted(arr.t_s, t_contact_s, side="left")) - 1, 0)
    vi = v[i]
    horizontal = float(np.hypot(vi[0], vi[1]))
    if not np.isfinite(vi).all() or horizontal < 1e-3 or horizontal < 0.2 * float(np.linalg.norm(vi)):
        return None, "world x"
    return (float(vi[0] / horizontal), float(vi[1] / horizontal)), "tool motion at contact"


def fill_around_impacts(src: ArraySource, stage: ForceStage, params: AnalysisParams) -> None:
    """Compute ``src``'s tool velocity and ZMP where the analysis of ``stage``'s candidates reads them.

    Around every candidate pulse: the speed and direction windows of the detection and the metrics,
    and the ZMP's windows (before contact, the response, the delay's lags). Then the tool velocity alone
    over each impact's swing and swing-back: the phases are searched on what is computed, and where a phase ends on a
    sample not computed yet (or, for a tool at rest after the contact, before the next impact is
    reached) the span grows (doubling) and the search runs again, until every phase ends on computed
    samples: the phases then are those of the whole log. On a long log with a candidate whose force is an
    impact's (:func:`~impactlog.analysis.detection.force_rejection`), the tool velocity is instead computed
    over the whole log at once (``ArraySource.fill_velocity_over_the_log``).
    """
    n, dt = src.n, stage.dt
    if n == 0 or not stage.pulses:
        return
    p = params
    sw = int(np.ceil(p.detection.speed_window_s / dt)) + 2
    before = int(np.ceil((p.zmp_pre_s + 0.05) / dt)) + sw
    spans = []
    for lo, _, hi in stage.pulses:
        dur = hi - lo + 1
        after = int(np.ceil((p.zmp_post_s + p.zmp_max_lag_s + 0.05) / dt)) + 2 * dur + sw
        spans.append((lo - before, hi + after + 1))
    if any(not force_rejection(stage, lo, ip, p.detection) for lo, ip, _ in stage.pulses):
        # a candidate whose force is an impact's: on a long log the swings around the impacts are computed at
        # once, over the whole log (they cover most of it with blows every few seconds); else around the
        # candidates here and grown from the impacts below
        src.fill_velocity_over_the_log()
    src.fill(spans)
    if src.vel is None or src.vel_after is None:
        return
    v = src.arrays().tool_velocity  # as analyze_arrays gets it: world velocity, or its norm (sensor frame)
    assert v is not None
    det = detect_with_motion(src.t, src.force, v if v.ndim == 2 else v[:, None], p.detection, stage)
    wins = det.windows
    reach = [int(np.ceil(1.0 / dt))] * len(wins)  # samples to add on a side that needs more, doubling
    for _ in range(64):
        speed = row_norms(src.vel)
        speed_after = row_norms(src.vel_after)
        phases = swing_phases(src.t, speed, wins, speed_after=speed_after, rest_fraction=p.rest_fraction)
        more = []
        for k, (w, (t0, t1)) in enumerate(zip(wins, phases, strict=True)):
            lo = wins[k - 1].i_end + 1 if k else 0
            hi = wins[k + 1].i_start - 1 if k + 1 < len(wins) else n - 1
            js = int(np.searchsorted(src.t, t0, side="left"))
            je = int(np.searchsorted(src.t, t1, side="left"))
            need_before = not src.computed[js : w.i_start].all()
            # the tool at rest after the contact (the swing-back ends at once): true only over the whole gap
            stays = je == w.i_end + 1
            need_after = not src.computed[w.i_end + 1 : (hi + 1 if stays else je + 1)].all()
            if need_before or need_after:
                r = reach[k]
                reach[k] = 2 * r
                if need_before:
                    more.append((max(js - r, lo), w.i_start))
                if need_after:
                    more.append((w.i_end + 1, min(max(je, w.i_end + 1) + r, hi + 1)))
        if not more:
            return
        src.fill(more, zmp=False)  # the phases read the speed only (the ZMP's windows are in `spans`)
    src.fill_all()  # never reached in practice: the spans double each time
