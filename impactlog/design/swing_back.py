"""After the impact: the follow-through and the swing-back.

The swing-back goes from the impact posture to the return posture, starting with zero, the impact, a
fraction of the impact, or a measured velocity (a log of the real robot's blow). With
``start_velocity = "follow_through"`` there is no velocity step at tf: the limb first decelerates from
the impact velocity to rest along the rise phase mirrored in time,

    dq(t) = dq_f (1 - 3 s^2 + 2 s^3),  s = t / T,   q(T) = q_f + dq_f T / 2,

(zero acceleration at both ends, peak |q̈| = 1.5 |dq_f| / T), which is what the tool does when it meets no
nail, and swings back from that rest posture."""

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


FOLLOW_THROUGH_MARGIN = 1.25
"""The follow-through lasts this much longer than the acceleration limit allows at the shortest."""


def follow_through_duration(dqf: np.ndarray, acceleration_limit: float, dt: float) -> float:
    """The follow-through's length [s]: 1.5 max |dq_f| / a_lim x the margin, rounded up to the grid."""
    t = FOLLOW_THROUGH_MARGIN * 1.5 * float(np.max(np.abs(dqf), initial=0.0)) / acceleration_limit
    return max(1, int(np.ceil(t / dt - 1e-9))) * dt


def follow_through(q_f: np.ndarray, dq_f: np.ndarray, t: np.ndarray, duration_s: float) -> tuple[np.ndarray, ...]:
    """q, q̇, q̈ (n, m) of the deceleration from (q_f, dq_f) to rest in ``duration_s`` at times ``t`` [s]
    (clamped to the segment)."""
    s = np.clip(np.asarray(t, dtype=float) / duration_s, 0.0, 1.0)[:, None]
    q = q_f + dq_f * duration_s * (s - s**3 + 0.5 * s**4)
    dq = dq_f * (1.0 - 3.0 * s**2 + 2.0 * s**3)
    ddq = dq_f * (-6.0 * s + 6.0 * s**2) / duration_s
    return q, dq, ddq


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
    q_sb = p_target.q
    if sb.start_velocity == "follow_through":
        q_sb = p_target.q.copy()
        q_end, _, _ = follow_through(p_target.q[jidx], dqf, np.array([tl.t_ft]), tl.t_ft)
        q_sb[jidx] = q_end[0]
        lo, hi = ctx.ix.lower[jidx], ctx.ix.upper[jidx]
        out = [
            f"{imp.joints[k]} {np.degrees(q_sb[j]):+.1f} deg "
            f"(limits {np.degrees(lo[k]):+.1f}..{np.degrees(hi[k]):+.1f})"
            for k, j in enumerate(jidx)
            if not lo[k] - 1e-9 <= q_sb[j] <= hi[k] + 1e-9
        ]
        if out:
            raise DesignError(
                f"task '{task.name}': the follow-through ({tl.t_ft:g} s, within the acceleration limit) ends past "
                f"the joint limits: {'; '.join(out)}: lower the impact velocity or raise "
                "checks.acceleration_limit_rad_s2"
            )
        m = (t > tl.t_impact + eps) & (t < tl.t_sb_start + eps)
        qa, va, aa = follow_through(p_target.q[jidx], dqf, t[m] - tl.t_impact, tl.t_ft)
        q[np.ix_(m, jidx)], dq[np.ix_(m, jidx)], ddq[np.ix_(m, jidx)] = qa, va, aa
        rest = np.setdiff1d(np.arange(len(ctx.names)), jidx)
        q[np.ix_(m, rest)] = p_target.q[rest]
        dq[np.ix_(m, rest)] = 0.0
        ddq[np.ix_(m, rest)] = 0.0
        dq0[jidx] = dqf  # no step: the velocity after tf is the impact velocity
        notes.append(
            f"follow-through: the limb decelerates to rest in {tl.t_ft:g} s after the impact (no nail; peak "
            f"{1.5 * float(np.max(np.abs(dqf))) / tl.t_ft:.1f} rad/s^2), then swings back"
        )
    m = (t > tl.t_sb_start + eps) & (t < tl.t_sb_start + tl.t_sb - eps)
    dq_start = np.zeros(len(ctx.names)) if sb.start_velocity == "follow_through" else dq0
    q[m], dq[m], ddq[m] = quintic(q_sb, tl.p_end.q, tl.t_sb, dq0=dq_start).evaluate(t[m] - tl.t_sb_start)
    m = t >= tl.t_sb_start + tl.t_sb - eps
    q[m] = tl.p_end.q
    return dq0
