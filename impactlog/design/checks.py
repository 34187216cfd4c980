"""Checks of a designed motion: joint position, velocity, acceleration and torque limits and the ZMP
margin (self-collision: ``impactlog.design.collision``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from impactlog.design.posture import TaskContext

POSITION_TOL = 1e-4  # [rad] a joint this far past a limit counts as over it (leg corrections round)


@dataclass(frozen=True)
class JointReport:
    """One joint over the whole motion.

    Attributes:
        name: joint name.
        dq_impact: velocity at impact [rad/s] (0 for joints outside the impact limb).
        t_rise_s: rise time ti [s] of the impact profile (None for rest-to-rest joints).
        peak_velocity: max |q̇| [rad/s].
        velocity_limit: the model's limit × the task's scale [rad/s].
        peak_acceleration: max |q̈| [rad/s²].
        acceleration_limit: the task's limit [rad/s²].
        q_min, q_max: range reached [rad].
        lower, upper: position limits [rad].
        peak_torque: max |τ| by inverse dynamics [N m] (nan: not computed).
        torque_limit: the model's effort limit [N m] (inf: none).
    """

    name: str
    dq_impact: float
    t_rise_s: float | None
    peak_velocity: float
    velocity_limit: float
    peak_acceleration: float
    acceleration_limit: float
    q_min: float
    q_max: float
    lower: float
    upper: float
    peak_torque: float = math.nan
    torque_limit: float = math.inf


@dataclass(frozen=True)
class VelocityStep:
    """The velocity step of one impact joint at tf: the designed velocity drops (or jumps) in one sample
    from the impact velocity to the swing-back's start velocity, the instantaneous impact it models.

    Attributes:
        joint: joint name.
        time_s: the impact time [s].
        before, after: q̇ at tf (the impact velocity) and the swing-back's start velocity [rad/s].
        step: after - before [rad/s].
        implied_acceleration: |step| × rate [rad/s²] (what a controller tracking it sample by sample sees).
        acceleration_limit: the task's limit [rad/s²] (the smooth parts are checked against it; the step
            is the collision, reported, not checked).
    """

    joint: str
    time_s: float
    before: float
    after: float
    step: float
    implied_acceleration: float
    acceleration_limit: float


def velocity_steps(
    names_: tuple[str, ...] | list[str],
    t_impact: float,
    dq_before: np.ndarray,
    dq_after: np.ndarray,
    rate_hz: float,
    acceleration_limit: float,
) -> list[VelocityStep]:
    """The steps of the joints whose velocity changes at the impact (|step| > 1e-9 rad/s)."""
    out = []
    for n, b, a in zip(names_, dq_before, dq_after, strict=True):
        if abs(a - b) > 1e-9:
            out.append(
                VelocityStep(
                    n, float(t_impact), float(b), float(a), float(a - b), abs(a - b) * rate_hz, acceleration_limit
                )
            )
    return out


@dataclass(frozen=True)
class Violation:
    """A broken limit.

    Attributes:
        kind: ``position``, ``velocity``, ``acceleration``, ``torque``, ``zmp``, ``collision`` or (a warning)
            ``swing_back`` (a follow-through with the timed swing-back).
        what: joint name, ``zmp`` or the colliding pair.
        time_s: first time it happens [s].
        value: worst value (|q̇| for velocity; margin for the ZMP...).
        limit: the limit broken.
        message: one line with where and by how much.
    """

    kind: str
    what: str
    time_s: float
    value: float
    limit: float
    message: str


# --- the designer ----------------------------------------------------------------------------------


def _first_over(x: np.ndarray, limit: float) -> int | None:
    """Index of the first sample of ``x`` above ``limit`` (1e-9 of slack for rounding), or None."""
    over = np.flatnonzero(x > limit + 1e-9)
    return int(over[0]) if over.size else None


def _over_limit(kind: str, name: str, t: np.ndarray, x: np.ndarray, limit: float, message: str) -> Violation | None:
    """The Violation of ``limit`` by ``x`` (>= 0) from its first sample above it, or None.

    ``message`` is a ``str.format`` template with the fields ``name``, ``peak`` (the peak of ``x``),
    ``limit``, ``excess`` (peak - limit), ``t0`` (the first time over the limit) and ``tp`` (the peak's)."""
    first = _first_over(x, limit)
    if first is None:
        return None
    peak, t0, tp = float(x.max()), float(t[first]), float(t[int(x.argmax())])
    text = message.format(name=name, peak=peak, limit=limit, excess=peak - limit, t0=t0, tp=tp)
    return Violation(kind, name, t0, peak, limit, text)


def check_joints(
    ctx: TaskContext,
    t: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    velocity_limit: np.ndarray,
    acceleration_limit: float,
    rise_s: np.ndarray,
    dq_impact: np.ndarray,
) -> tuple[list[JointReport], list[Violation]]:
    """Per-joint reports and the position (beyond ``POSITION_TOL``), velocity and acceleration limits broken.

    Args:
        ctx: the task's context (joint names and limits).
        t: (n,) times [s]; q, dq, ddq: (n, nj) the motion [rad, rad/s, rad/s^2].
        velocity_limit: (nj,) [rad/s] (the model's, scaled); acceleration_limit: [rad/s^2].
        rise_s: (nj,) rise times of the impact profile [s] (nan: rest-to-rest); dq_impact: (nj,) [rad/s].
    """
    reports: list[JointReport] = []
    violations: list[Violation] = []
    for j, name in enumerate(ctx.names):
        av = np.abs(dq[:, j])
        aa = np.abs(ddq[:, j])
        reports.append(
            JointReport(
                name,
                float(dq_impact[j]),
                None if np.isnan(rise_s[j]) else float(rise_s[j]),
                float(av.max()),
                float(velocity_limit[j]),
                float(aa.max()),
                acceleration_limit,
                float(q[:, j].min()),
                float(q[:, j].max()),
                float(ctx.ix.lower[j]),
                float(ctx.ix.upper[j]),
            )
        )
        lo, hi = ctx.ix.lower[j], ctx.ix.upper[j]
        over = np.flatnonzero((q[:, j] < lo - POSITION_TOL) | (q[:, j] > hi + POSITION_TOL))
        if over.size:
            i = int(over[0])
            worst = float(max(lo - q[:, j].min(), q[:, j].max() - hi))
            violations.append(
                Violation(
                    "position",
                    name,
                    float(t[i]),
                    float(q[i, j]),
                    float(lo if q[i, j] < lo else hi),
                    f"{name} leaves its limits [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg "
                    f"from t = {t[i]:.3f} s "
                    f"by up to {math.degrees(worst):.2f} deg",
                )
            )
        vl = float(velocity_limit[j])
        v = _over_limit(
            "velocity",
            name,
            t,
            av,
            vl,
            "{name} velocity {peak:.3f} rad/s exceeds its limit {limit:.3f} rad/s by {excess:.3f} rad/s, "
            "from t = {t0:.3f} s (peak at t = {tp:.3f} s)",
        )
        a = _over_limit(
            "acceleration",
            name,
            t,
            aa,
            acceleration_limit,
            "{name} acceleration {peak:.2f} rad/s^2 exceeds {limit:g} rad/s^2 from t = {t0:.3f} s "
            "(peak at t = {tp:.3f} s)",
        )
        violations += [x for x in (v, a) if x is not None]
    return reports, violations


def check_zmp_margin(t: np.ndarray, margin: np.ndarray, min_margin_m: float) -> Violation | None:
    """The ZMP margin violation (first time below ``min_margin_m`` [m], the worst value), or None."""
    imin = int(margin.argmin())
    if margin[imin] < min_margin_m:
        i = int(np.flatnonzero(margin < min_margin_m)[0])
        return Violation(
            "zmp",
            "zmp",
            float(t[i]),
            float(margin[imin]),
            min_margin_m,
            f"ZMP margin {margin[imin] * 1000:.1f} mm at t = {t[imin]:.3f} s is below the required "
            f"{min_margin_m * 1000:.1f} mm (first at t = {t[i]:.3f} s; "
            "negative = outside the support polygon)",
        )
    return None


# --- torques (inverse dynamics) --------------------------------------------------------------------


def base_velocity_acceleration(t_s: np.ndarray, base: np.ndarray, split: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The free-flyer part of Pinocchio's v and v̇ (n, 6): the base's body twist (linear and angular
    velocity in the base frame) by central differences of the poses, and its time derivative, one-sided
    on both sides of sample ``split`` (the impact)."""
    n = len(t_s)
    v = np.zeros((n, 6))
    for i in range(n):
        a, b = max(i - 1, 0), min(i + 1, n - 1)
        if split is not None and i <= split < b:
            b = i
        if split is not None and a <= split < i:
            a = i
        if b == a:
            a, b = (i, i + 1) if i + 1 < n else (i - 1, i)
        m0 = pin.XYZQUATToSE3(base[a])
        m1 = pin.XYZQUATToSE3(base[b])
        # log of the relative motion in the frame of sample i (pose i is between a and b)
        mi = pin.XYZQUATToSE3(base[i])
        w = pin.log6(m0.actInv(m1)).vector / (t_s[b] - t_s[a])
        # the twist of the interval, expressed at sample i's frame
        v[i] = (mi.actInv(m0)).act(pin.Motion(w)).vector
    dv = np.empty_like(v)
    if split is None or split <= 2 or split >= n - 3:
        dv[:] = np.gradient(v, t_s, axis=0, edge_order=2)
    else:
        dv[: split + 1] = np.gradient(v[: split + 1], t_s[: split + 1], axis=0, edge_order=2)
        dv[split + 1 :] = np.gradient(v[split + 1 :], t_s[split + 1 :], axis=0, edge_order=2)
    return v, dv


def joint_torques(
    ctx: TaskContext,
    t_s: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    base: np.ndarray,
    split: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques (n, nj) [N m] of the designed motion by inverse dynamics, with the feet on the floor.

    Pinocchio's RNEA on the floating-base model gives ``τ = M(q) v̇ + h(q, v)`` for the designed joint
    q, q̇, q̈ and the base motion (the base follows the anchor sole; its twist and acceleration are
    differentiated from the poses). Its six base rows are the wrench the floor must supply; that wrench
    is split between the soles as the least-norm pair of sole wrenches ``f`` with ``J_cb^T f = τ_base``
    (no friction cone or unilaterality), and the joint torques are ``τ_joints - J_cj^T f``. Joints outside
    the legs (arms, chest, head) carry no contact term: their torques are RNEA's, whatever the split.

    Returns:
        (joint torques (n, nj), total floor wrench (n, 6) in the base frame [N, N m]).
    """
    model = ctx.model
    data = model.createData()
    vb, ab = base_velocity_acceleration(t_s, base, split)
    n = len(t_s)
    tau = np.empty((n, len(ctx.names)))
    wrench = np.empty((n, 6))
    fids = [model.getFrameId(f.frame) for f in ctx.feet]
    iv = ctx.ix.iv
    t_full = np.empty((n, model.nv))
    jc = np.empty((n, 6 * len(fids), model.nv))
    for i in range(n):
        qp = ctx.ix.to_pin(q[i], base[i])
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        v[:6], a[:6] = vb[i], ab[i]
        v[iv], a[iv] = dq[i], ddq[i]
        t_full[i] = pin.rnea(model, data, qp, v, a)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        for k, fid in enumerate(fids):
            jc[i, 6 * k : 6 * k + 6] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    # the least-norm sole wrenches f with J_cb^T f = tau_base: f = J_cb (J_cb^T J_cb)^-1 tau_base (each sole's
    # base block is an invertible adjoint, so J_cb has full column rank), all samples at once
    jcb = jc[:, :, :6]
    y = np.linalg.solve(np.swapaxes(jcb, 1, 2) @ jcb, t_full[:, :6, None])
    f = jcb @ y  # (n, 6 k, 1)
    tau[:] = (t_full - (np.swapaxes(jc, 1, 2) @ f)[:, :, 0])[:, iv]
    wrench[:] = t_full[:, :6]
    return tau, wrench


def check_torques(
    ctx: TaskContext, t: np.ndarray, tau: np.ndarray, effort_limit: np.ndarray
) -> tuple[np.ndarray, list[Violation]]:
    """Peak |τ| per joint (nj,) and the torque limits broken (joint, first time, peak, limit)."""
    peak = np.abs(tau).max(axis=0) if len(t) else np.zeros(len(ctx.names))
    out: list[Violation] = []
    for j, name in enumerate(ctx.names):
        lim = float(effort_limit[j])
        if not np.isfinite(lim) or lim <= 0:
            continue
        v = _over_limit(
            "torque",
            name,
            t,
            np.abs(tau[:, j]),
            lim,
            "{name} torque {peak:.1f} N m exceeds its limit {limit:.1f} N m by {excess:.1f} N m, "
            "from t = {t0:.3f} s (peak at t = {tp:.3f} s; inverse dynamics)",
        )
        if v is not None:
            out.append(v)
    return peak, out
