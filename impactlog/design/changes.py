"""What the designer changed from the task, as a report entry (the start posture moved into the
impact profile's feasible bands: why, per joint, and how far the hand moved)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from impactlog import spatial
from impactlog.design.ik import IkResult
from impactlog.design.posture import TaskContext, frame_jacobian


def start_change(
    ctx: TaskContext,
    name: str,
    requested: IkResult,
    used: IkResult,
    report: Sequence[Any],
    bands: dict[str, tuple[float, float]],
) -> dict[str, Any]:
    """The report of a start posture moved into the feasible bands: why (the infeasible joints), per
    joint the angle requested and used, and how far the hand (O_r5) moved and turned."""
    _, m_req = frame_jacobian(ctx, requested.q, requested.base, ctx.hand_frame)
    _, m_use = frame_jacobian(ctx, used.q, used.base, ctx.hand_frame)
    moved_m = float(np.linalg.norm(m_use.translation - m_req.translation))
    turned_deg = math.degrees(float(np.linalg.norm(spatial.matrix_to_rotvec(m_req.rotation.T @ m_use.rotation))))
    why = [r.message for r in report if not r.feasible]
    joints = [
        {
            "name": n,
            "requested_deg": math.degrees(float(requested.q[ctx.ix.index(n)])),
            "used_deg": math.degrees(float(used.q[ctx.ix.index(n)])),
            "band_deg": [math.degrees(bands[n][0]), math.degrees(bands[n][1])] if n in bands else None,
        }
        for n in ctx.task.impact.joints
    ]
    p0, p1 = m_req.translation, m_use.translation
    return {
        "what": "start_moved",
        "posture": name,
        "why": why,
        "hand_frame": ctx.hand_frame,
        "hand_requested_m": [float(x) for x in p0],
        "hand_used_m": [float(x) for x in p1],
        "hand_moved_m": moved_m,
        "hand_turned_deg": turned_deg,
        "joints": joints,
        "message": (
            f"start posture '{name}' moved: {ctx.hand_frame} from ({p0[0]:.3f}, {p0[1]:.3f}, {p0[2]:.3f}) to "
            f"({p1[0]:.3f}, {p1[1]:.3f}, {p1[2]:.3f}) m ({moved_m * 1000:.0f} mm, turned {turned_deg:.1f} deg), "
            f"because from the requested start the impact profile is infeasible for "
            f"{', '.join(r.name for r in report if not r.feasible)}"
        ),
    }
