"""The timeline of a designed motion: segment durations snapped to the sample grid, and its clock."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impactlog import names
from impactlog.design.ik import IkResult
from impactlog.design.posture import KeyPostures, TaskContext


@dataclass(frozen=True)
class Timeline:
    """The motion's sample grid and segment boundaries [s] (approach, hold, backswing, impact,
    follow-through, swing-back, hold), the index of the impact sample and the approach's first and the
    swing-back's last posture.

    ``t_start`` is where the limb leaves the start posture (the backswing's start, else ``t_imp``);
    ``t_imp`` where the eq. (2)-(6) profile starts; ``t_ft`` the follow-through's length after the impact
    (0: none), the swing-back starting at ``t_impact + t_ft``."""

    t: np.ndarray
    t_ns: np.ndarray
    t_app: float
    t_imp: float
    tf: float
    t_impact: float
    t_sb: float
    i_impact: int
    p_app: IkResult
    p_end: IkResult
    t_start: float = 0.0
    t_ft: float = 0.0

    @property
    def t_backswing(self) -> float:
        """The backswing's length [s] (0: none)."""
        return self.t_imp - self.t_start

    @property
    def t_sb_start(self) -> float:
        """Where the swing-back starts [s]."""
        return self.t_impact + self.t_ft


def timeline(
    ctx: TaskContext,
    postures: KeyPostures,
    p_target: IkResult,
    notes: list[str],
    *,
    backswing_s: float = 0.0,
    follow_through_s: float = 0.0,
) -> Timeline:
    """Segment durations snapped to the sample grid (each snap noted), and the clock of the motion
    (``backswing_s`` and ``follow_through_s`` are rounded up to the grid by the caller)."""
    task = ctx.task
    dt = ctx.dt

    def snap(x: float, what: str) -> float:
        k = round(x / dt)
        if abs(k * dt - x) > 1e-9:
            notes.append(f"{what} {x:g} s snapped to {k * dt:g} s (the {task.rate_hz:g} Hz grid)")
        return k * dt

    ap = task.approach
    p_app = postures.get(ap.start)
    t_app = snap(ap.duration_s, "approach.duration_s")
    t_hold = snap(ap.hold_s, "approach.hold_s")
    t_start = t_app + t_hold
    t_bs = round(backswing_s / dt) * dt
    t_ft = round(follow_through_s / dt) * dt
    t_imp = t_start + t_bs
    tf_s = round(task.impact.duration_s / dt) * dt
    sb = task.swing_back
    p_end = postures.solved[sb.target] if sb.target in postures.solved else postures.get(sb.target, init=p_target)
    t_sb = snap(sb.duration_s, "swing_back.duration_s")
    t_end_hold = snap(sb.hold_s, "swing_back.hold_s")
    t_impact = t_imp + tf_s
    total = t_impact + t_ft + t_sb + t_end_hold
    nsamp = round(total / dt) + 1
    k = np.arange(nsamp)
    t_ns = (k * round(names.NS_PER_S / task.rate_hz)).astype(np.int64)
    if abs(names.NS_PER_S / task.rate_hz - round(names.NS_PER_S / task.rate_hz)) > 0:
        t_ns = np.round(k * (names.NS_PER_S / task.rate_hz)).astype(np.int64)
    return Timeline(
        k * dt, t_ns, t_app, t_imp, tf_s, t_impact, t_sb, int(round(t_impact / dt)), p_app, p_end, t_start, t_ft
    )
