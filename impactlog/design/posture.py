"""Posture solving of a task: the robot, frames and foot targets of one task, and its key postures by IK.

:class:`TaskContext` holds what every step of :func:`impactlog.design.motion.design` needs to know of the
task and the robot (joint indexer, tool and hand frames, the feet as IK targets, the anchor sole);
:func:`solve_posture` solves one posture with the feet fixed; :class:`KeyPostures` solves each named
posture once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from impactlog import spatial
from impactlog.design.ik import FrameTarget, IkResult, _Indexer, frame_id, locked_values, place_base, solve_ik
from impactlog.design.task import HALF_SITTING, Posture, Target, Task
from impactlog.errors import DesignError, ModelError

LEG_POSTURE_FACTOR = 10.0  # the posture task holds the legs this much harder than the other joints


def ancestor_joints(model: pin.Model, frame: str) -> list[str]:
    """Names of the actuated joints between the base and ``frame``."""
    jid = model.frames[frame_id(model, frame)].parentJoint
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


class TaskContext:
    """Robot, frames and foot targets of one task."""

    def __init__(self, task: Task, robot: Any):
        self.task, self.robot = task, robot
        self.model: pin.Model = robot.model
        self.names: tuple[str, ...] = tuple(robot.joint_names)
        self.ix = _Indexer(robot)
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
        frame_id(self.model, self.hand_frame)
        self.feet: list[FrameTarget] = []
        for f in task.feet:
            if f.name not in robot.soles:
                raise ModelError(
                    f"task '{task.name}': unknown sole '{f.name}'; the robot has: {', '.join(robot.soles)}"
                )
            self.feet.append(
                FrameTarget(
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
            chains.update(ancestor_joints(self.model, ft.frame))
        chains.update(ancestor_joints(self.model, self.hand_frame))
        chains.update(task.impact.joints)
        self.free_default = [n for n in self.names if n in chains]
        legs = {j for f in self.feet for j in ancestor_joints(self.model, f.frame)}
        self.leg_mask = np.array([n in legs for n in self.names])
        self.q_half = np.asarray(robot.half_sitting(), dtype=np.float64)
        self.dt = 1.0 / task.rate_hz
        self.collision: Any = None  # the task's SelfCollision (impactlog.design.collision), set by design()
        self._collision_by_free: dict[tuple[str, ...], Any] = {}

    def collision_for(self, free: Sequence[str]) -> Any:
        """The self-collision check on the pairs ``free`` joints move (None without a check)."""
        if self.collision is None:
            return None
        key = tuple(sorted(free))
        if key not in self._collision_by_free:
            self._collision_by_free[key] = self.collision.moved_by(list(key))
        return self._collision_by_free[key]

    def base_for(self, q: np.ndarray) -> np.ndarray:
        a = self.anchor
        return place_base(self.robot, q, a.frame, pin.SE3(a.rotation, a.position))


def solve_posture(
    ctx: TaskContext,
    posture: Posture,
    q_init: np.ndarray,
    base_init: np.ndarray,
    q_ref: np.ndarray,
    *,
    bounds: dict[str, tuple[float, float]] | None = None,
    raise_on_failure: bool = True,
    free: Sequence[str] | None = None,
) -> IkResult:
    """One posture of the task by IK with the feet fixed: its hand/tool/waist targets, locked joints, the
    legs held to ``q_ref`` harder than the rest (``LEG_POSTURE_FACTOR``), the CoM over the feet.

    Raises:
        DesignError: the IK does not converge (unless ``raise_on_failure`` is False).
    """
    task = ctx.task
    locked = dict(posture.joints_deg)
    q0 = locked_values(ctx.robot, q_init, locked)
    ref = locked_values(ctx.robot, q_ref, locked)
    free = [n for n in (ctx.free_default if free is None else free) if n not in locked]
    o = task.ik
    pw = np.full(len(ctx.names), o.posture_weight)
    pw[ctx.leg_mask] *= LEG_POSTURE_FACTOR
    targets = _targets(ctx, posture)
    sc = ctx.collision_for(free)
    if sc is not None:
        # the IK keeps the clearance: shape pairs closer than it push apart (a soft task beside the targets),
        # through the upper body's joints only (the legs and the base stay with the posture and the CoM)
        target = task.checks.min_clearance_m + IK_CLEARANCE_MARGIN_M
        movable = np.zeros(ctx.model.nv, dtype=bool)
        movable[ctx.ix.iv[~ctx.leg_mask]] = True

        def rows(data: Any, cols: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
            return sc.ik_rows(data, cols, target, IK_CLEARANCE_WEIGHT, movable)

        # (unconverged, it is dropped for the solve without the rows: it may give up once it has stalled)
        res = _solve(ctx, posture, targets, q0, base_init, free, ref, pw, bounds, False, rows, give_up=True)
        if res.converged:
            return res
        # the targets themselves force the links together: solve without, the clearance check names them
    return _solve(ctx, posture, targets, q0, base_init, free, ref, pw, bounds, raise_on_failure, None)


IK_CLEARANCE_MARGIN_M = 0.002
"""The IK pushes shape pairs apart up to the task's clearance plus this [m]."""
IK_CLEARANCE_WEIGHT = 3.0
"""Weight of the clearance rows (the hand and tool targets have 1, the feet 100)."""


def _targets(ctx: TaskContext, posture: Posture) -> list[FrameTarget]:
    targets = list(ctx.feet)
    if posture.hand is not None:
        targets.append(FrameTarget("hand", ctx.hand_frame, _position(posture.hand), _rotation(posture.hand)))
    if posture.tool is not None:
        if ctx.tool_frame is None:
            raise DesignError(f"posture '{posture.name}' has a tool target but the task has no tool (key 'tool')")
        targets.append(FrameTarget("tool", ctx.tool_frame, _position(posture.tool), _rotation(posture.tool)))
    if posture.waist is not None:
        targets.append(FrameTarget("waist", ctx.robot.base_link, _position(posture.waist), _rotation(posture.waist)))
    return targets


def _solve(
    ctx: TaskContext,
    posture: Posture,
    targets: list[FrameTarget],
    q0: np.ndarray,
    base_init: np.ndarray,
    free: list[str],
    ref: np.ndarray,
    pw: np.ndarray,
    bounds: dict[str, tuple[float, float]] | None,
    raise_on_failure: bool,
    extra: Any,
    give_up: bool = False,
) -> IkResult:
    o = ctx.task.ik
    return solve_ik(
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
        extra_rows=extra,
        give_up_stalled=give_up,
    )


def frame_jacobian(ctx: TaskContext, q: np.ndarray, base: np.ndarray, frame: str) -> tuple[np.ndarray, pin.SE3]:
    """(6, nv) LOCAL_WORLD_ALIGNED Jacobian and world placement of ``frame``."""
    data = ctx.model.createData()
    qp = ctx.ix.to_pin(q, base)
    pin.computeJointJacobians(ctx.model, data, qp)
    pin.updateFramePlacements(ctx.model, data)
    fid = frame_id(ctx.model, frame)
    jac = pin.getFrameJacobian(ctx.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return jac, data.oMf[fid]


class KeyPostures:
    """The task's named postures, each solved once (half-sitting first; the others from half-sitting or
    from the posture given as ``init``)."""

    def __init__(self, ctx: TaskContext):
        self.ctx = ctx
        hs_base = ctx.base_for(ctx.q_half)
        self.half = solve_posture(ctx, Posture(HALF_SITTING, joints_deg=()), ctx.q_half, hs_base, ctx.q_half)
        self.solved: dict[str, IkResult] = {HALF_SITTING: self.half}

    def get(self, name: str, init: IkResult | None = None) -> IkResult:
        """Posture ``name``, solved on first use."""
        if name not in self.solved:
            p = self.ctx.task.posture(name)
            start = init or self.half
            self.solved[name] = solve_posture(self.ctx, p, start.q, start.base, start.q)
        return self.solved[name]


def impact_velocity(
    ctx: TaskContext, q: np.ndarray, base: np.ndarray, joints: Sequence[str], frame: str, twist: np.ndarray
) -> tuple[np.ndarray, float]:
    """Joint velocities q̇f = J⁻¹ twist of ``joints`` (J: 6 × len(joints), ``frame`` at posture q).

    With 6 joints this is the paper's J⁻¹; with more the minimum-norm solution, with fewer the least
    squares one. Returns q̇f and the twist residual norm.
    """
    jac, _ = frame_jacobian(ctx, q, base, frame)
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
