"""Trial assembly: the designed motion as a Trial (joints, base, CoM, ZMP, margin, tool pose and twist,
impact events)."""

from __future__ import annotations

import numpy as np

from impactlog import names
from impactlog.design.ik import IkResult
from impactlog.design.posture import TaskContext
from impactlog.design.task import Task
from impactlog.store import Signal, Trial

TWIST_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")
EVENT_IMPACT = "impact"


def designed_trial(
    ctx: TaskContext,
    task: Task,
    t_ns: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    base: np.ndarray,
    dyn: dict[str, np.ndarray],
    margin: np.ndarray,
    t_impact: float,
    t_imp: float,
    p_start: IkResult,
    p_target: IkResult,
    hull: np.ndarray,
) -> Trial:
    """The designed Trial: ``q dq ddq base com zmp_ref zmp_margin``, with a tool ``tool_pose tool_velocity``,
    and ``events`` (impact start: the limb leaves the start posture, with a backswing if any; and impact)."""
    cols = ctx.names
    sigs = [
        Signal.canonical(names.Q, t_ns, q, cols, frame="joint"),
        Signal.canonical(names.DQ, t_ns, dq, cols, frame="joint"),
        Signal.canonical(names.DDQ, t_ns, ddq, cols, frame="joint"),
        Signal.canonical(names.BASE, t_ns, base, names.POSE_COLUMNS, frame="world"),
        Signal.canonical(names.COM, t_ns, dyn["com"], names.XYZ, frame="world"),
        Signal.canonical(
            names.ZMP_REF, t_ns, dyn["zmp"], names.XYZ, frame="world", attrs={"method": "multibody", "floor_z_m": 0.0}
        ),
        Signal(
            "zmp_margin",
            t_ns,
            margin[:, None],
            ("margin",),
            unit="m",
            frame="world",
            kind=names.KIND_SCALAR,
            attrs={"support_polygon": hull.tolist()},
        ),
    ]
    if ctx.tool_frame:
        sigs.append(
            Signal(
                names.TOOL_POSE,
                t_ns,
                dyn["tool"],
                names.POSE_COLUMNS,
                unit="m",
                frame="world",
                kind=names.KIND_POSE,
                attrs={"tool": task.tool, "model_frame": ctx.tool_frame},
            )
        )
        sigs.append(
            Signal(
                names.TOOL_VELOCITY,
                t_ns,
                dyn["tool_v"],
                TWIST_COLUMNS,
                unit="m/s, rad/s",
                frame="world",
                kind=names.KIND_OTHER,
                attrs={
                    "tool": task.tool,
                    "model_frame": ctx.tool_frame,
                    "convention": "world-aligned, at the frame origin",
                },
            )
        )
    codes = ["impact_start", EVENT_IMPACT]
    ev_t = np.array([round(t_imp * names.NS_PER_S), round(t_impact * names.NS_PER_S)], dtype=np.int64)
    sigs.append(
        Signal.canonical(
            names.EVENTS,
            ev_t,
            np.array([[0, t_impact - t_imp, 0.0], [1, 0.0, 0.0]]),
            names.EVENT_COLUMNS,
            attrs={"codes": codes},
        )
    )
    trial = Trial(
        signals={s.name: s for s in sigs},
        role=names.ROLE_DESIGNED,
        robot=ctx.robot.name,
        sources=[str(task.path)] if task.path else [],
        meta={"task": task.name, "rate_hz": task.rate_hz},
    )
    return trial
