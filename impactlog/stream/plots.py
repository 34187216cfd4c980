"""Plots: the joints (measured, designed, their error), the tool speed, the joint velocities against
their limits, and every other signal of the trial under its own name."""

from __future__ import annotations

import numpy as np
import rerun as rr

from impactlog import entities as E
from impactlog import kinematics, names
from impactlog.store import Signal, Trial
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import Motion
from impactlog.stream.wrenches import AXIS_RGB


def _present_cols(q: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """``q[:, sel]``, without a copy when ``sel`` is every column."""
    return q if sel.shape[0] == q.shape[1] else q[:, sel]


JOINT_PALETTE = (
    (235, 70, 70),
    (70, 200, 90),
    (80, 140, 255),
    (240, 200, 40),
    (200, 90, 230),
    (60, 210, 210),
    (255, 140, 30),
    (180, 180, 180),
)
"""Colours of the joints of one limb, in order (a limb has at most 8 joints in the shipped humanoid)."""
JOINT_PALETTE_NAMES = ("red", "green", "blue", "yellow", "violet", "cyan", "orange", "grey")
"""The names of ``JOINT_PALETTE``'s colours, for the key of the limb plots."""


def _lighter(c: tuple[int, int, int]) -> tuple[int, int, int]:
    return (int(c[0] + 0.5 * (255 - c[0])), int(c[1] + 0.5 * (255 - c[1])), int(c[2] + 0.5 * (255 - c[2])))


def _limbs(joints: list[str]) -> dict[str, list[int]]:
    """limb -> the indices of its joints in ``joints``, in order (``entities.limb_of``)."""
    limbs: dict[str, list[int]] = {}
    for i, j in enumerate(joints):
        limbs.setdefault(E.limb_of(j), []).append(i)
    return limbs


def joint_key(joints: list[str]) -> str:
    """The limb plots' colour key (Markdown): a row per limb, its joints under their colours."""
    found = _limbs(joints)
    limbs = {k: found[k] for k in (*E.LIMBS, *found) if k in found}  # the plots' order
    width = max((len(c) for c in limbs.values()), default=0)
    names_ = [JOINT_PALETTE_NAMES[k % len(JOINT_PALETTE_NAMES)] for k in range(width)]
    rows = ["| limb | " + " | ".join(names_) + " |", "|---|" + "---|" * width]
    for limb, cols in limbs.items():
        cells = [joints[i] for i in cols] + [""] * (width - len(cols))
        rows.append(f"| {limb} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _by_limb(
    ctx: StreamContext, series: str, t_ns: np.ndarray, values: np.ndarray, joints: list[str], suffix: str, light: bool
) -> None:
    """One entity per limb (``entities.limb_of``), each joint its colour within the limb (lighter: designed)."""
    limbs = _limbs(joints)
    for limb, cols in limbs.items():
        colors = [JOINT_PALETTE[k % len(JOINT_PALETTE)] for k in range(len(cols))]
        ctx.scalars(
            E.joint_limb_plot(series, limb),
            t_ns,
            values[:, cols],
            [f"{joints[i]} {suffix}" for i in cols],
            [_lighter(c) for c in colors] if light else colors,
        )


def stream_joint_plots(
    ctx: StreamContext, m: Motion | None, d: Motion | None, *, error_rate_hz: float | None = None
) -> None:
    """Measured and designed joints and their error, one entity per limb (designed: lighter colours).
    The error (derived) at most at ``error_rate_hz`` (the scene's rule: exact samples picked by time)."""
    jn = list(ctx.robot.joint_names)
    shown = m if m is not None else d
    if shown is not None:  # the key of the colours (the plots have no legend: it hid their data)
        keyed = [jn[i] for i in np.flatnonzero(shown.present)]
        ctx.rec.log(E.JOINT_KEY, rr.TextDocument(joint_key(keyed), media_type=rr.MediaType.MARKDOWN), static=True)
    if m is not None:
        sel = np.flatnonzero(m.present)
        _by_limb(ctx, E.JOINTS_MEASURED, m.t_ns, _present_cols(m.q, sel), [jn[i] for i in sel], "measured", False)
    if d is not None:
        sel = np.flatnonzero(d.present)
        _by_limb(ctx, E.JOINTS_DESIGNED, d.t_ns, _present_cols(d.q, sel), [jn[i] for i in sel], d.label, True)
    if m is not None and d is not None:
        sel = np.flatnonzero(np.asarray(m.present) & np.asarray(d.present))
        if not sel.size:
            return
        if d.t_ns.shape == m.t_ns.shape and np.array_equal(d.t_ns, m.t_ns):  # e.g. q_ref of the same log
            t_err, err = m.t_ns, _present_cols(d.q, sel) - _present_cols(m.q, sel)
        else:
            inside = (m.t_ns >= d.t_ns[0]) & (m.t_ns <= d.t_ns[-1])
            if not inside.any():
                return
            des = Signal("d", d.t_ns, d.q[:, sel], tuple(jn[i] for i in sel))
            t_err = m.t_ns[inside]
            err = des.resample(t_err, method="linear").values - m.q[inside][:, sel]
        if error_rate_hz is not None:
            pick = ctx.scene_samples(m.signal, t_err, error_rate_hz)
            t_err, err = t_err[pick], err[pick]
        _by_limb(ctx, E.JOINTS_ERROR, t_err, err, [jn[i] for i in sel], "error", False)


def stream_tool_speed(ctx: StreamContext, m: Motion) -> None:
    if m.dq is None:
        return
    for tool in ctx.robot.tools.values():
        v = np.asarray(kinematics.frame_velocity(ctx.robot, tool.frame, m.q, m.dq, m.base))
        speed = np.linalg.norm(v[:, :3], axis=1)
        ctx.scalars(
            f"{E.TOOL_SPEED}/{tool.name}",
            m.t_ns,
            np.column_stack([speed, v[:, :3]]),
            [f"{tool.name} speed", f"{tool.name} vx", f"{tool.name} vy", f"{tool.name} vz"],
            [(255, 255, 255), *AXIS_RGB],
        )


def stream_velocity_limits(ctx: StreamContext, m: Motion) -> None:
    if m.dq is None:
        return
    limit = np.asarray(ctx.robot.velocity_limit, dtype=np.float64)
    sel = np.flatnonzero(np.asarray(m.present) & np.isfinite(limit) & (limit > 0))
    if not sel.size:
        return
    jn = list(ctx.robot.joint_names)
    ratio = m.dq[:, sel] / limit[sel]
    ctx.scalars(f"{E.JOINT_VELOCITY}/{m.label}", m.t_ns, ratio, [f"{jn[i]} dq/limit" for i in sel])
    ones = np.ones((2, 2))
    ctx.scalars(
        f"{E.JOINT_VELOCITY}/limits",
        m.t_ns[[0, -1]],
        ones * [1.0, -1.0],
        ["+limit", "-limit"],
        [(255, 60, 60), (255, 60, 60)],
    )


def stream_other_signals(ctx: StreamContext, trial: Trial, *, drawn_as_design: str | None = None) -> None:
    """Every signal not drawn above, under its own name, one series per column."""
    consumed = {names.Q, names.EVENTS, drawn_as_design}
    for sig in trial:
        if sig.name in consumed or sig.name.startswith(names.WRENCH_PREFIX) and _has_sensor(ctx, sig.name):
            continue
        if sig.rows == 0:
            continue
        ctx.scalars(E.signal_plot(sig.name), sig.t_ns, sig.values, [f"{sig.name} {c}" for c in sig.columns])


def _has_sensor(ctx: StreamContext, name: str) -> bool:
    s = ctx.robot.sensors.get(name[len(names.WRENCH_PREFIX) :])
    return s is not None and s.kind == "force"
