"""The whole impact motion: key postures by IK, approach → impact → swing-back, checks, the designed Trial.

``design(task)`` solves every key posture with the feet fixed (``impactlog.design.ik``), computes the
impact joint velocities ``q̇f = J⁻¹ [v_f; ω_f]`` of the impact limb at the impact posture, plans

1. the approach: from the start posture to the impact's start posture, rest-to-rest, then a hold;
2. the impact: the limb's joints on the velocity-domain profile (rise/constant), every other joint
   rest-to-rest, so that at tf only the limb moves and the tool has exactly the designed velocity;
3. the swing-back: quintic to the return posture, starting with zero, the impact or a fraction of the
   impact velocity, then a hold;

keeps both soles fixed at every sample (the base follows the right sole, the left leg is corrected by
a few Newton steps where interpolation moved the left sole), and checks joint position, velocity and
acceleration limits, the multibody ZMP margin in the support polygon and self-collision.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from impactlog import dynamics, kinematics, spatial
from impactlog.design.assembly import designed_trial
from impactlog.design.backswing import backswing_change, backswing_duration, clear_in_bands
from impactlog.design.changes import start_change
from impactlog.design.checks import (
    Violation,
    check_joints,
    check_torques,
    check_zmp_margin,
    joint_torques,
    velocity_steps,
)
from impactlog.design.collision import PairSource, SelfCollision, check_clearance, self_collision_model
from impactlog.design.ik import IkResult
from impactlog.design.placement import auto_placement
from impactlog.design.posture import (
    KeyPostures,
    TaskContext,
    ancestor_joints,
    frame_jacobian,
    impact_velocity,
    solve_posture,
)
from impactlog.design.profile import ImpactProfile, check_impact_feasibility, impact_profile, quintic
from impactlog.design.result import Design
from impactlog.design.swing_back import follow_through_duration, swing_back
from impactlog.design.task import Task, task_robot
from impactlog.design.timeline import Timeline, timeline
from impactlog.dynamics import zmp_margin
from impactlog.errors import DesignError

ZERO_VELOCITY_TOL = 1e-6  # |q̇f| below this [rad/s]: the joint moves rest-to-rest

# --- helpers ---------------------------------------------------------------------------------------


MIN_RISE_FRACTION = 0.2
"""Adjusted start angles keep ti >= this fraction of tf (bounds the rise acceleration 1.5 q̇f / ti)."""


def feasible_bands(
    q_f: np.ndarray,
    dq_f: np.ndarray,
    tf: float,
    lower: np.ndarray,
    upper: np.ndarray,
    names_: Sequence[str],
    *,
    min_rise_fraction: float = MIN_RISE_FRACTION,
) -> dict[str, tuple[float, float]]:
    """Start angles [rad] for which each joint's impact profile is feasible with ti in
    ``[min_rise_fraction tf, tf]``: ``q_s = q_f - q̇f (tf - ti / 2)``, intersected with the joint limits.

    Raises:
        DesignError: a joint whose band lies outside its limits (with the numbers and what to change).
    """
    out = {}
    for j in range(len(q_f)):
        if abs(dq_f[j]) <= ZERO_VELOCITY_TOL:
            continue
        a = q_f[j] - dq_f[j] * tf * (1.0 - min_rise_fraction / 2.0)  # ti = min_rise_fraction tf
        b = q_f[j] - dq_f[j] * tf / 2.0  # ti = tf
        lo, hi = max(min(a, b), lower[j]), min(max(a, b), upper[j])
        if lo > hi:
            raise DesignError(
                f"joint {names_[j]}: no start angle inside its limits makes the impact profile feasible "
                f"(band {math.degrees(min(a, b)):.1f}..{math.degrees(max(a, b)):.1f} deg, limits "
                f"{math.degrees(lower[j]):.1f}..{math.degrees(upper[j]):.1f} deg): lower its impact velocity "
                f"({dq_f[j]:+.3f} rad/s), shorten tf or change the impact posture"
            )
        out[names_[j]] = (lo, hi)
    return out


def _hold_feet(ctx: TaskContext, q: np.ndarray, iterations: int = 6) -> tuple[np.ndarray, np.ndarray, float]:
    """Base poses that keep the anchor sole fixed, and the other legs' joints corrected by Newton steps
    (batched over all samples) so that their soles stay at their targets.

    Returns:
        (q, base, largest sole drift the correction removed [m]).
    """
    # technical debt: this closed-chain projection belongs with the kinematics; it stays here until
    # kinematics has a closed-chain (two feet on the floor) projection for other callers to share
    robot, ix = ctx.robot, ctx.ix
    n = q.shape[0]
    q = q.copy()
    a = ctx.anchor
    assert a.position is not None and a.rotation is not None
    ident = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (n, 1))
    t_ba = np.asarray(kinematics.frame_pose(robot, a.frame, q, ident))  # base -> anchor sole
    t_a = np.eye(4)
    t_a[:3, :3], t_a[:3, 3] = a.rotation, a.position
    t_base = t_a @ np.linalg.inv(t_ba)
    base = np.hstack([t_base[:, :3, 3], spatial.matrix_to_quat(t_base[:, :3, :3])])
    drift = 0.0
    for f in ctx.feet[1:]:
        assert f.position is not None and f.rotation is not None
        leg = [ix.index(j) for j in ancestor_joints(ctx.model, f.frame)]
        todo = np.arange(n)
        for it in range(iterations + 1):
            m = np.asarray(kinematics.frame_pose(robot, f.frame, q[todo], base[todo]))
            e = np.hstack([
                f.position - m[:, :3, 3],
                spatial.matrix_to_rotvec(f.rotation @ np.swapaxes(m[:, :3, :3], 1, 2)),
            ])  # fmt: skip
            if it == 0:
                drift = max(drift, float(np.linalg.norm(e[:, :3], axis=1).max(initial=0.0)))
            big = np.linalg.norm(e, axis=1) > 1e-11
            todo, e = todo[big], e[big]
            if not todo.size or it == iterations:
                break
            jac = np.asarray(kinematics.frame_jacobian(robot, f.frame, q[todo], base[todo]))[:, :, 6 + np.array(leg)]
            # damped: a straight knee (singular leg) gets a bounded step instead of a blow-up
            jt = np.swapaxes(jac, 1, 2)
            lhs = jt @ jac + 1e-6 * np.eye(len(leg))
            q[np.ix_(todo, leg)] += np.linalg.solve(lhs, jt @ e[:, :, None])[:, :, 0]
    return q, base, drift


def _base_twist(t_s: np.ndarray, base: np.ndarray) -> np.ndarray:
    """World-aligned base twist (n, 6) [m/s, rad/s] by central differences of the poses (one-sided at
    the ends for the position, zero angular velocity at the two end samples)."""
    v = np.gradient(base[:, :3], t_s, axis=0)
    w = np.zeros((len(t_s), 3))
    if len(t_s) > 2:
        w[1:-1] = spatial.quat_turn_rotvec(base[:-2, 3:7], base[2:, 3:7]) / (t_s[2:] - t_s[:-2])[:, None]
    return np.hstack([v, w])


def _gradient(x: np.ndarray, t_s: np.ndarray, split: int | None) -> np.ndarray:
    """d x / dt along axis 0 (second order), one-sided on both sides of sample ``split`` (the impact:
    the velocity may jump there; the value at ``split`` is the pre-impact derivative)."""
    if split is None or split <= 2 or split >= len(t_s) - 3:
        return np.gradient(x, t_s, axis=0, edge_order=2)
    out = np.empty_like(x)
    out[: split + 1] = np.gradient(x[: split + 1], t_s[: split + 1], axis=0, edge_order=2)
    out[split + 1 :] = np.gradient(x[split + 1 :], t_s[split + 1 :], axis=0, edge_order=2)
    return out


def _dynamics(
    ctx: TaskContext, t_s: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, base: np.ndarray
) -> dict[str, np.ndarray]:
    """CoM, multibody ZMP (floor z = 0, from the analytic q̇ and q̈), tool pose and twist at every sample
    (``impactlog.dynamics`` / ``impactlog.kinematics``)."""
    robot = ctx.robot
    twist = _base_twist(t_s, base)
    com = np.asarray(dynamics.com(robot, q, base))
    zmp = np.asarray(dynamics.zmp_multibody(robot, t_s, q, base, dq=dq, ddq=ddq, base_twist=twist))
    n = len(t_s)
    tool = np.full((n, 7), np.nan)
    tool_v = np.full((n, 6), np.nan)
    if ctx.tool_frame:
        m = np.asarray(kinematics.frame_pose(robot, ctx.tool_frame, q, base))
        tool[:, :3] = m[:, :3, 3]
        tool[:, 3:] = spatial.matrix_to_quat(m[:, :3, :3])
        tool_v = np.asarray(kinematics.frame_velocity(robot, ctx.tool_frame, q, dq, base, twist))
    return {"com": com, "zmp": zmp, "tool": tool, "tool_v": tool_v}


def _support_polygon(ctx: TaskContext) -> np.ndarray:
    """Convex hull (k, 2) of both soles (fixed for the whole motion)."""
    # scipy.spatial (~1.4 s): only when a design's support polygon is built
    from scipy.spatial import ConvexHull

    pts = []
    for f in ctx.feet:
        assert f.position is not None and f.rotation is not None
        c = np.asarray(ctx.robot.soles[f.label].corners, dtype=np.float64)
        pts.append((f.position + c @ f.rotation.T)[:, :2])
    p = np.vstack(pts)
    hull = ConvexHull(p)
    return p[hull.vertices]


def design(
    task: Task,
    *,
    robot: Any = None,
    adjust_start: bool | None = None,
    collision_pairs: PairSource | Sequence[Any] | None = None,
) -> Design:
    """Design the impact motion of ``task``.

    The steps, each a function below: the key postures (:class:`~impactlog.design.posture.KeyPostures`),
    the impact profile (:func:`_impact_profile`), the timeline and joint trajectories of approach and
    impact (:func:`_timeline`, :func:`_approach_and_impact`), the swing-back (:func:`_swing_back`), the
    feet held on the floor and the dynamics, the impact numbers (:func:`_impact_numbers`), the checks
    (:mod:`impactlog.design.checks`) and the trial assembly (:func:`~impactlog.design.assembly.designed_trial`).

    Args:
        task: the task (``impactlog.design.task.load_task``).
        robot: a RobotModel; default: the task's robot.
        adjust_start: move the impact limb's start angles into their feasible bands when the requested
            start posture makes the profile infeasible (default: the task's ``impact.adjust_start``).
        collision_pairs: the simulator's self-collision pairs or the function giving them for a robot
            (``impactlog.simulate.self_collision_pairs``); required while ``checks.self_collision`` is on.

    Raises:
        DesignError: an unreachable posture (residual, limiting joints, target), an infeasible profile
            (per joint, with the numbers and what to change).
        ModelError: unknown joints, frames, soles or tools.
    """
    robot = robot if robot is not None else task_robot(task)
    notes: list[str] = []
    changes: list[dict[str, Any]] = []
    if task.placement == "auto":
        task, where = auto_placement(task, robot)
        changes.append(where)
        notes.append(where["message"])
    ctx = TaskContext(task, robot)
    imp = task.impact
    adjust = task.impact.adjust_start if adjust_start is None else adjust_start
    k_tf = imp.duration_s * task.rate_hz
    if abs(k_tf - round(k_tf)) > 1e-6:
        raise DesignError(
            f"impact.duration_s = {imp.duration_s:g} s must be a multiple of the sample period "
            f"{1.0 / task.rate_hz:g} s (rate_hz = {task.rate_hz:g}), so that the impact falls on a sample"
        )
    sc = self_collision_model(ctx, collision_pairs)
    ctx.collision = sc  # the IK keeps the clearance (impactlog.design.posture.solve_posture)
    if sc is None:
        notes.append("self-collision NOT checked (checks.self_collision = false)")
    clearance = task.checks.min_clearance_m
    postures = KeyPostures(ctx)
    p_start = postures.get(imp.start)
    check_clearance(sc, imp.start, p_start.q, p_start.base, clearance)
    p_target = postures.get(imp.target, init=p_start)
    check_clearance(sc, imp.target, p_target.q, p_target.base, clearance)
    prof, dqf, p_start, p_prof = _impact_profile(ctx, postures, p_start, p_target, adjust, notes, changes, sc)
    jidx = np.array([ctx.ix.index(j) for j in imp.joints])
    t_bs = backswing_duration(ctx, p_start.q[jidx], p_prof.q[jidx], jidx) if p_prof is not p_start else 0.0
    t_ft = (
        follow_through_duration(dqf, task.checks.acceleration_limit_rad_s2, ctx.dt)
        if task.swing_back.start_velocity == "follow_through"
        else 0.0
    )
    tl = timeline(ctx, postures, p_target, notes, backswing_s=t_bs, follow_through_s=t_ft)
    for name, p in ((task.approach.start, tl.p_app), (task.swing_back.target, tl.p_end)):
        check_clearance(sc, name, p.q, p.base, clearance)
    if t_bs > 0:
        changes.append(backswing_change(ctx, tl, p_start, p_prof, jidx, sc))
    if tl.t_ft > 0:
        peak = 1.5 * float(np.max(np.abs(dqf))) / tl.t_ft
        changes.append(
            {
                "what": "follow_through",
                "from_s": tl.t_impact,
                "duration_s": tl.t_ft,
                "peak_acceleration_rad_s2": peak,
                "message": (
                    f"follow-through designed: after the impact the limb decelerates to rest in {tl.t_ft:g} s "
                    f"(peak {peak:.1f} rad/s^2 of the {task.checks.acceleration_limit_rad_s2:g} allowed), as it does "
                    "when it meets no nail; no velocity step at tf; the swing-back starts from that rest state"
                ),
            }
        )
    q, dq, ddq = _approach_and_impact(ctx, tl, p_start, p_prof, p_target, prof, jidx)
    dq_after = swing_back(ctx, tl, p_target, dqf, jidx, q, dq, ddq, notes)
    q, base = _feet_on_the_floor(ctx, tl, q, dq, ddq, notes)
    dyn = _dynamics(ctx, tl.t, q, dq, ddq, base)
    hull = _support_polygon(ctx)
    margin = np.asarray(zmp_margin(dyn["zmp"][:, :2], hull))
    tool_v, speed, tpos_err = _impact_numbers(ctx, tl.i_impact, p_target, q, dq, base, dyn)
    # --- checks
    ck = task.checks
    rise = np.full(len(ctx.names), np.nan)
    rise[jidx] = prof.t_rise_s
    dq_impact = np.zeros(len(ctx.names))
    dq_impact[jidx] = prof.dq_final
    vlim = np.asarray(robot.velocity_limit, dtype=float) * ck.velocity_scale
    joints_rep, violations = check_joints(ctx, tl.t, q, dq, ddq, vlim, ck.acceleration_limit_rad_s2, rise, dq_impact)
    # torques by inverse dynamics (RNEA, floating base, floor wrench split between the soles)
    tau, _ = joint_torques(ctx, tl.t, q, dq, ddq, base, split=tl.i_impact)
    peak_tau, torque_over = check_torques(ctx, tl.t, tau, np.asarray(robot.effort_limit, dtype=float))
    violations.extend(torque_over)
    elim = np.asarray(robot.effort_limit, dtype=float)
    joints_rep = [
        replace(r, peak_torque=float(peak_tau[j]), torque_limit=float(elim[j]) if elim[j] > 0 else math.inf)
        for j, r in enumerate(joints_rep)
    ]
    steps = velocity_steps(
        imp.joints, tl.t_impact, dq[tl.i_impact, jidx], dq_after[jidx], task.rate_hz, ck.acceleration_limit_rad_s2
    )
    zmp_low = check_zmp_margin(tl.t, margin, ck.min_zmp_margin_m)
    if zmp_low is not None:
        violations.append(zmp_low)
    warnings: list[Violation] = []
    if tl.t_ft > 0 and task.swing_back.trigger == "timed":
        # the follow-through decelerates the limb through where the nail is, as when it meets none: with the
        # nail there and the swing-back at a fixed time it is replayed into the nail (impactlog simulate:
        # examples/paper_nailing.toml, timed, falls during its second blow)
        warnings.append(
            Violation(
                kind="swing_back",
                what=task.tool,
                time_s=tl.t_impact,
                value=tl.t_ft,
                limit=0.0,
                message=(
                    f"the follow-through ({tl.t_ft:g} s after the impact at {tl.t_impact:g} s) with the timed "
                    "swing-back drives the tool on through where the nail is: on the nail the arm keeps pressing "
                    'for that long and the robot may fall; use [swing_back] trigger = "on_contact" (swing back '
                    'when the wrist F/T feels the contact) or start_velocity = "zero"'
                ),
            )
        )
    closest = None
    if sc is not None:
        hits, near = sc.check_motion(tl.t, q, base, stride=max(1, round(task.rate_hz / 100)))
        violations.extend(hits)
        closest = {
            "links": [near.link_a, near.link_b],
            "distance_m": near.distance_m,
            "pairs": len(sc.link_pairs),
            "clearance_m": clearance,
        }
    # --- the trial
    trial = designed_trial(
        ctx, task, tl.t_ns, q, dq, ddq, base, dyn, margin, tl.t_impact, tl.t_start, p_start, p_target, hull
    )
    trial.meta.update(
        {
            "impact_time_s": tl.t_impact,
            "impact_start_s": tl.t_start,
            "profile_start_s": tl.t_imp,
            "backswing_s": tl.t_backswing,
            "follow_through_s": tl.t_ft,
            "swing_back_start_s": tl.t_sb_start,
            "tool": task.tool,
            "tool_frame": ctx.tool_frame,
            "hand_frame": ctx.hand_frame,
            "impact_joints": list(imp.joints),
            "dq_impact": [float(x) for x in prof.dq_final],
            "t_rise_s": [None if np.isnan(x) else float(x) for x in prof.t_rise_s],
            "tool_speed_at_impact_mps": speed,
            "min_zmp_margin_m": float(margin.min()),
            "support_polygon": hull.tolist(),
        }
    )
    trial.notes.extend(notes)
    return Design(
        task=task,
        trial=trial,
        postures=postures.solved,
        impact_time_s=tl.t_impact,
        impact_joints=tuple(imp.joints),
        dq_impact=prof.dq_final,
        t_rise_s=prof.t_rise_s,
        tool_velocity_at_impact=np.asarray(tool_v, dtype=float),
        tool_speed_at_impact_mps=speed,
        tool_position_error_m=tpos_err,
        min_zmp_margin_m=float(margin.min()),
        joints=tuple(joints_rep),
        violations=tuple(violations),
        warnings=tuple(warnings),
        notes=tuple(notes),
        velocity_steps=tuple(steps),
        changes=tuple(changes),
        closest_approach=closest,
    )


def _impact_profile(
    ctx: TaskContext,
    postures: KeyPostures,
    p_start: IkResult,
    p_target: IkResult,
    adjust: bool,
    notes: list[str],
    changes: list[dict[str, Any]] | None = None,
    sc: SelfCollision | None = None,
) -> tuple[ImpactProfile, np.ndarray, IkResult, IkResult]:
    """The impact limb's velocity-domain profile from the start to the target posture.

    The impact velocities ``q̇f`` from the task's twist at the target posture; when the profile is
    infeasible from the requested start, either a DesignError (per joint, what to change), or, with
    ``impact.backswing``, the start kept and a backswing posture in the feasible bands chosen for the
    profile to start from, or, with ``adjust``, the start posture re-solved with the limb inside its
    feasible bands. A backswing or moved start keeps the task's clearance (``sc``).

    Returns:
        (the profile, q̇f of the impact joints [rad/s], the start posture as used, the posture the profile
        starts from: the start posture, or the backswing's).
    """
    task, imp = ctx.task, ctx.task.impact
    jidx = np.array([ctx.ix.index(j) for j in imp.joints])
    twist = np.concatenate([imp.linear_velocity_mps, imp.angular_velocity_rad_s])
    vframe = ctx.hand_frame if imp.velocity_frame == "hand" else ctx.tool_frame
    if vframe is None:
        raise DesignError("impact.velocity_frame is 'tool' but the task has no tool (key 'tool')")
    dqf, twist_res = impact_velocity(ctx, p_target.q, p_target.base, imp.joints, vframe, twist)
    if twist_res > 1e-6:
        notes.append(f"the impact joints cannot produce the whole twist: residual {twist_res:.3g} (least squares)")
    dqf = np.where(np.abs(dqf) <= ZERO_VELOCITY_TOL, 0.0, dqf)
    tf = imp.duration_s
    qs_arm = p_start.q[jidx]
    report = check_impact_feasibility(qs_arm, p_target.q[jidx], dqf, tf, names=imp.joints)
    p_prof = p_start
    if any(not r.feasible for r in report):
        if not (adjust or imp.backswing):
            msgs = [r.message for r in report if not r.feasible]
            raise DesignError(
                f"task '{task.name}': impact profile infeasible for {len(msgs)} joint(s) (tf = {tf:g} s):\n  "
                + "\n  ".join(msgs)
                + "\n  (or set impact.backswing = true to swing back into the feasible bands first, or "
                "impact.adjust_start = true to move the start posture into them)"
            )
        bands = feasible_bands(p_target.q[jidx], dqf, tf, ctx.ix.lower[jidx], ctx.ix.upper[jidx], imp.joints)
        q0 = p_start.q.copy()
        for n, (lo, hi) in bands.items():
            j = ctx.ix.index(n)
            q0[j] = min(max(q0[j], lo), hi)
        if imp.backswing:
            q_bs = clear_in_bands(ctx, sc, q0, p_start.base, bands, task.checks.min_clearance_m, "backswing")
            p_prof = replace(p_start, q=q_bs, base=ctx.base_for(q_bs), residuals=(), limiting_joints=())
            moved = [
                f"{n} {math.degrees(p_start.q[ctx.ix.index(n)]):+.1f} -> {math.degrees(q_bs[ctx.ix.index(n)]):+.1f} deg"
                for n in imp.joints
                if abs(p_start.q[ctx.ix.index(n)] - q_bs[ctx.ix.index(n)]) > 1e-4
            ]
            notes.append(
                f"backswing: the limb leaves '{imp.start}' rest-to-rest into its feasible bands ({'; '.join(moved)}) "
                "before the impact profile; the start posture is the task's"
            )
            prof = impact_profile(q_bs[jidx], p_target.q[jidx], dqf, tf, names=imp.joints)
            return prof, dqf, p_start, p_prof
        requested = p_start
        # the body keeps the posture solved for the requested targets; the limb gets as close as its
        # bands allow (re-solving the whole body bends the waist far over to chase the hand target)
        p_start = solve_posture(
            ctx,
            task.posture(imp.start),
            q0,
            p_start.base,
            p_start.q,
            bounds=bands,
            raise_on_failure=False,
            free=list(imp.joints),
        )
        cleared = ""
        if sc is not None and sc.closest(p_start.q, p_start.base).distance_m < task.checks.min_clearance_m:
            near = sc.closest(p_start.q, p_start.base)
            q_c = clear_in_bands(ctx, sc, p_start.q, p_start.base, bands, task.checks.min_clearance_m, imp.start)
            p_start = replace(p_start, q=q_c, base=ctx.base_for(q_c), residuals=())
            cleared = (
                f"; then moved within the bands to keep {task.checks.min_clearance_m * 1000:.1f} mm from the body "
                f"({near.link_a} and {near.link_b} were at {near.distance_m * 1000:.1f} mm)"
            )
        postures.solved[imp.start] = p_start
        p_prof = p_start
        moved = [
            f"{n} {math.degrees(requested.q[ctx.ix.index(n)]):+.1f} -> "
            f"{math.degrees(p_start.q[ctx.ix.index(n)]):+.1f} deg"
            for n in imp.joints
            if abs(requested.q[ctx.ix.index(n)] - p_start.q[ctx.ix.index(n)]) > 1e-4
        ]
        change = start_change(ctx, imp.start, requested, p_start, report, bands)
        notes.append(
            f"start posture '{imp.start}' re-solved with the impact joints inside their feasible bands "
            f"({'; '.join(moved)}){cleared}: the hand moved {change['hand_moved_m'] * 1000:.1f} mm and turned "
            f"{change['hand_turned_deg']:.1f} deg"
        )
        if changes is not None:
            changes.append(change)
    prof = impact_profile(p_prof.q[jidx], p_target.q[jidx], dqf, tf, names=imp.joints)
    return prof, dqf, p_start, p_prof


def _approach_and_impact(
    ctx: TaskContext,
    tl: Timeline,
    p_start: IkResult,
    p_prof: IkResult,
    p_target: IkResult,
    prof: ImpactProfile,
    jidx: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ (n, nj) of the approach (quintic rest-to-rest, then a hold), the backswing (the limb
    rest-to-rest from the start to ``p_prof``, the rest held) and the impact (the limb on its profile from
    ``p_prof``, every other joint quintic rest-to-rest); the swing-back rows are left for :func:`swing_back`."""
    t = tl.t
    nj = len(ctx.names)
    q = np.empty((len(t), nj))
    dq = np.zeros((len(t), nj))
    ddq = np.zeros((len(t), nj))
    eps = 0.5 * ctx.dt
    m = t < tl.t_app - eps
    if tl.t_app > 0:
        q[m], dq[m], ddq[m] = quintic(tl.p_app.q, p_start.q, tl.t_app).evaluate(t[m])
    m = (t >= tl.t_app - eps) & (t < tl.t_start - eps)
    q[m] = p_start.q
    m = (t >= tl.t_start - eps) & (t < tl.t_imp - eps)
    if m.any():
        q[m] = p_start.q
        qa, va, aa = quintic(p_start.q[jidx], p_prof.q[jidx], tl.t_backswing).evaluate(t[m] - tl.t_start)
        q[np.ix_(m, jidx)], dq[np.ix_(m, jidx)], ddq[np.ix_(m, jidx)] = qa, va, aa
    m = (t >= tl.t_imp - eps) & (t <= tl.t_impact + eps)
    tt = t[m] - tl.t_imp
    q_b, v_b, a_b = quintic(p_start.q, p_target.q, tl.tf).evaluate(tt)
    q_a, v_a, a_a = prof.evaluate(tt)
    q_b[:, jidx], v_b[:, jidx], a_b[:, jidx] = q_a, v_a, a_a
    q[m], dq[m], ddq[m] = q_b, v_b, a_b
    return q, dq, ddq


def _feet_on_the_floor(
    ctx: TaskContext, tl: Timeline, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, notes: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Both soles fixed at every sample (:func:`_hold_feet`); the leg correction's derivatives are added
    to q̇, q̈ in place. Returns the corrected q and the base poses."""
    q_fix, base, drift = _hold_feet(ctx, q)
    if drift > 1e-9:
        legs = sorted({ctx.ix.index(j) for f in ctx.feet[1:] for j in ancestor_joints(ctx.model, f.frame)})
        # the correction is small and smooth: differentiate it alone, keep the analytic profile's part
        corr = q_fix[:, legs] - q[:, legs]
        dcorr = _gradient(corr, tl.t, tl.i_impact)
        dq[:, legs] += dcorr
        ddq[:, legs] += _gradient(dcorr, tl.t, tl.i_impact)
        notes.append(f"left sole held by correcting its leg: largest interpolation drift {drift * 1000:.3f} mm")
    return q_fix, base


def _impact_numbers(
    ctx: TaskContext,
    i_imp: int,
    p_target: IkResult,
    q: np.ndarray,
    dq: np.ndarray,
    base: np.ndarray,
    dyn: dict[str, np.ndarray],
) -> tuple[np.ndarray, float, float]:
    """(tool twist at impact (6,), tool speed along the task's impact direction [m/s], distance of the
    tool (else the hand) to its impact target [m])."""
    imp = ctx.task.impact
    tool_v = dyn["tool_v"][i_imp] if ctx.tool_frame else _frame_twist(ctx, q[i_imp], dq[i_imp], base[i_imp])
    vdir = np.asarray(imp.linear_velocity_mps, dtype=float)
    if ctx.tool_frame is not None and imp.velocity_frame == "hand":
        # the direction that matters is the tool's designed velocity v + ω × r
        _, m_hand = frame_jacobian(ctx, p_target.q, p_target.base, ctx.hand_frame)
        _, m_tool = frame_jacobian(ctx, p_target.q, p_target.base, ctx.tool_frame)
        vdir = vdir + np.cross(np.asarray(imp.angular_velocity_rad_s), m_tool.translation - m_hand.translation)
    nrm = float(np.linalg.norm(vdir))
    speed = float(tool_v[:3] @ vdir / nrm) if nrm > 0 else float(np.linalg.norm(tool_v[:3]))
    tpos_err = 0.0
    tgt = ctx.task.posture(imp.target)
    if tgt.tool is not None and tgt.tool.position is not None and ctx.tool_frame:
        tpos_err = float(np.linalg.norm(dyn["tool"][i_imp, :3] - np.asarray(tgt.tool.position)))
    elif tgt.hand is not None and tgt.hand.position is not None:
        _, mh = frame_jacobian(ctx, q[i_imp], base[i_imp], ctx.hand_frame)
        tpos_err = float(np.linalg.norm(mh.translation - np.asarray(tgt.hand.position)))
    return tool_v, speed, tpos_err


def _frame_twist(ctx: TaskContext, q: np.ndarray, dq: np.ndarray, base: np.ndarray) -> np.ndarray:
    jac, _ = frame_jacobian(ctx, q, base, ctx.hand_frame)
    return jac[:, ctx.ix.iv] @ dq
