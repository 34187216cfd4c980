"""``placement = "auto"``: where the robot stands relative to the task.

The task's targets (nail, start point) are fixed in Σb; where the feet stand decides the joint angles of
the start and impact postures, hence whether each impact joint's start lies in its feasible band
(``tf/2 <= (qf - qs)/q̇f < tf``). The search shifts both feet together (their relative placement and yaw
kept) over a grid around the task's placement, solves the start and impact postures at each, and scores
the placement by how far the start lies outside the bands (sum over the impact joints, degrees; 0:
feasible as it stands). The best placement is the lowest score, the nearest to the task's placement
among equals; unreachable placements are skipped. The design then runs at that placement with every check,
and the report says where the feet went and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from impactlog.design.posture import KeyPostures, TaskContext, impact_velocity
from impactlog.design.task import Task
from impactlog.errors import DesignError

SHIFTS_X_M = (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)
"""Shifts of the feet along Xb tried first [m]."""
SHIFTS_Y_M = (-0.1, -0.05, 0.0, 0.05, 0.1)
"""Then along Yb, at the best Xb shift [m]."""


@dataclass(frozen=True)
class Candidate:
    """One placement tried: the shift of both feet [m] and its score (deg outside the bands; inf: the
    start or impact posture does not solve there)."""

    dx: float
    dy: float
    score_deg: float
    outside: tuple[str, ...] = ()


def shifted(task: Task, dx: float, dy: float) -> Task:
    """The task with both feet moved by (dx, dy) [m] in Σb."""
    feet = tuple(replace(f, position=(f.position[0] + dx, f.position[1] + dy)) for f in task.feet)
    return replace(task, feet=feet, placement="fixed")


def score(task: Task, robot: Any) -> Candidate:
    """How far, in degrees summed over the impact joints, the start posture lies outside the feasible
    bands at the task's placement (0: feasible; inf: a posture does not solve)."""
    ctx = TaskContext(replace(task, checks=replace(task.checks, self_collision=False)), robot)
    imp = task.impact
    try:
        kp = KeyPostures(ctx)
        p_s = kp.get(imp.start)
        p_t = kp.get(imp.target, init=p_s)
    except DesignError:
        return Candidate(0.0, 0.0, math.inf)
    twist = np.concatenate([imp.linear_velocity_mps, imp.angular_velocity_rad_s])
    frame = ctx.hand_frame if imp.velocity_frame == "hand" or ctx.tool_frame is None else ctx.tool_frame
    try:
        dqf, _ = impact_velocity(ctx, p_t.q, p_t.base, imp.joints, frame, twist)
    except DesignError:
        return Candidate(0.0, 0.0, math.inf)
    tf = imp.duration_s
    total, outside = 0.0, []
    for j, name in enumerate(imp.joints):
        k = ctx.ix.index(name)
        if abs(dqf[j]) <= 1e-6:
            continue
        a, b = p_t.q[k] - dqf[j] * tf, p_t.q[k] - dqf[j] * tf / 2.0  # ti = tf .. ti -> 0
        lo, hi = min(a, b), max(a, b)
        off = max(lo - p_s.q[k], p_s.q[k] - hi, 0.0)
        if off > 0:
            outside.append(name)
            total += math.degrees(off)
    return Candidate(0.0, 0.0, total, tuple(outside))


def auto_placement(task: Task, robot: Any) -> tuple[Task, dict[str, Any]]:
    """The task at the best placement and the report entry (``what = "placement"``).

    Raises:
        DesignError: no placement of the grid solves the start and impact postures.
    """
    tried: list[Candidate] = []

    def at(dx: float, dy: float) -> Candidate:
        c = replace(score(shifted(task, dx, dy), robot), dx=dx, dy=dy)
        tried.append(c)
        return c

    def key(c: Candidate) -> tuple[float, float]:
        return (round(c.score_deg, 6), math.hypot(c.dx, c.dy))

    best_x = min((at(dx, 0.0) for dx in SHIFTS_X_M), key=key)
    best = min([best_x] + [at(best_x.dx, dy) for dy in SHIFTS_Y_M if dy != 0.0], key=key)
    if not math.isfinite(best.score_deg):
        raise DesignError(
            f"task '{task.name}': placement = \"auto\": the start and impact postures solve nowhere on the grid "
            f"(feet shifted by {SHIFTS_X_M[0]:+g}..{SHIFTS_X_M[-1]:+g} m along Xb, {SHIFTS_Y_M[0]:+g}.."
            f"{SHIFTS_Y_M[-1]:+g} m along Yb): move the targets or give the feet by hand"
        )
    chosen = shifted(task, best.dx, best.dy)
    given = next(c for c in tried if c.dx == 0.0 and c.dy == 0.0)
    feet = {f.name: [float(f.position[0]), float(f.position[1])] for f in chosen.feet}
    where = ", ".join(f"{n} ({x:.3f}, {y:.3f}) m" for n, (x, y) in feet.items())
    why = (
        "the impact profile is feasible from the start posture there"
        if best.score_deg == 0.0
        else f"the start is least outside the feasible bands there ({best.score_deg:.1f} deg over "
        f"{', '.join(best.outside)}; {given.score_deg:.1f} deg at the task's placement)"
    )
    entry = {
        "what": "placement",
        "shift_m": [best.dx, best.dy],
        "feet_m": feet,
        "score_deg": best.score_deg,
        "score_at_task_placement_deg": given.score_deg,
        "tried": [{"shift_m": [c.dx, c.dy], "score_deg": _finite(c.score_deg)} for c in tried],
        "message": f"placement auto: feet moved by ({best.dx:+.2f}, {best.dy:+.2f}) m to {where}: {why}",
    }
    return chosen, entry


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
