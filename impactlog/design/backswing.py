"""The start of the impact: a backswing from the task's start into the profile's feasible bands, and the
search, inside those bands, for a posture that keeps the task's clearance from the body.

The eq. (2)-(6) profile is feasible for a joint only when its start lies in a band set by q̇f and tf
(``impactlog.design.motion.feasible_bands``). With ``impact.backswing`` the motion keeps the task's start
posture and moves the limb rest-to-rest into the bands first (:func:`backswing_duration`,
:func:`backswing_change`); with ``impact.adjust_start`` the start itself is moved. Either way the posture
chosen in the bands keeps ``checks.min_clearance_m`` (:func:`clear_in_bands`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from impactlog.design.collision import SelfCollision
from impactlog.design.ik import IkResult
from impactlog.design.posture import TaskContext, frame_jacobian
from impactlog.design.timeline import Timeline
from impactlog.errors import DesignError

BAND_GRID = 13
"""Values tried per joint (the widest three bands) when the first choice in the bands is too close to the body."""


def clear_in_bands(
    ctx: TaskContext,
    sc: SelfCollision | None,
    q0: np.ndarray,
    base: np.ndarray,
    bands: dict[str, tuple[float, float]],
    clearance_m: float,
    what: str,
) -> np.ndarray:
    """``q0`` (inside ``bands``) if it keeps ``clearance_m`` from the body, else the posture on a grid over
    the three widest bands that does and is nearest to ``q0`` (band-normalised).

    Raises:
        DesignError: no grid posture keeps the clearance (names the closest pair).
    """
    if sc is None:
        return q0
    c0 = sc.closest(q0, base)
    if c0.distance_m >= clearance_m:
        return q0
    sc = sc.moved_by(list(bands))
    wide = sorted(bands, key=lambda n: bands[n][1] - bands[n][0], reverse=True)[:3]
    wide = [n for n in wide if bands[n][1] - bands[n][0] > 1e-3]
    idx = [ctx.ix.index(n) for n in wide]
    grids = [np.linspace(bands[n][0], bands[n][1], BAND_GRID) for n in wide]
    width = np.array([bands[n][1] - bands[n][0] for n in wide])
    cand = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, len(idx))
    cost = np.sum(((cand - q0[idx]) / width) ** 2, axis=1)
    qs = np.repeat(q0[None, :], len(cand), axis=0)
    qs[:, idx] = cand[np.argsort(cost, kind="stable")]  # the nearest first: the first that keeps the clearance wins
    k = sc.first_clear(qs, base, clearance_m)
    best = None if k is None else qs[k]
    if best is None:
        raise DesignError(
            f"{what}: no posture of {', '.join(wide) or 'the limb'} inside the feasible bands keeps "
            f"{clearance_m * 1000:.1f} mm from the body ({c0.link_a} and {c0.link_b} at {c0.distance_m * 1000:.1f} mm "
            "at the nearest): change the impact posture, tf or the impact velocity"
        )
    return best


BACKSWING_MARGIN = 1.25
"""The backswing lasts this much longer than the velocity and acceleration limits allow at the shortest."""


def backswing_duration(ctx: TaskContext, q_from: np.ndarray, q_to: np.ndarray, jidx: np.ndarray) -> float:
    """The task's ``impact.backswing_s``, else the shortest rest-to-rest quintic within the joints'
    velocity (peak 1.875 Δ/T) and acceleration (peak 5.774 Δ/T²) limits x the margin, on the grid."""
    task = ctx.task
    if task.impact.backswing_s is not None:
        return max(1, round(task.impact.backswing_s / ctx.dt)) * ctx.dt
    delta = np.abs(q_to - q_from)
    vlim = np.asarray(ctx.robot.velocity_limit, dtype=float)[jidx] * task.checks.velocity_scale
    vlim = np.where(vlim > 0, vlim, np.inf)
    t_v = float(np.max(1.875 * delta / vlim, initial=0.0))
    t_a = float(np.sqrt(np.max(5.7735 * delta, initial=0.0) / task.checks.acceleration_limit_rad_s2))
    t = BACKSWING_MARGIN * max(t_v, t_a)
    return max(1, int(np.ceil(t / ctx.dt - 1e-9))) * ctx.dt


def backswing_change(
    ctx: TaskContext,
    tl: Timeline,
    p_start: IkResult,
    p_bs: IkResult,
    jidx: np.ndarray,
    sc: SelfCollision | None,
) -> dict[str, Any]:
    """The report entry of the inserted backswing: its duration, the posture it reaches and why."""
    _, m_s = frame_jacobian(ctx, p_start.q, p_start.base, ctx.hand_frame)
    _, m_b = frame_jacobian(ctx, p_bs.q, p_bs.base, ctx.hand_frame)
    joints = {
        n: {"start_deg": math.degrees(p_start.q[j]), "backswing_deg": math.degrees(p_bs.q[j])}
        for n, j in zip(ctx.task.impact.joints, jidx, strict=True)
        if abs(p_start.q[j] - p_bs.q[j]) > 1e-6
    }
    near = sc.closest(p_bs.q, p_bs.base) if sc is not None else None
    d = float(np.linalg.norm(m_b.translation - m_s.translation))
    return {
        "what": "backswing",
        "from_s": tl.t_start,
        "duration_s": tl.t_backswing,
        "hand_frame": ctx.hand_frame,
        "hand_start_m": [float(x) for x in m_s.translation],
        "hand_backswing_m": [float(x) for x in m_b.translation],
        "distance_m": d,
        "joints": joints,
        "clearance_m": near.distance_m if near is not None else None,
        "message": (
            f"backswing inserted: from the task's start the limb moves rest-to-rest in {tl.t_backswing:g} s into "
            f"its feasible bands ({ctx.hand_frame} {d * 1000:.0f} mm away), then the impact profile runs; the "
            "start posture is not moved"
        ),
    }
