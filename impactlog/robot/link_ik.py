"""Joint paths solved so that links follow world poses: what Choreonoid's ``PoseSeqInterpolator`` does
for the IK links of a key-pose sequence (``parsers.choreonoid_pseq``) between its keys.

For each target link, the joints on the path from the base (the floating root) to it (a leg, from the
waist to the ankle) are solved at every sample, base and other joints held, by damped Newton steps on
Pinocchio's frame Jacobian (``LOCAL`` frame, error ``log6(current^-1 target)``), warm-started from the
previous sample's solution (the first sample from the given joints). A path of fewer than 6 joints
gets the least-squares pose; a path of more, the smallest joint step. Joint limits are not imposed
(Choreonoid's IK does not either); the result reports the largest residual per link.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from impactlog.errors import ModelError

if TYPE_CHECKING:
    from impactlog.robot.model import RobotModel

TOL = 1e-10
"""Stop a sample's Newton steps below this pose error (m and rad, ``log6`` norm)."""
MAX_STEPS = 30
DAMPING = 1e-10


@dataclass(frozen=True)
class LinkIk:
    """Joints solved for link targets (:func:`solve_links`).

    Attributes:
        q: (n, nj) joint angles, the paths' joints solved, the others as given.
        residual: link name -> (n,) pose error after the solve (``log6`` norm: m and rad).
        joints: link name -> the joints of its path (robot names).
    """

    q: np.ndarray
    residual: dict[str, np.ndarray]
    joints: dict[str, tuple[str, ...]]


def path_joints(robot: RobotModel, link: str) -> tuple[str, ...]:
    """The robot's joints from the floating base to ``link`` (root first).

    Raises:
        ModelError: unknown link (the frame lookup lists the model's).
    """
    model = robot.model
    jid = model.frames[robot.frame_id(link)].parentJoint
    chain = []
    while jid > 1:  # 0: the universe, 1: the floating base
        chain.append(model.names[jid])
        jid = model.parents[jid]
    known = set(robot.joint_names)
    return tuple(n for n in reversed(chain) if n in known)


def solve_links(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray,
    targets: Mapping[str, np.ndarray],
    *,
    tol: float = TOL,
    max_steps: int = MAX_STEPS,
) -> LinkIk:
    """Joint angles that put each link of ``targets`` at its world pose, sample by sample.

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad], canonical order (the other joints, and the first guess).
        base: (n, 7) base poses ``x y z qx qy qz qw``.
        targets: link (frame) name -> (n, 7) world poses ``x y z qx qy qz qw``.
        tol: pose error at which a sample's steps stop.
        max_steps: Newton steps per sample and link.

    Raises:
        ModelError: shapes that do not match, or a link the model does not have.
    """
    # pinocchio (~0.3 s): as in RobotModel, not at import
    import pinocchio as pin

    q = np.array(q, dtype=np.float64)
    base = np.asarray(base, dtype=np.float64)
    n = len(q)
    if q.ndim != 2 or q.shape[1] != robot.nj or base.shape != (n, 7):
        raise ModelError(f"link IK: expected q (n, {robot.nj}) and base (n, 7), found {q.shape} and {base.shape}")
    model = robot.model
    data = model.createData()
    residual: dict[str, np.ndarray] = {}
    joints: dict[str, tuple[str, ...]] = {}
    for link, poses in targets.items():
        poses = np.asarray(poses, dtype=np.float64)
        if poses.shape != (n, 7):
            raise ModelError(f"link IK: target of {link!r} has shape {poses.shape}, expected ({n}, 7)")
        fid = robot.frame_id(link)
        names = path_joints(robot, link)
        joints[link] = names
        idx = robot.joint_index(list(names))
        cols = robot._vidx[idx]
        qcols = robot._qidx[idx]
        continuous = bool(robot._continuous[idx].any())  # (cos, sin) pairs: the configuration rebuilt
        res = np.zeros(n)
        cur = q[0, idx].copy()
        for i in range(n):
            target = pin.XYZQUATToSE3(poses[i])
            row = q[i].copy()
            cfg = robot.configuration(row, base[i])
            err = np.zeros(6)
            for _ in range(max_steps):
                row[idx] = cur
                if continuous:
                    cfg = robot.configuration(row, base[i])
                else:
                    cfg[qcols] = cur
                pin.computeJointJacobians(model, data, cfg)  # the forward kinematics with them
                err = pin.log6(pin.updateFramePlacement(model, data, fid).actInv(target)).vector
                if np.linalg.norm(err) < tol:
                    break
                jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, cols]
                jtj = jac.T @ jac + DAMPING * np.eye(len(cols))
                cur = cur + np.linalg.solve(jtj, jac.T @ err)
            row[idx] = cur
            q[i] = row
            res[i] = float(np.linalg.norm(err))
        residual[link] = res
    return LinkIk(q, residual, joints)
