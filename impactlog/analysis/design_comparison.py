"""A measured trial against its design: the offset between the two clocks, contact times, tool speeds,
joint tracking.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from impactlog import kinematics, names
from impactlog.analysis.compare import (
    DesignComparison,
    align_offset_s,
    tracking_errors,
)
from impactlog.analysis.report import ImpactReport
from impactlog.analysis.trial_signals import joints_for_analysis
from impactlog.errors import AnalysisError
from impactlog.robot.model import RobotModel
from impactlog.store import Signal, Trial


def _design_contact_s(design: Trial) -> float | None:
    """Designed contact time [s] from the design's events or metadata."""
    ev = design.get(names.EVENTS)
    if ev is not None and ev.rows:
        codes = list(ev.attrs.get("codes", []))
        for want in ("contact", "impact"):
            if want in codes:
                sel = ev.values[:, 0] == codes.index(want)
                if sel.any():
                    return float(ev.t_s[np.flatnonzero(sel)[0]])
    for key in ("t_impact_s", "impact_time_s", "t_contact_s"):
        v: Any = design.meta.get(key)
        if isinstance(v, int | float):
            return float(v)
    return None


def _designed_joints(design: Trial) -> Signal:
    """The design's joint trajectory (``q``, else ``q_ref``)."""
    dq = design.get(names.Q) or design.get(names.Q_REF)
    if dq is None:
        raise AnalysisError(
            f"the design has no joint trajectory ('{names.Q}' or '{names.Q_REF}'); it has: "
            f"{', '.join(sorted(design.signals)) or '(none)'}"
        )
    return dq


def design_offset_s(measured: Trial, design: Trial) -> tuple[float, str]:
    """Time on the measured clock of the designed motion's t = 0 [s], from the joints of both trials.

    The measured side uses ``q_ref`` when the log has it (the commands follow the design exactly),
    else ``q``; the design uses ``q`` (or ``q_ref``). Joints are matched by name and the offset is
    ``compare.align_offset_s`` (least squares on the joint velocities). The viewer's alignment
    (``impactlog.stream.align_offset_ns``) is this function too.

    Returns:
        The offset [s] (designed time ``td`` happens at measured time ``td + offset``) and how it was
        found (for ``DesignComparison.aligned_by`` and notes).

    Raises:
        AnalysisError: a trial has no joints, they share none, or the design does not move.
    """
    dq = _designed_joints(design)
    mq = measured.get(names.Q_REF) or measured.get(names.Q)
    if mq is None:
        raise AnalysisError(
            f"the measured trial has no joints ('{names.Q}' or '{names.Q_REF}'); it has: "
            f"{', '.join(sorted(measured.signals)) or '(none)'}"
        )
    joints = [c for c in dq.columns if c in mq.columns]
    if not joints:
        raise AnalysisError(
            f"design and measured trials share no joint; design {dq.name}: {', '.join(dq.columns[:6])}..., "
            f"measured {mq.name}: {', '.join(mq.columns[:6])}..."
        )
    off = align_offset_s(mq.t_s, mq.select(joints).values, dq.t_s, dq.select(joints).values)
    return off, f"joint velocities least squares vs measured '{mq.name}'"


def compare_design(
    measured: Trial,
    design: Trial,
    report: ImpactReport,
    *,
    robot: RobotModel | None = None,
    offset_s: float | None = None,
) -> tuple[DesignComparison, list[str]]:
    """Designed vs measured: alignment, contact time offset, tool speeds, joint tracking over the swing."""
    notes: list[str] = []
    dq = _designed_joints(design)
    mq = measured.get(names.Q_REF) or measured.get(names.Q)
    meas_q = measured.get(names.Q)
    if mq is None or meas_q is None:
        raise AnalysisError(
            f"the measured trial has no joints ('{names.Q}'); it has: {', '.join(sorted(measured.signals))}"
        )
    joints = [c for c in dq.columns if c in meas_q.columns]
    if not joints:
        raise AnalysisError(
            f"design and measured trials share no joint; design: {', '.join(dq.columns[:6])}..., "
            f"measured: {', '.join(meas_q.columns[:6])}..."
        )
    aligned_by = "given"
    if offset_s is None:
        offset_s, aligned_by = design_offset_s(measured, design)
    t_des = _design_contact_s(design)
    t_des_m = None if t_des is None else t_des + offset_s
    if t_des is None:
        notes.append("the design states no contact time (events 'contact'/'impact' or meta 't_impact_s')")
    first = report.impacts[0] if report.impacts else None
    if first is not None and t_des_m is not None:
        # the measured impact nearest to the designed one
        first = min(report.impacts, key=lambda i: abs(i.t_contact_s - t_des_m))
    off = None if (first is None or t_des_m is None) else first.t_contact_s - t_des_m
    end = t_des_m if t_des_m is not None else offset_s + float(dq.t_s[-1])
    swing = (offset_s + float(dq.t_s[0]), end)
    tracking = tracking_errors(
        meas_q.t_s,
        meas_q.select(joints).values,
        dq.t_s,
        dq.select(joints).values,
        joints,
        offset_s=offset_s,
        window_s=swing,
    )
    v_des = None
    tv = design.get(names.TOOL_VELOCITY)
    if tv is not None and t_des is not None and tv.rows:
        k = int(np.clip(np.searchsorted(tv.t_ns, round(t_des * names.NS_PER_S), side="right") - 1, 0, tv.rows - 1))
        v_des = float(np.linalg.norm(tv.values[k, :3]))  # the designer's own tool velocity at contact
    if v_des is None and robot is not None and t_des is not None and robot.tools:
        tl = next(iter(robot.tools.values()))
        t_ns = np.array([round(t_des * names.NS_PER_S)], dtype=np.int64)
        qd = joints_for_analysis(robot, dq, dq.t_ns)
        vd = np.gradient(qd, dq.t_s, axis=0)
        k = int(np.clip(np.searchsorted(dq.t_ns, t_ns[0]), 0, dq.rows - 1))
        k = max(k - 1, 0)  # the last designed sample before contact (velocity is constant up to it)
        v = kinematics.frame_velocity(robot, tl.frame, qd[k : k + 1], vd[k : k + 1])[0, :3]
        v_des = float(np.linalg.norm(v))
    return DesignComparison(
        offset_s=float(offset_s),
        aligned_by=aligned_by,
        t_contact_designed_s=t_des_m,
        contact_time_offset_s=off,
        tool_speed_designed_mps=v_des,
        tool_speed_measured_mps=None if first is None else first.tool_speed_before_mps,
        swing_s=swing,
        tracking=tracking,
    ), notes
