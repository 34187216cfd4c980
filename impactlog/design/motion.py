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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import impactlog.design.ik as ikm
import impactlog.parsers as parsers
from impactlog import dynamics, kinematics, names, spatial
from impactlog.design.profile import check_impact_feasibility, impact_profile, quintic
from impactlog.design.task import HALF_SITTING, MeasuredVelocity, Posture, Target, Task, task_robot
from impactlog.dynamics import zmp_margin
from impactlog.errors import DesignError, ModelError
from impactlog.store import Signal, Trial

TOOL_POSE = "tool_pose"
"""Signal: world pose of the tool frame (x y z qx qy qz qw)."""
TOOL_VELOCITY = "tool_velocity"
"""Signal: world-aligned twist of the tool frame at its origin (vx vy vz wx wy wz) [m/s, rad/s]."""
TWIST_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")
EVENT_IMPACT = "impact"
ZERO_VELOCITY_TOL = 1e-6  # |q̇f| below this [rad/s]: the joint moves rest-to-rest
LEG_POSTURE_FACTOR = 10.0  # the posture task holds the legs this much harder than the other joints
POSITION_TOL = 1e-4  # [rad] a joint this far past a limit counts as over it (leg corrections round)


# --- results ---------------------------------------------------------------------------------------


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


@dataclass(frozen=True)
class Violation:
    """A broken limit.

    Attributes:
        kind: ``position``, ``velocity``, ``acceleration``, ``zmp`` or ``collision``.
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


@dataclass(frozen=True, eq=False)
class Design:
    """A designed impact motion and its report.

    Attributes:
        task: the task.
        trial: the designed Trial (q, dq, ddq, base, com, zmp_ref, tool_pose, tool_velocity, events).
        postures: the solved key postures (the impact start posture as actually used).
        impact_time_s: time of the impact in the trial [s].
        impact_joints: the impact limb's joints.
        dq_impact: their impact velocities [rad/s].
        t_rise_s: their rise times [s] (nan: rest-to-rest).
        twist_impact: tool-frame (or hand) twist the design gives at impact, world [m/s, rad/s].
        tool_velocity_at_impact: (6,) tool twist at impact (world-aligned, at the tool origin).
        tool_speed_at_impact_mps: tool speed along the direction of the task's impact velocity.
        tool_position_error_m: distance of the tool frame to its impact target at tf.
        min_zmp_margin_m: smallest signed distance of the ZMP inside the support polygon [m].
        joints: per-joint report.
        violations: broken limits (a motion with any is written only with ``--force``).
        warnings: findings that do not block the output: self-collisions of the model's collision
            primitives (unless ``checks.collision_is_error``).
        notes: remarks (start posture moved into the feasible band, segment durations snapped...).
    """

    task: Task
    trial: Trial
    postures: dict[str, ikm.IkResult]
    impact_time_s: float
    impact_joints: tuple[str, ...]
    dq_impact: np.ndarray
    t_rise_s: np.ndarray
    tool_velocity_at_impact: np.ndarray
    tool_speed_at_impact_mps: float
    tool_position_error_m: float
    min_zmp_margin_m: float
    joints: tuple[JointReport, ...]
    violations: tuple[Violation, ...]
    warnings: tuple[Violation, ...] = field(default_factory=tuple)
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        """No limit is broken."""
        return not self.violations

    def summary(self, files: Sequence[str | Path] = ()) -> dict[str, Any]:
        """The JSON summary (stable keys: impact_time_s, tool_speed_at_impact_mps, min_zmp_margin_m,
        joints[{name, dq_impact, t_rise_s, peak_velocity, velocity_limit}], files)."""
        return {
            "task": self.task.name,
            "robot": self.trial.robot,
            "ok": self.ok,
            "impact_time_s": self.impact_time_s,
            "duration_s": self.trial.duration_s,
            "rate_hz": self.task.rate_hz,
            "tool_speed_at_impact_mps": self.tool_speed_at_impact_mps,
            "tool_velocity_at_impact": [float(x) for x in self.tool_velocity_at_impact],
            "tool_position_error_m": self.tool_position_error_m,
            "min_zmp_margin_m": self.min_zmp_margin_m,
            "joints": [
                {
                    "name": j.name,
                    "dq_impact": j.dq_impact,
                    "t_rise_s": j.t_rise_s,
                    "peak_velocity": j.peak_velocity,
                    "velocity_limit": _finite(j.velocity_limit),
                    "peak_acceleration": j.peak_acceleration,
                    "acceleration_limit": _finite(j.acceleration_limit),
                }
                for j in self.joints
            ],
            "postures": {
                n: {
                    "iterations": r.iterations,
                    "max_position_error_m": r.max_position_error_m,
                    "max_orientation_error_deg": r.max_orientation_error_deg,
                }
                for n, r in self.postures.items()
            },
            "violations": [
                {
                    "kind": v.kind,
                    "what": v.what,
                    "time_s": v.time_s,
                    "value": v.value,
                    "limit": v.limit,
                    "message": v.message,
                }
                for v in self.violations
            ],
            "warnings": [
                {"kind": v.kind, "what": v.what, "time_s": v.time_s, "value": v.value, "message": v.message}
                for v in self.warnings
            ],
            "notes": list(self.notes),
            "files": [str(f) for f in files],
        }


# --- helpers ---------------------------------------------------------------------------------------


def _finite(x: float) -> float | None:
    """``x``, or None for an unbounded limit (JSON has no infinity)."""
    return float(x) if np.isfinite(x) and abs(x) < 1e300 else None


def _ancestor_joints(model: pin.Model, frame: str) -> list[str]:
    """Names of the actuated joints between the base and ``frame``."""
    jid = model.frames[ikm.frame_id(model, frame)].parentJoint
    out = []
    while jid > 1:  # 0 = universe, 1 = the free flyer
        out.append(model.names[jid])
        jid = model.parents[jid]
    return out[::-1]


def _rotation(t: Target | None) -> np.ndarray | None:
    if t is None or t.rpy_deg is None:
        return None
    return spatial.rpy_to_matrix(np.radians(t.rpy_deg))


def _position(t: Target | None) -> np.ndarray | None:
    if t is None or t.position is None:
        return None
    return np.asarray(t.position, dtype=np.float64)


class _Context:
    """Robot, frames and foot targets of one task."""

    def __init__(self, task: Task, robot: Any):
        self.task, self.robot = task, robot
        self.model: pin.Model = robot.model
        self.names: tuple[str, ...] = tuple(robot.joint_names)
        self.ix = ikm._Indexer(robot)
        for j in task.impact.joints:
            self.ix.index(j)  # ModelError listing the model's joints
        if task.tool:
            if task.tool not in robot.tools:
                raise ModelError(
                    f"task '{task.name}': unknown tool '{task.tool}'; the robot {robot.name} has: "
                    f"{', '.join(robot.tools) or '(none)'}"
                )
            self.tool_frame: str | None = robot.tools[task.tool].frame
        else:
            self.tool_frame = None
        self.hand_frame = task.hand_frame or task.impact.joints[-1]
        ikm.frame_id(self.model, self.hand_frame)
        self.feet: list[ikm.FrameTarget] = []
        for f in task.feet:
            if f.name not in robot.soles:
                raise ModelError(
                    f"task '{task.name}': unknown sole '{f.name}'; the robot has: {', '.join(robot.soles)}"
                )
            self.feet.append(
                ikm.FrameTarget(
                    f.name,
                    robot.soles[f.name].frame,
                    np.array([f.position[0], f.position[1], 0.0]),
                    spatial.rpy_to_matrix(np.array([0.0, 0.0, math.radians(f.yaw_deg)])),
                    weight=100.0,
                )
            )
        self.anchor = self.feet[0]
        centres = []
        for ft in self.feet:
            assert ft.position is not None and ft.rotation is not None
            c = np.asarray(robot.soles[ft.label].corners, dtype=np.float64).mean(axis=0)
            centres.append(ft.position + ft.rotation @ c)
        self.feet_centre = np.mean(centres, axis=0)[:2]
        chains: set[str] = set()
        for ft in self.feet:
            chains.update(_ancestor_joints(self.model, ft.frame))
        chains.update(_ancestor_joints(self.model, self.hand_frame))
        chains.update(task.impact.joints)
        self.free_default = [n for n in self.names if n in chains]
        legs = {j for f in self.feet for j in _ancestor_joints(self.model, f.frame)}
        self.leg_mask = np.array([n in legs for n in self.names])
        self.q_half = np.asarray(robot.half_sitting(), dtype=np.float64)
        self.dt = 1.0 / task.rate_hz

    def base_for(self, q: np.ndarray) -> np.ndarray:
        a = self.anchor
        return ikm.place_base(self.robot, q, a.frame, pin.SE3(a.rotation, a.position))


def _solve_posture(
    ctx: _Context,
    posture: Posture,
    q_init: np.ndarray,
    base_init: np.ndarray,
    q_ref: np.ndarray,
    *,
    bounds: dict[str, tuple[float, float]] | None = None,
    raise_on_failure: bool = True,
    free: Sequence[str] | None = None,
) -> ikm.IkResult:
    task = ctx.task
    locked = dict(posture.joints_deg)
    q0 = ikm.locked_values(ctx.robot, q_init, locked)
    ref = ikm.locked_values(ctx.robot, q_ref, locked)
    targets = list(ctx.feet)
    if posture.hand is not None:
        targets.append(ikm.FrameTarget("hand", ctx.hand_frame, _position(posture.hand), _rotation(posture.hand)))
    if posture.tool is not None:
        if ctx.tool_frame is None:
            raise DesignError(f"posture '{posture.name}' has a tool target but the task has no tool (key 'tool')")
        targets.append(ikm.FrameTarget("tool", ctx.tool_frame, _position(posture.tool), _rotation(posture.tool)))
    if posture.waist is not None:
        targets.append(
            ikm.FrameTarget("waist", ctx.robot.base_link, _position(posture.waist), _rotation(posture.waist))
        )
    free = [n for n in (ctx.free_default if free is None else free) if n not in locked]
    o = task.ik
    pw = np.full(len(ctx.names), o.posture_weight)
    pw[ctx.leg_mask] *= LEG_POSTURE_FACTOR
    return ikm.solve_ik(
        ctx.robot,
        targets,
        q_init=q0,
        base_init=base_init,
        free_joints=free,
        q_ref=ref,
        com_xy=ctx.feet_centre if o.com_weight > 0 else None,
        com_weight=o.com_weight,
        posture_weight=pw,
        position_tolerance_m=o.position_tolerance_m,
        orientation_tolerance_deg=o.orientation_tolerance_deg,
        max_iterations=o.max_iterations,
        damping=o.damping,
        name=posture.name,
        bounds=bounds,
        raise_on_failure=raise_on_failure,
    )


def _frame_jacobian(ctx: _Context, q: np.ndarray, base: np.ndarray, frame: str) -> tuple[np.ndarray, pin.SE3]:
    """(6, nv) LOCAL_WORLD_ALIGNED Jacobian and world placement of ``frame``."""
    data = ctx.model.createData()
    qp = ctx.ix.to_pin(q, base)
    pin.computeJointJacobians(ctx.model, data, qp)
    pin.updateFramePlacements(ctx.model, data)
    fid = ikm.frame_id(ctx.model, frame)
    jac = pin.getFrameJacobian(ctx.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return jac, data.oMf[fid]


def impact_velocity(
    ctx: _Context, q: np.ndarray, base: np.ndarray, joints: Sequence[str], frame: str, twist: np.ndarray
) -> tuple[np.ndarray, float]:
    """Joint velocities q̇f = J⁻¹ twist of ``joints`` (J: 6 × len(joints), ``frame`` at posture q).

    With 6 joints this is the paper's J⁻¹; with more the minimum-norm solution, with fewer the least
    squares one. Returns q̇f and the twist residual norm.
    """
    jac, _ = _frame_jacobian(ctx, q, base, frame)
    cols = ctx.ix.iv[[ctx.ix.index(j) for j in joints]]
    ja = jac[:, cols]
    if ja.shape[1] == 6:
        cond = np.linalg.cond(ja)
        if not np.isfinite(cond) or cond > 1e8:
            raise DesignError(
                f"the {frame} Jacobian of {', '.join(joints)} is singular at the impact posture "
                f"(condition number {cond:.3g}): move the impact posture away from full extension or "
                "aligned joint axes"
            )
        dq = np.linalg.solve(ja, twist)
    else:
        dq = np.linalg.lstsq(ja, twist, rcond=None)[0]
    return dq, float(np.linalg.norm(ja @ dq - twist))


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


def _hold_feet(ctx: _Context, q: np.ndarray, iterations: int = 6) -> tuple[np.ndarray, np.ndarray, float]:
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
        leg = [ix.index(j) for j in _ancestor_joints(ctx.model, f.frame)]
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
    ctx: _Context, t_s: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, base: np.ndarray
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


def _support_polygon(ctx: _Context) -> np.ndarray:
    """Convex hull (k, 2) of both soles (fixed for the whole motion)."""
    from scipy.spatial import ConvexHull

    pts = []
    for f in ctx.feet:
        assert f.position is not None and f.rotation is not None
        c = np.asarray(ctx.robot.soles[f.label].corners, dtype=np.float64)
        pts.append((f.position + c @ f.rotation.T)[:, :2])
    p = np.vstack(pts)
    hull = ConvexHull(p)
    return p[hull.vertices]


_PAIR_CACHE: dict[str, list[tuple[int, int]]] = {}
COLLISION_SAMPLES = 300
"""Random postures used to find the pairs of collision shapes that overlap in normal motion."""


def _filtered_pairs(ctx: _Context, geom: pin.GeometryModel, key: str) -> pin.GeometryModel:
    """The geometry model with the pairs worth checking: every pair except those on the same or
    adjacent joints, those touching in half-sitting, and those touching in at least 5 % of random
    postures within the limits (primitive shapes overlapping around a joint; MoveIt's "default
    collision matrix" rule). The pair list is cached per model."""
    model = ctx.model
    if key not in _PAIR_CACHE:
        geom.addAllCollisionPairs()
        data = model.createData()
        gdata = pin.GeometryData(geom)
        npairs = len(geom.collisionPairs)
        counts = np.zeros(npairs)
        rng = np.random.default_rng(0)
        lo, hi = np.maximum(ctx.ix.lower, -np.pi), np.minimum(ctx.ix.upper, np.pi)  # unbounded joints: one turn
        samples = [ctx.q_half] + [rng.uniform(lo, hi) for _ in range(COLLISION_SAMPLES)]
        touching_half = np.zeros(npairs, dtype=bool)
        for s_i, qs in enumerate(samples):
            qp = ctx.ix.to_pin(qs, np.array([0, 0, 0.7, 0, 0, 0, 1.0]))
            pin.computeCollisions(model, data, geom, gdata, qp, False)
            hit = np.array([gdata.collisionResults[k].isCollision() for k in range(npairs)])
            if s_i == 0:
                touching_half = hit
            else:
                counts += hit
        pairs = []
        for k, cp in enumerate(geom.collisionPairs):
            j1 = int(geom.geometryObjects[cp.first].parentJoint)
            j2 = int(geom.geometryObjects[cp.second].parentJoint)
            adjacent = j1 == j2 or model.parents[j1] == j2 or model.parents[j2] == j1
            if adjacent or touching_half[k] or counts[k] >= 0.05 * COLLISION_SAMPLES:
                continue
            pairs.append((int(cp.first), int(cp.second)))
        _PAIR_CACHE[key] = pairs
        geom.removeAllCollisionPairs()
    for a, b in _PAIR_CACHE[key]:
        geom.addCollisionPair(pin.CollisionPair(a, b))
    return geom


def _self_collisions(ctx: _Context, q: np.ndarray, base: np.ndarray, t_s: np.ndarray, stride: int) -> list[Violation]:
    """Self-collisions between link collision shapes (pairs touching in half-sitting and parent/child
    pairs excluded), checked every ``stride`` samples."""
    urdf = getattr(ctx.robot, "urdf_path", None)
    if urdf is None:
        return []
    try:
        geom = pin.buildGeomFromUrdf(ctx.model, str(urdf), pin.GeometryType.COLLISION)
    except ValueError as exc:  # Pinocchio (coal) cannot load a collision shape: say so, never skip the check
        lines = str(exc).splitlines() or ["no reason given"]
        why = next((ln.removeprefix("message: ") for ln in lines if ln.startswith("message: ")), lines[0])
        raise DesignError(
            f"self-collision check: the robot's collision shapes cannot be loaded ({why}); fix the model's "
            f"<collision> elements, or turn the check off with self_collision = false under [checks]: {urdf}"
        ) from exc
    if geom.ngeoms == 0:
        return []
    geom = _filtered_pairs(ctx, geom, str(urdf))
    model = ctx.model
    # a pair whose relative pose never changes (no joint between its two links moves) has the same
    # status all along: check it once, the others every `stride` samples
    moving = {int(model.getJointId(n)) for j, n in enumerate(ctx.names) if np.ptp(q[:, j]) > 1e-9}

    def chain(j: int) -> set[int]:
        out = set()
        while j > 0:
            out.add(j)
            j = model.parents[j]
        return out

    static: list[Any] = []  # pinocchio CollisionPair objects
    dynamic: list[Any] = []
    for cp in geom.collisionPairs:
        j1 = int(geom.geometryObjects[cp.first].parentJoint)
        j2 = int(geom.geometryObjects[cp.second].parentJoint)
        (dynamic if (chain(j1) ^ chain(j2)) & moving else static).append(cp)
    data = model.createData()
    hits: dict[str, tuple[float, int]] = {}
    for pairs, rows in ((static, range(0, len(t_s), len(t_s))), (dynamic, range(0, len(t_s), stride))):
        if not pairs:
            continue
        geom.removeAllCollisionPairs()
        for cp in pairs:
            geom.addCollisionPair(cp)
        gdata = pin.GeometryData(geom)
        for i in rows:
            qp = ctx.ix.to_pin(q[i], base[i])
            if not pin.computeCollisions(model, data, geom, gdata, qp, False):
                continue
            for k, cp in enumerate(geom.collisionPairs):
                if gdata.collisionResults[k].isCollision():
                    key = f"{geom.geometryObjects[cp.first].name} / {geom.geometryObjects[cp.second].name}"
                    t0, cnt = hits.get(key, (float(t_s[i]), 0))
                    # a static pair in contact is in contact for the whole motion
                    hits[key] = (t0, cnt + (len(range(0, len(t_s), stride)) if pairs is static else 1))
    return [
        Violation(
            "collision",
            k,
            t0,
            float(cnt * stride) / ctx.task.rate_hz,
            0.0,
            f"self-collision {k} from t = {t0:.3f} s (about {cnt * stride / ctx.task.rate_hz:.3f} s in contact)",
        )
        for k, (t0, cnt) in hits.items()
    ]


# --- the designer ----------------------------------------------------------------------------------


def design(task: Task, *, robot: Any = None, adjust_start: bool | None = None) -> Design:
    """Design the impact motion of ``task``.

    Args:
        task: the task (``impactlog.design.task.load_task``).
        robot: a RobotModel; default: the task's robot.
        adjust_start: move the impact limb's start angles into their feasible bands when the requested
            start posture makes the profile infeasible (default: the task's ``impact.adjust_start``).

    Raises:
        DesignError: an unreachable posture (residual, limiting joints, target), an infeasible profile
            (per joint, with the numbers and what to change).
        ModelError: unknown joints, frames, soles or tools.
    """
    robot = robot if robot is not None else task_robot(task)
    ctx = _Context(task, robot)
    imp = task.impact
    adjust = task.impact.adjust_start if adjust_start is None else adjust_start
    notes: list[str] = []
    k_tf = imp.duration_s * task.rate_hz
    if abs(k_tf - round(k_tf)) > 1e-6:
        raise DesignError(
            f"impact.duration_s = {imp.duration_s:g} s must be a multiple of the sample period "
            f"{1.0 / task.rate_hz:g} s (rate_hz = {task.rate_hz:g}), so that the impact falls on a sample"
        )
    # --- key postures
    hs_base = ctx.base_for(ctx.q_half)
    hs = _solve_posture(ctx, Posture(HALF_SITTING, joints_deg=()), ctx.q_half, hs_base, ctx.q_half)
    postures: dict[str, ikm.IkResult] = {HALF_SITTING: hs}

    def solved(name: str, init: ikm.IkResult | None = None) -> ikm.IkResult:
        if name not in postures:
            p = task.posture(name)
            start = init or hs
            postures[name] = _solve_posture(ctx, p, start.q, start.base, start.q)
        return postures[name]

    p_start = solved(imp.start)
    p_target = solved(imp.target, init=p_start)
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
    if any(not r.feasible for r in report):
        if not adjust:
            msgs = [r.message for r in report if not r.feasible]
            raise DesignError(
                f"task '{task.name}': impact profile infeasible for {len(msgs)} joint(s) (tf = {tf:g} s):\n  "
                + "\n  ".join(msgs)
                + "\n  (or set impact.adjust_start = true to move the start posture into the feasible bands)"
            )
        bands = feasible_bands(p_target.q[jidx], dqf, tf, ctx.ix.lower[jidx], ctx.ix.upper[jidx], imp.joints)
        q0 = p_start.q.copy()
        for n, (lo, hi) in bands.items():
            j = ctx.ix.index(n)
            q0[j] = min(max(q0[j], lo), hi)
        requested = p_start
        # the body keeps the posture solved for the requested targets; the limb gets as close as its
        # bands allow (re-solving the whole body bends the waist far over to chase the hand target)
        p_start = _solve_posture(
            ctx,
            task.posture(imp.start),
            q0,
            p_start.base,
            p_start.q,
            bounds=bands,
            raise_on_failure=False,
            free=list(imp.joints),
        )
        postures[imp.start] = p_start
        moved = [
            f"{n} {math.degrees(requested.q[ctx.ix.index(n)]):+.1f} -> "
            f"{math.degrees(p_start.q[ctx.ix.index(n)]):+.1f} deg"
            for n in imp.joints
            if abs(requested.q[ctx.ix.index(n)] - p_start.q[ctx.ix.index(n)]) > 1e-4
        ]
        hand = [r for r in p_start.residuals if r.label not in ctx.robot.soles]
        worst = max((r.position_error_m for r in hand), default=0.0)
        worst_o = max((r.orientation_error_deg for r in hand), default=0.0)
        notes.append(
            f"start posture '{imp.start}' re-solved with the impact joints inside their feasible bands "
            f"({'; '.join(moved)}): it is now {worst * 1000:.1f} mm and {worst_o:.1f} deg from its targets"
        )
    prof = impact_profile(p_start.q[jidx], p_target.q[jidx], dqf, tf, names=imp.joints)
    # --- timeline (segment durations on the sample grid)
    dt = ctx.dt

    def snap(x: float, what: str) -> float:
        k = round(x / dt)
        if abs(k * dt - x) > 1e-9:
            notes.append(f"{what} {x:g} s snapped to {k * dt:g} s (the {task.rate_hz:g} Hz grid)")
        return k * dt

    ap = task.approach
    p_app = solved(ap.start)
    t_app = snap(ap.duration_s, "approach.duration_s")
    t_hold = snap(ap.hold_s, "approach.hold_s")
    t_imp = t_app + t_hold
    tf_s = round(tf / dt) * dt
    sb = task.swing_back
    p_end = postures[sb.target] if sb.target in postures else solved(sb.target, init=p_target)
    t_sb = snap(sb.duration_s, "swing_back.duration_s")
    t_end_hold = snap(sb.hold_s, "swing_back.hold_s")
    t_impact = t_imp + tf_s
    total = t_impact + t_sb + t_end_hold
    nsamp = round(total / dt) + 1
    k = np.arange(nsamp)
    t_ns = (k * round(names.NS_PER_S / task.rate_hz)).astype(np.int64)
    if abs(names.NS_PER_S / task.rate_hz - round(names.NS_PER_S / task.rate_hz)) > 0:
        t_ns = np.round(k * (names.NS_PER_S / task.rate_hz)).astype(np.int64)
    t = k * dt
    nj = len(ctx.names)
    q = np.empty((nsamp, nj))
    dq = np.zeros((nsamp, nj))
    ddq = np.zeros((nsamp, nj))
    eps = 0.5 * dt

    def seg(mask: np.ndarray, qq: np.ndarray, vv: np.ndarray, aa: np.ndarray) -> None:
        q[mask], dq[mask], ddq[mask] = qq, vv, aa

    # approach
    m = t < t_app - eps
    if t_app > 0:
        seg(m, *quintic(p_app.q, p_start.q, t_app).evaluate(t[m]))
    m = (t >= t_app - eps) & (t < t_imp - eps)
    q[m] = p_start.q
    # impact
    m = (t >= t_imp - eps) & (t <= t_impact + eps)
    tt = t[m] - t_imp
    q_b, v_b, a_b = quintic(p_start.q, p_target.q, tf_s).evaluate(tt)
    q_a, v_a, a_a = prof.evaluate(tt)
    q_b[:, jidx], v_b[:, jidx], a_b[:, jidx] = q_a, v_a, a_a
    seg(m, q_b, v_b, a_b)
    # swing-back
    dq0 = np.zeros(nj)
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
    m = (t > t_impact + eps) & (t < t_impact + t_sb - eps)
    seg(m, *quintic(p_target.q, p_end.q, t_sb, dq0=dq0).evaluate(t[m] - t_impact))
    m = t >= t_impact + t_sb - eps
    q[m] = p_end.q
    i_imp = int(round(t_impact / dt))
    # --- feet fixed at every sample
    q_fix, base, drift = _hold_feet(ctx, q)
    if drift > 1e-9:
        legs = sorted({ctx.ix.index(j) for f in ctx.feet[1:] for j in _ancestor_joints(ctx.model, f.frame)})
        # the correction is small and smooth: differentiate it alone, keep the analytic profile's part
        corr = q_fix[:, legs] - q[:, legs]
        dcorr = _gradient(corr, t, i_imp)
        dq[:, legs] += dcorr
        ddq[:, legs] += _gradient(dcorr, t, i_imp)
        notes.append(f"left sole held by correcting its leg: largest interpolation drift {drift * 1000:.3f} mm")
    q = q_fix
    dyn = _dynamics(ctx, t, q, dq, ddq, base)
    hull = _support_polygon(ctx)
    margin = np.asarray(zmp_margin(dyn["zmp"][:, :2], hull))
    # --- impact numbers
    tool_v = dyn["tool_v"][i_imp] if ctx.tool_frame else _frame_twist(ctx, q[i_imp], dq[i_imp], base[i_imp])
    vdir = np.asarray(imp.linear_velocity_mps, dtype=float)
    if ctx.tool_frame is not None and imp.velocity_frame == "hand":
        # the direction that matters is the tool's designed velocity v + ω × r
        _, m_hand = _frame_jacobian(ctx, p_target.q, p_target.base, ctx.hand_frame)
        _, m_tool = _frame_jacobian(ctx, p_target.q, p_target.base, ctx.tool_frame)
        vdir = vdir + np.cross(np.asarray(imp.angular_velocity_rad_s), m_tool.translation - m_hand.translation)
    nrm = float(np.linalg.norm(vdir))
    speed = float(tool_v[:3] @ vdir / nrm) if nrm > 0 else float(np.linalg.norm(tool_v[:3]))
    tpos_err = 0.0
    tgt = task.posture(imp.target)
    if tgt.tool is not None and tgt.tool.position is not None and ctx.tool_frame:
        tpos_err = float(np.linalg.norm(dyn["tool"][i_imp, :3] - np.asarray(tgt.tool.position)))
    elif tgt.hand is not None and tgt.hand.position is not None:
        _, mh = _frame_jacobian(ctx, q[i_imp], base[i_imp], ctx.hand_frame)
        tpos_err = float(np.linalg.norm(mh.translation - np.asarray(tgt.hand.position)))
    # --- checks
    ck = task.checks
    vlim = np.asarray(robot.velocity_limit, dtype=float) * ck.velocity_scale
    violations: list[Violation] = []
    joints_rep = []
    ti_full = np.full(nj, np.nan)
    ti_full[jidx] = prof.t_rise_s
    dqf_full = np.zeros(nj)
    dqf_full[jidx] = prof.dq_final
    for j, name in enumerate(ctx.names):
        av = np.abs(dq[:, j])
        aa = np.abs(ddq[:, j])
        joints_rep.append(
            JointReport(
                name,
                float(dqf_full[j]),
                None if np.isnan(ti_full[j]) else float(ti_full[j]),
                float(av.max()),
                float(vlim[j]),
                float(aa.max()),
                ck.acceleration_limit_rad_s2,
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
        over = np.flatnonzero(av > vlim[j] + 1e-9)
        if over.size:
            i = int(over[0])
            violations.append(
                Violation(
                    "velocity",
                    name,
                    float(t[i]),
                    float(av.max()),
                    float(vlim[j]),
                    f"{name} velocity {av.max():.3f} rad/s exceeds its limit {vlim[j]:.3f} rad/s by "
                    f"{av.max() - vlim[j]:.3f} rad/s, from t = {t[i]:.3f} s (peak at t = {t[int(av.argmax())]:.3f} s)",
                )
            )
        over = np.flatnonzero(aa > ck.acceleration_limit_rad_s2 + 1e-9)
        if over.size:
            i = int(over[0])
            violations.append(
                Violation(
                    "acceleration",
                    name,
                    float(t[i]),
                    float(aa.max()),
                    ck.acceleration_limit_rad_s2,
                    f"{name} acceleration {aa.max():.2f} rad/s^2 exceeds {ck.acceleration_limit_rad_s2:g} rad/s^2 "
                    f"from t = {t[i]:.3f} s (peak at t = {t[int(aa.argmax())]:.3f} s)",
                )
            )
    imin = int(margin.argmin())
    if margin[imin] < ck.min_zmp_margin_m:
        i = int(np.flatnonzero(margin < ck.min_zmp_margin_m)[0])
        violations.append(
            Violation(
                "zmp",
                "zmp",
                float(t[i]),
                float(margin[imin]),
                ck.min_zmp_margin_m,
                f"ZMP margin {margin[imin] * 1000:.1f} mm at t = {t[imin]:.3f} s is below the required "
                f"{ck.min_zmp_margin_m * 1000:.1f} mm (first at t = {t[i]:.3f} s; "
                "negative = outside the support polygon)",
            )
        )
    warnings: list[Violation] = []
    if ck.self_collision:
        hits = _self_collisions(ctx, q, base, t, stride=max(1, round(task.rate_hz / 50)))
        (violations if ck.collision_is_error else warnings).extend(hits)
    # --- the trial
    trial = _trial(ctx, task, t_ns, q, dq, ddq, base, dyn, margin, t_impact, t_imp, p_start, p_target, hull)
    trial.meta.update(
        {
            "impact_time_s": t_impact,
            "impact_start_s": t_imp,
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
        postures=postures,
        impact_time_s=t_impact,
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
    )


def _frame_twist(ctx: _Context, q: np.ndarray, dq: np.ndarray, base: np.ndarray) -> np.ndarray:
    jac, _ = _frame_jacobian(ctx, q, base, ctx.hand_frame)
    return jac[:, ctx.ix.iv] @ dq


def _trial(
    ctx: _Context,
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
    p_start: ikm.IkResult,
    p_target: ikm.IkResult,
    hull: np.ndarray,
) -> Trial:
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
                TOOL_POSE,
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
                TOOL_VELOCITY,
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
            np.array([[0, task.impact.duration_s, 0.0], [1, 0.0, 0.0]]),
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
