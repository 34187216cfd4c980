"""The swing-back: from the impact posture to the return posture, starting with zero, the impact, a
fraction of the impact, or a measured velocity (a log of the real robot's blow)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

import impactlog.parsers as parsers
from impactlog import names
from impactlog.design.ik import IkResult
from impactlog.design.posture import TaskContext
from impactlog.design.profile import quintic
from impactlog.design.task import MeasuredVelocity
from impactlog.design.timeline import Timeline
from impactlog.errors import DesignError
from impactlog.store import Signal


def measured_velocity(spec: MeasuredVelocity, joints: Sequence[str], task_path: Path | None = None) -> np.ndarray:
    """Joint velocities [rad/s] of ``joints`` in a measured trial at ``spec.time_s`` (linear
    interpolation of ``dq``, or of the central differences of ``q`` when the log has no ``dq``).

    Raises:
        DesignError: the time is outside the trial, or a joint is missing (lists what the trial has).
    """
    src = Path(spec.source)
    if task_path is not None and not src.is_absolute() and not src.exists():
        src = task_path.parent / src
    trial = parsers.read(src)
    sig = trial.get(names.DQ)
    if sig is None:
        q = trial.get(names.Q) or trial.get(names.Q_REF)
        if q is None or q.rows < 3:
            raise DesignError(
                f"swing_back.start_velocity: the trial has neither 'dq' nor a 'q' to differentiate "
                f"(it has: {', '.join(trial.signals) or 'no signals'}): {src}"
            )
        sig = Signal.canonical(names.DQ, q.t_ns, np.gradient(q.values, q.t_s, axis=0), q.columns)
    missing = [j for j in joints if j not in sig.columns]
    if missing:
        raise DesignError(
            f"swing_back.start_velocity: the trial's {sig.name} has no joint(s) {', '.join(missing)}; it has: "
            f"{', '.join(sig.columns)}: {src}"
        )
    t_ns = np.array([round(spec.time_s * names.NS_PER_S)], dtype=np.int64)
    v = sig.select(joints).resample(t_ns, method="linear").values[0]
    if not np.all(np.isfinite(v)):
        raise DesignError(
            f"swing_back.start_velocity: t = {spec.time_s:g} s is outside the trial "
            f"({sig.t_s[0]:g} .. {sig.t_s[-1]:g} s): {src}"
        )
    return v


def swing_back(
    ctx: TaskContext,
    tl: Timeline,
    p_target: IkResult,
    dqf: np.ndarray,
    jidx: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    notes: list[str],
) -> np.ndarray:
    """Fill the swing-back rows of q, q̇, q̈ in place: a quintic from the impact posture to the return
    posture that starts with zero, the impact, a fraction of the impact, or a measured velocity, then a hold.

    Returns:
        the swing-back's start velocity (nj,) [rad/s] (the post-impact velocity the step at tf models)."""
    task = ctx.task
    sb, imp = task.swing_back, task.impact
    t = tl.t
    eps = 0.5 * ctx.dt
    dq0 = np.zeros(len(ctx.names))
    if sb.start_velocity == "impact":
        dq0[jidx] = dqf
    elif isinstance(sb.start_velocity, MeasuredVelocity):
        dq0[jidx] = measured_velocity(sb.start_velocity, imp.joints, task.path)
        notes.append(
            f"swing-back starts with the velocities of {sb.start_velocity.source} at "
            f"t = {sb.start_velocity.time_s:g} s: {', '.join(f'{v:+.3f}' for v in dq0[jidx])} rad/s"
        )
    elif not isinstance(sb.start_velocity, str):
        dq0[jidx] = float(sb.start_velocity) * dqf
    m = (t > tl.t_impact + eps) & (t < tl.t_impact + tl.t_sb - eps)
    q[m], dq[m], ddq[m] = quintic(p_target.q, tl.p_end.q, tl.t_sb, dq0=dq0).evaluate(t[m] - tl.t_impact)
    m = t >= tl.t_impact + tl.t_sb - eps
    q[m] = tl.p_end.q
    return dq0
