"""Whole-body inverse kinematics with the feet fixed: damped least squares with joint limits.

Each iteration stacks the frame tasks (feet, hand, tool, waist: position and/or orientation in the
world), a soft task keeping the CoM's ground projection at the centre of the feet and a soft posture
task, and solves the linearised problem as a bounded least-squares problem (``scipy.optimize.lsq_linear``):
the bounds are the joint limits minus the current angles, intersected with a trust region, so the
limits hold at every step. A second phase drops the soft tasks and polishes the frame tasks to
their tolerance. Kinematics and Jacobians are Pinocchio's (``LOCAL_WORLD_ALIGNED`` frame Jacobians).

Angles are in the robot's canonical joint order (``robot.joint_names``); the base is ``x y z qx qy qz qw``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from impactlog.errors import DesignError, ModelError


def pose_to_se3(pose: Sequence[float] | np.ndarray) -> pin.SE3:
    """SE3 of a pose ``x y z qx qy qz qw``."""
    p = np.asarray(pose, dtype=np.float64)
    return pin.XYZQUATToSE3(p)


def se3_to_pose(m: pin.SE3) -> np.ndarray:
    """Pose ``x y z qx qy qz qw`` of an SE3."""
    return np.asarray(pin.SE3ToXYZQUAT(m), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class FrameTarget:
    """A world target for one model frame.

    Attributes:
        label: what the target is in the task ("rsole", "hand", "tool"...), for messages.
        frame: Pinocchio frame name.
        position: (3,) target position [m] or None.
        rotation: (3, 3) target orientation or None.
        weight: task weight (feet are heavier so that they win when a target is out of reach).
    """

    label: str
    frame: str
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None
    weight: float = 1.0


@dataclass(frozen=True)
class TargetResidual:
    """What is left of one target after the IK.

    Attributes:
        label: target label.
        frame: model frame.
        position_error_m: distance to the target position [m] (0 if no position target).
        orientation_error_deg: angle to the target orientation [deg] (0 if none).
        reached: position [m] the frame reached.
    """

    label: str
    frame: str
    position_error_m: float
    orientation_error_deg: float
    reached: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class IkResult:
    """A whole-body posture.

    Attributes:
        q: (nj,) joint angles [rad], canonical order.
        base: (7,) base pose in the world (x y z qx qy qz qw).
        residuals: one per frame target.
        iterations: Gauss-Newton iterations used.
        converged: every residual within tolerance.
        limiting_joints: joints at (within 1e-3 rad of) a limit, with the limit ("RARM_JOINT3 lower -137.0 deg").
    """

    q: np.ndarray
    base: np.ndarray
    residuals: tuple[TargetResidual, ...]
    iterations: int
    converged: bool
    limiting_joints: tuple[str, ...]

    @property
    def max_position_error_m(self) -> float:
        """Largest position residual [m]."""
        return max((r.position_error_m for r in self.residuals), default=0.0)

    @property
    def max_orientation_error_deg(self) -> float:
        """Largest orientation residual [deg]."""
        return max((r.orientation_error_deg for r in self.residuals), default=0.0)


class _Indexer:
    """Canonical joint order <-> Pinocchio q/v indices of one robot."""

    def __init__(self, robot: Any):
        model = robot.model
        self.model = model
        self.names = tuple(robot.joint_names)
        iq, iv = [], []
        for n in self.names:
            if not model.existJointName(n):
                raise ModelError(f"joint '{n}' of the robot's joint list is not in its Pinocchio model")
            jm = model.joints[model.getJointId(n)]
            iq.append(jm.idx_q)
            iv.append(jm.idx_v)
        self.iq = np.array(iq)
        self.iv = np.array(iv)
        self.lower = np.asarray(robot.lower, dtype=np.float64)
        self.upper = np.asarray(robot.upper, dtype=np.float64)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise ModelError(f"unknown joint '{name}'; the model has: {', '.join(self.names)}") from None

    def to_pin(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        out = pin.neutral(self.model)
        out[:7] = base
        out[self.iq] = q
        return out

    def from_pin(self, qp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        base = qp[:7].copy()
        base[3:] /= np.linalg.norm(base[3:])
        return qp[self.iq].copy(), base


def frame_id(model: pin.Model, name: str) -> int:
    """Pinocchio frame id of ``name``; ModelError listing some frames when unknown."""
    if not model.existFrame(name):
        names = [f.name for f in model.frames]
        raise ModelError(f"unknown frame '{name}'; the model has {len(names)} frames, e.g. {', '.join(names[:40])}")
    return int(model.getFrameId(name))


def place_base(robot: Any, q: np.ndarray, frame: str, target: pin.SE3) -> np.ndarray:
    """Base pose that puts ``frame`` at ``target`` with joint angles ``q`` (canonical order)."""
    ix = _Indexer(robot)
    data = robot.model.createData()
    qp = ix.to_pin(q, np.array([0, 0, 0, 0, 0, 0, 1.0]))
    pin.framesForwardKinematics(robot.model, data, qp)
    m_base_frame = data.oMf[frame_id(robot.model, frame)]
    return se3_to_pose(target * m_base_frame.inverse())


def limiting_joints(robot: Any, q: np.ndarray, tol: float = 1e-3) -> tuple[str, ...]:
    """Joints within ``tol`` [rad] of a position limit, with the limit, e.g. ``RARM_JOINT3 lower -137.0 deg``."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    out = []
    for j, n in enumerate(robot.joint_names):
        if q[j] - lo[j] < tol:
            out.append(f"{n} lower {math.degrees(lo[j]):.1f} deg")
        elif hi[j] - q[j] < tol:
            out.append(f"{n} upper {math.degrees(hi[j]):.1f} deg")
    return tuple(out)


def solve_ik(
    robot: Any,
    targets: Sequence[FrameTarget],
    *,
    q_init: np.ndarray,
    base_init: np.ndarray,
    free_joints: Sequence[str],
    q_ref: np.ndarray | None = None,
    com_xy: np.ndarray | None = None,
    com_weight: float = 10.0,
    com_tolerance_m: float = 1e-3,
    posture_weight: float | np.ndarray = 1e-3,
    position_tolerance_m: float = 1e-4,
    orientation_tolerance_deg: float = 0.05,
    max_iterations: int = 300,
    damping: float = 1e-6,
    max_step: float = 0.2,
    name: str = "posture",
    raise_on_failure: bool = True,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    extra_rows: Callable[[Any, np.ndarray], tuple[list[np.ndarray], list[np.ndarray]]] | None = None,
    give_up_stalled: bool = False,
) -> IkResult:
    """Solve a whole-body posture.

    Args:
        robot: a ``RobotModel`` (``model``, ``joint_names``, ``lower``, ``upper``).
        targets: frame targets (the fixed feet among them).
        q_init: (nj,) initial joint angles [rad]; joints not in ``free_joints`` keep these values.
        base_init: (7,) initial base pose.
        free_joints: joints the IK may move (the base always moves).
        q_ref: (nj,) posture the soft posture task pulls towards (default ``q_init``).
        com_xy: (2,) target of the CoM's ground projection [m] (None: no CoM task); a target like the
            frame targets (static balance), reported as the residual labelled ``com``.
        com_weight: weight of the CoM task.
        com_tolerance_m: accepted CoM residual [m].
        posture_weight: weight of the posture task, one for all joints or (nj,) per joint (heavier on the
            legs keeps the body still while the arm reaches).
        position_tolerance_m: accepted position residual [m].
        orientation_tolerance_deg: accepted orientation residual [deg].
        max_iterations: iteration budget (both phases).
        damping: Levenberg-Marquardt damping.
        max_step: trust region per iteration [rad, m].
        name: posture name for messages.
        extra_rows: more least-squares rows, ``f(data, cols) -> (rows, rhs)`` at every iteration (``data``
            with the forward kinematics and joint Jacobians; ``cols`` the velocity columns solved for):
            the designer's self-collision clearance.
        bounds: joint name -> (lower, upper) [rad] replacing the model's limits for this solve (the
            designer uses it to keep impact joints inside their feasible bands).
        raise_on_failure: raise DesignError when a target is not reached (else return converged=False).
        give_up_stalled: return (not converged) as soon as the polish has stalled far from a target
            (:func:`_stalled`), for a caller that drops an unconverged result.

    Raises:
        DesignError: with the residual of every target, the joints at their limits and the targets.
    """
    model = robot.model
    data = model.createData()
    ix = _Indexer(robot)
    lower, upper = ix.lower.copy(), ix.upper.copy()
    for n, (lo, hi) in (bounds or {}).items():
        j = ix.index(n)
        lower[j], upper[j] = max(lo, lower[j]), min(hi, upper[j])
    free = [ix.index(n) for n in free_joints]
    cols = np.concatenate([np.arange(6), ix.iv[free]])
    lo_j, hi_j = lower[free], upper[free]
    qc = np.clip(np.asarray(q_init, dtype=np.float64), lower, upper)
    qp = ix.to_pin(qc, np.asarray(base_init, dtype=np.float64))
    ref = qc if q_ref is None else np.asarray(q_ref, dtype=np.float64)
    fids = [frame_id(model, t.frame) for t in targets]
    pw = np.broadcast_to(np.asarray(posture_weight, dtype=np.float64), (len(ix.names),))
    tol_r = math.radians(orientation_tolerance_deg)
    it = 0
    phase1 = max(1, max_iterations // 2)

    def residuals() -> tuple[list[float], list[float]]:
        pe, oe = [], []
        for t, fid in zip(targets, fids, strict=True):
            m = data.oMf[fid]
            pe.append(float(np.linalg.norm(t.position - m.translation)) if t.position is not None else 0.0)
            oe.append(float(np.linalg.norm(pin.log3(t.rotation @ m.rotation.T))) if t.rotation is not None else 0.0)
        return pe, oe

    states: list[np.ndarray] = []  # the states after the phase's last iterations (a cycle's)
    states_soft = True
    worst: list[float] = []  # the polish: the largest position residual at each iteration
    while it < max_iterations:
        it += 1
        soft = it <= phase1
        pin.forwardKinematics(model, data, qp)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        rows, rhs = [], []
        for t, fid in zip(targets, fids, strict=True):
            m = data.oMf[fid]
            jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, cols]
            if t.position is not None:
                rows.append(t.weight * jac[:3])
                rhs.append(t.weight * (t.position - m.translation))
            if t.rotation is not None:
                rows.append(t.weight * jac[3:])
                rhs.append(t.weight * pin.log3(t.rotation @ m.rotation.T))
        if extra_rows is not None:
            er, eb = extra_rows(data, cols)
            rows.extend(er)
            rhs.extend(eb)
        pe, oe = residuals()
        com_err = 0.0
        if com_xy is not None and com_weight > 0:
            com = pin.centerOfMass(model, data, qp, False)
            jcom = pin.jacobianCenterOfMass(model, data, qp, False)[:2, cols]
            rows.append(com_weight * jcom)
            rhs.append(com_weight * (np.asarray(com_xy) - com[:2]))
            com_err = float(np.linalg.norm(np.asarray(com_xy) - com[:2]))
        if (
            not soft
            and max(pe, default=0) <= position_tolerance_m * 0.1
            and max(oe, default=0) <= tol_r * 0.1
            and com_err <= com_tolerance_m * 0.1
        ):
            break
        if give_up_stalled and not soft:
            worst.append(max(pe, default=0.0))
            if _stalled(worst, position_tolerance_m):
                break  # far from a target and not getting closer: it will not converge
        if soft and np.any(pw > 0):
            sel = np.zeros((len(free), cols.shape[0]))
            sel[np.arange(len(free)), 6 + np.arange(len(free))] = pw[free]
            rows.append(sel)
            rhs.append(pw[free] * (ref[free] - qp[ix.iq[free]]))
        a = np.vstack(rows + [math.sqrt(damping) * np.eye(cols.shape[0])])
        b = np.concatenate(rhs + [np.zeros(cols.shape[0])])
        qj = qp[ix.iq[free]]
        lb = np.concatenate([np.full(6, -max_step), np.maximum(lo_j - qj, -max_step)])
        ub = np.concatenate([np.full(6, max_step), np.minimum(hi_j - qj, max_step)])
        lb = np.minimum(lb, 0.0)
        ub = np.maximum(ub, 0.0)
        from scipy.optimize import lsq_linear  # 0.75 s to import: only when a posture is solved

        sol = lsq_linear(a, b, bounds=(lb, ub + 1e-300), method="bvls", lsmr_tol=None)
        dv = np.zeros(model.nv)
        dv[cols] = sol.x
        qp = pin.integrate(model, qp, dv)
        qp[ix.iq[free]] = np.clip(qp[ix.iq[free]], lo_j, hi_j)
        step = float(np.linalg.norm(sol.x))
        if soft and step < 1e-7:
            phase1 = it  # the soft problem has converged: polish now
        elif not soft and step < 1e-10:
            break  # the hard targets cannot get closer (a compromise, or reached)
        else:
            # a cycle (the states of one phase only: its convergence tests failed on every state of it):
            # the phase would go round it to the end of its budget; go to where it would end
            if soft != states_soft:
                states.clear()
                states_soft = soft
            end = phase1 if soft else max_iterations
            jump = _cycle(states, qp, end - it)
            if jump is not None:
                qp, it = jump, end
            states.append(qp.copy())
            del states[:-CYCLE_MAX]
    pin.framesForwardKinematics(model, data, qp)
    pe, oe = residuals()
    q, base = ix.from_pin(qp)
    res = [
        TargetResidual(t.label, t.frame, pe[i], math.degrees(oe[i]), _xyz(data.oMf[fids[i]].translation))
        for i, t in enumerate(targets)
    ]
    all_targets = list(targets)
    com_ok = True
    if com_xy is not None and com_weight > 0:
        com = pin.centerOfMass(model, data, qp, False)
        err = float(np.linalg.norm(np.asarray(com_xy) - com[:2]))
        com_ok = err <= com_tolerance_m
        res.append(TargetResidual("com", "centre of mass (ground projection)", err, 0.0, _xyz(com)))
        all_targets.append(FrameTarget("com", "centre of mass (ground projection)", np.r_[com_xy, com[2]]))
    ok = max(pe, default=0) <= position_tolerance_m and max(oe, default=0) <= tol_r and com_ok
    result = IkResult(q, base, tuple(res), it, ok, limiting_joints(robot, q))
    if not ok and raise_on_failure:
        raise DesignError(
            failure_message(name, all_targets, result, position_tolerance_m, orientation_tolerance_deg, com_tolerance_m)
        )
    return result


CYCLE_MAX = 4
"""Longest cycle recognised. A Gauss-Newton step bounded by the trust region or the joint limits can
alternate between two postures for good (the strike posture's soft phase, the polish of a start posture
held in its feasible bands): the phase then ends on the posture its iteration budget would have left it
on, without running the rest of the budget (the iteration is a function of the posture: the clearance
rows' coal queries are history-free)."""
CYCLE_TOL = 1e-12
"""States this close (max abs over q) are the same state of a cycle."""


STALL_ITERATIONS = 10
STALL_FACTOR = 100.0
"""A stalled polish: its largest position residual over ``STALL_FACTOR`` tolerances and moving by less
than one tolerance over ``STALL_ITERATIONS`` iterations (at that pace the target is thousands of
iterations away, the budget is 300)."""


def _stalled(worst: list[float], tol_m: float) -> bool:
    """The polish has stalled far from a target (``worst``: its largest position residual per iteration)."""
    last = worst[-STALL_ITERATIONS:]
    return len(last) == STALL_ITERATIONS and min(last) > STALL_FACTOR * tol_m and max(last) - min(last) < tol_m


def _cycle(states: list[np.ndarray], qp: np.ndarray, left: int) -> np.ndarray | None:
    """The state the soft phase would reach ``left`` iterations from ``qp`` if ``qp`` closes a cycle with
    ``states`` (the states after the previous iterations, the last one last), else None.

    With ``qp`` equal to the state p iterations back the iteration (deterministic in the state) repeats
    the p states from there on: ``left`` iterations more end on ``states[-p + left % p]`` (``qp`` when
    ``left % p == 0``)."""
    for p in range(1, min(CYCLE_MAX, len(states)) + 1):
        if float(np.max(np.abs(qp - states[-p]))) <= CYCLE_TOL:
            r = left % p
            return qp if r == 0 else states[-p + r].copy()
    return None


def _xyz(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _fmt(v: np.ndarray | Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"


def failure_message(
    name: str,
    targets: Sequence[FrameTarget],
    result: IkResult,
    tol_m: float,
    tol_deg: float,
    com_tol_m: float = 1e-3,
) -> str:
    """The IK failure report: every target missed with its residual, and the joints at their limits."""
    parts = []
    for t, r in zip(targets, result.residuals, strict=True):
        if r.position_error_m > (com_tol_m if r.label == "com" else tol_m) or r.orientation_error_deg > tol_deg:
            want = []
            if t.position is not None:
                want.append(f"position {_fmt(t.position)} m")
            if t.rotation is not None:
                want.append(f"rpy {_fmt(np.degrees(pin.rpy.matrixToRpy(t.rotation)))} deg")
            parts.append(
                f"target '{r.label}' (frame {r.frame}) at {' and '.join(want)}: residual {r.position_error_m:.4f} m, "
                f"{r.orientation_error_deg:.2f} deg (reached {_fmt(r.reached)} m)"
            )
    lim = ", ".join(result.limiting_joints) or "none"
    return (
        f"IK failed for posture '{name}' after {result.iterations} iterations "
        f"(tolerance {tol_m:g} m, {tol_deg:g} deg): "
        + "; ".join(parts)
        + f"; joints at their limits: {lim}. The target is probably out of reach: move it closer, move the feet, "
        "or free more joints"
    )


def locked_values(robot: Any, q: np.ndarray, joints_deg: Mapping[str, float]) -> np.ndarray:
    """``q`` with the given joints set to ``joints_deg`` [deg]; ModelError for an unknown joint."""
    ix = _Indexer(robot)
    out = np.asarray(q, dtype=np.float64).copy()
    for n, v in joints_deg.items():
        j = ix.index(n)
        r = math.radians(v)
        if not (ix.lower[j] - 1e-12 <= r <= ix.upper[j] + 1e-12):
            raise DesignError(
                f"joint {n} = {v:g} deg is outside its limits [{math.degrees(ix.lower[j]):.1f}, "
                f"{math.degrees(ix.upper[j]):.1f}] deg"
            )
        out[j] = r
    return out
