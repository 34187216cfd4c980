"""Forward kinematics, frame velocities and Jacobians over whole trials, vectorised with numpy.

Every function takes ``n`` samples at once: joint angles ``q`` (n, nj) in the robot's canonical order
[rad], joint velocities ``dq`` (n, nj) [rad/s], base poses ``base`` (n, 7) = x y z qx qy qz qw in the
world [m], and base twists ``base_twist`` (n, 6) = linear velocity of the base origin and angular
velocity, both in world axes [m/s, rad/s]. A 1-D input is one sample and gives an output without the
sample axis. The recursion runs over the joint tree once per call, over all samples together, in
chunks of :data:`CHUNK` samples (bounded memory); nothing is rebuilt per sample.

Velocities are "world-aligned at the frame origin" (Pinocchio's LOCAL_WORLD_ALIGNED): the linear
velocity of the frame origin and the angular velocity, in world axes, stacked ``[v, w]`` (n, 6).

``base=None`` means the feet-flat assumption: the base pose that keeps the right sole ("rsole", or
``foot=``) flat at its half-sitting place on the floor (:func:`base_from_feet`); its twist then follows
from the joints (the sole does not move).

World frame Σb: x forward, y left, z up, floor at z = 0.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from impactlog.derivatives import differentiate
from impactlog.derivatives import lowpass as lowpass  # public here too (``kinematics.lowpass``), as before
from impactlog.errors import ModelError
from impactlog.robot.model import RobotModel
from impactlog.spatial import (
    as_poses,
    as_samples,
    cross_columns,
    matmul_columns,
    matrix_to_quat,
    matvec_columns,
    matvec_rows,
    quat_to_matrix,
    samples_last,
)

CHUNK = 8192  # samples per vectorised block (measured best: the block's arrays stay in cache)


# --- the recursion ---------------------------------------------------------------------------------
@dataclass
class Motion:
    """World poses (and, when asked, velocities and accelerations) of every joint frame of a block.

    Samples last: ``R[i]`` (3, 3, n), ``p[i]`` (3, n). Index 0 is the floating base, index k+1 the k-th
    joint of ``robot.tree``; entries are None for joints that were not needed. ``v`` and ``a`` are the
    velocity and acceleration of the joint origin, ``w`` and ``dw`` the angular velocity and
    acceleration, all in world axes.
    """

    # list[Any]: an entry is an array, or None for a joint that was not needed (mypy cannot narrow those)
    R: list[Any]
    p: list[Any]
    w: list[Any] = field(default_factory=list)
    v: list[Any] = field(default_factory=list)
    dw: list[Any] = field(default_factory=list)
    a: list[Any] = field(default_factory=list)

    def point(self, i: int, offset: np.ndarray) -> np.ndarray:
        """World position (3, n) of a point fixed at ``offset`` (3,) in joint frame ``i``."""
        return self.p[i] + matvec_columns(self.R[i], offset)


def ancestors(robot: RobotModel, joint: int) -> np.ndarray:
    """Boolean mask (nj_tree+1,) of the base (index 0) and the tree joints from the base to ``joint``."""
    tree = robot.tree
    mask = np.zeros(len(tree.pin_ids) + 1, dtype=bool)
    mask[0] = True
    k = joint
    while k >= 0:
        mask[k + 1] = True
        k = int(tree.parent[k])
    return mask


class ChainArrays(NamedTuple):
    """The joints from the base to a frame, in order, as the compiled loops take them (C / numba loops of
    ``impactlog.contacts`` and ``impactlog.analysis.rotations``), then the frame's placement in its joint."""

    cols: np.ndarray  # (k,) q columns
    rot0: np.ndarray  # (k, 3, 3) fixed rotations
    axes: np.ndarray  # (k, 3) joint axes
    revolute: np.ndarray  # (k,) bool
    trans: np.ndarray  # (k, 3) fixed translations
    aligned: np.ndarray  # (k, 3): axis +-e_i (i, else -1), its sign, rot0 the identity (motion's shortcut)
    place_r: np.ndarray  # (3, 3)
    place_p: np.ndarray  # (3,)


def chain_arrays(robot: RobotModel, frame: str) -> ChainArrays:
    """:class:`ChainArrays` of ``frame`` (the path of :func:`ancestors`, base first)."""
    k, place = robot.frame_placement(frame)
    tree = robot.tree
    path = []
    j = k
    while j >= 0:
        path.append(j)
        j = int(tree.parent[j])
    path.reverse()
    return ChainArrays(
        np.array([int(tree.column[j]) for j in path], dtype=np.int64),
        np.array([tree.rot[j] for j in path], dtype=np.float64).reshape(-1, 3, 3),
        np.array([tree.axis[j] for j in path], dtype=np.float64).reshape(-1, 3),
        np.array([not bool(tree.prismatic[j]) for j in path], dtype=np.bool_),
        np.array([tree.trans[j] for j in path], dtype=np.float64).reshape(-1, 3),
        np.array(
            [(float(tree.aligned[j]), float(tree.sign[j]), float(bool(tree.plain[j]))) for j in path], dtype=np.float64
        ).reshape(-1, 3),
        np.ascontiguousarray(place[:3, :3], dtype=np.float64),
        np.ascontiguousarray(place[:3, 3], dtype=np.float64),
    )


def _rate_order(
    nk: int, n: int, joint_rates: np.ndarray | None, base_rates: np.ndarray | None
) -> tuple[list[Any], list[Any], np.ndarray]:
    """One derivative order of :func:`motion`'s recursion (velocities or accelerations): the per-link
    linear and angular lists with the base's first (``base_rates`` (n, 6) [linear, angular], zero if None)
    and the joint rates, samples last."""
    b = np.zeros((6, n)) if base_rates is None else samples_last(base_rates)
    linear: list[Any] = [None] * (nk + 1)
    angular: list[Any] = [None] * (nk + 1)
    linear[0], angular[0] = b[:3], b[3:]
    return linear, angular, samples_last(np.asarray(joint_rates))


def motion(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray,
    dq: np.ndarray | None = None,
    base_twist: np.ndarray | None = None,
    ddq: np.ndarray | None = None,
    base_acc: np.ndarray | None = None,
    needed: np.ndarray | None = None,
) -> Motion:
    """Recursive forward kinematics (and velocities/accelerations) for one block of samples.

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad], canonical order.
        base: (n, 7) base poses.
        dq: (n, nj) joint velocities [rad/s]; with ``base_twist`` (n, 6) (zeros if None).
        ddq: (n, nj) joint accelerations [rad/s^2]; with ``base_acc`` (n, 6) = linear acceleration of the
            base origin and angular acceleration, world axes (zeros if None). Needs ``dq``.
        needed: mask from :func:`ancestors` (or OR-ed masks) to compute only some joints; None = all.

    Returns:
        a :class:`Motion` (samples last).
    """
    tree = robot.tree
    n = len(q)
    nk = len(tree.pin_ids)
    if needed is None:
        needed = np.ones(nk + 1, dtype=bool)
    R: list[Any] = [None] * (nk + 1)
    p: list[Any] = [None] * (nk + 1)
    R[0] = samples_last(quat_to_matrix(base[:, 3:7]))
    p[0] = samples_last(base[:, :3])
    qt = samples_last(q)
    vel = dq is not None
    acc = vel and ddq is not None
    if vel:
        v, w, dqt = _rate_order(nk, n, dq, base_twist)
    if acc:
        a, dw, ddqt = _rate_order(nk, n, ddq, base_acc)
    for k in range(nk):
        if not needed[k + 1]:
            continue
        par = int(tree.parent[k]) + 1
        rp, pp = R[par], p[par]
        ax = tree.axis[k]
        col = int(tree.column[k])
        th = qt[col]
        rot0 = tree.rot[k]
        u0 = rot0 @ ax  # joint axis in the parent joint frame
        if tree.prismatic[k]:
            R[k + 1] = matmul_columns(rp, rot0)
            rel = matvec_columns(rp, tree.trans[k]) + matvec_columns(rp, u0)[:, :] * th
        elif tree.aligned[k] >= 0:
            # axis = ±e_i in the joint frame: R = (R_parent rot0) Rot(e_i, ±th), column by column
            i = int(tree.aligned[k])
            j, l = (i + 1) % 3, (i + 2) % 3
            a0 = rp if tree.plain[k] else matmul_columns(rp, rot0)
            sn, cs = np.sin(th * tree.sign[k]), np.cos(th)
            rk = np.empty_like(a0)
            rk[:, i] = a0[:, i]
            rk[:, j] = cs * a0[:, j] + sn * a0[:, l]
            rk[:, l] = cs * a0[:, l] - sn * a0[:, j]
            R[k + 1] = rk
            rel = matvec_columns(rp, tree.trans[k])
        else:
            kx = np.array([[0.0, -ax[2], ax[1]], [ax[2], 0.0, -ax[0]], [-ax[1], ax[0], 0.0]])
            b, c = rot0 @ kx, rot0 @ kx @ kx
            # local = rot0 + sin(th) B + (1 - cos(th)) C, then R = R_parent @ local
            local = rot0[:, :, None] + b[:, :, None] * np.sin(th) + c[:, :, None] * (1.0 - np.cos(th))
            R[k + 1] = matmul_columns(rp, local)
            rel = matvec_columns(rp, tree.trans[k])
        p[k + 1] = pp + rel
        if vel:
            u = matvec_columns(rp, u0)  # joint axis in world (3, n)
            qd = dqt[col]
            wp, vp = w[par], v[par]
            if tree.prismatic[k]:
                w[k + 1] = wp
                v[k + 1] = vp + cross_columns(wp, rel) + u * qd
            else:
                w[k + 1] = wp + u * qd
                v[k + 1] = vp + cross_columns(wp, rel)
            if acc:
                qdd = ddqt[col]
                dwp, ap = dw[par], a[par]
                base_a = ap + cross_columns(dwp, rel) + cross_columns(wp, cross_columns(wp, rel))
                wxu = cross_columns(wp, u)
                if tree.prismatic[k]:
                    dw[k + 1] = dwp
                    a[k + 1] = base_a + 2.0 * wxu * qd + u * qdd
                else:
                    dw[k + 1] = dwp + wxu * qd + u * qdd
                    a[k + 1] = base_a
    out = Motion(R, p)
    if vel:
        out.w, out.v = w, v
    if acc:
        out.dw, out.a = dw, a
    return out


def _chunks(n: int, size: int | None = None) -> Iterator[slice]:
    size = CHUNK if size is None else size
    for i in range(0, n, size):
        yield slice(i, min(n, i + size))


def _inputs(
    robot: RobotModel, q: np.ndarray, base: np.ndarray | None, foot: str
) -> tuple[np.ndarray, np.ndarray, bool]:
    q2, single = as_samples(q, robot.nj, "q")
    b2 = base_from_feet(robot, q2, foot=foot) if base is None else as_poses(base, len(q2))
    return q2, b2, single


def _store_pose(out: np.ndarray, sl: slice, m: Motion, k: int, place: np.ndarray) -> None:
    """Write the world pose of a frame (joint k, placement) into out[sl] (n, 4, 4)."""
    r = matmul_columns(m.R[k + 1], place[:3, :3])
    out[sl, :3, :3] = np.moveaxis(r, -1, 0)
    out[sl, :3, 3] = m.point(k + 1, place[:3, 3]).T


# --- public API -----------------------------------------------------------------------------------------
def frame_pose(
    robot: RobotModel, frame: str, q: np.ndarray, base: np.ndarray | None = None, *, foot: str = "rsole"
) -> np.ndarray:
    """World pose (n, 4, 4) of a frame (link, joint, sensor, sole, tool frame).

    Args:
        robot: the model.
        frame: frame name (or a sensor/sole/tool name of the robot).
        q: (n, nj) joint angles [rad].
        base: (n, 7) base poses, or (7,) for all samples, or None for the feet-flat assumption.
        foot: the sole kept flat when ``base`` is None.

    Raises:
        ModelError: unknown frame (lists valid ones), wrong shapes.
    """
    k, place = robot.frame_placement(frame)
    q2, b2, single = _inputs(robot, q, base, foot)
    out = np.empty((len(q2), 4, 4))
    mask = ancestors(robot, k)
    for sl in _chunks(len(q2)):
        _store_pose(out, sl, motion(robot, q2[sl], b2[sl], needed=mask), k, place)
    out[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
    return out[0] if single else out


def link_poses(
    robot: RobotModel, q: np.ndarray, base: np.ndarray | None = None, *, links: Sequence[str] | None = None
) -> dict[str, np.ndarray]:
    """World poses (n, 4, 4) of every URDF link (or of ``links``), from one recursion over the tree."""
    names = list(robot.link_names if links is None else links)
    places = {nm: robot.frame_placement(nm) for nm in names}
    q2, b2, single = _inputs(robot, q, base, "rsole")
    out = {nm: np.empty((len(q2), 4, 4)) for nm in names}
    # only the chains from the base to the asked links (all of them for every link)
    needed = None
    if links is not None:
        needed = np.zeros(len(robot.tree.pin_ids) + 1, dtype=bool)
        needed[0] = True
        for k, _ in places.values():
            needed |= ancestors(robot, k)
    for sl in _chunks(len(q2)):
        m = motion(robot, q2[sl], b2[sl], needed=needed)
        for nm, (k, place) in places.items():
            _store_pose(out[nm], sl, m, k, place)
    for a in out.values():
        a[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
    return {nm: a[0] for nm, a in out.items()} if single else out


def base_from_feet(robot: RobotModel, q: np.ndarray, foot: str = "rsole") -> np.ndarray:
    """Base poses (n, 7) that keep sole ``foot`` at its half-sitting place (flat on z = 0).

    The half-sitting place is where the sole is with the half-sitting joints and
    :meth:`RobotModel.half_sitting_base`.

    Raises:
        ModelError: unknown sole (lists the robot's soles).
    """
    robot.require_soles("the feet-flat base (no base signal)")
    if foot not in robot.soles:
        raise ModelError(
            f"unknown sole {foot!r} for the feet-flat assumption; robot {robot.name} has: "
            f"{', '.join(robot.soles) or 'no soles (pass base explicitly)'}"
        )
    q2, single = as_samples(q, robot.nj, "q")
    frame = robot.soles[foot].frame
    ident = np.zeros((len(q2), 7))
    ident[:, 6] = 1.0
    out = base_keeping_sole(_sole_home(robot, frame), frame_pose(robot, frame, q2, ident))
    return out[0] if single else out


def base_keeping_sole(target: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """Base poses (n, 7) that put a sole at world pose ``target`` (4, 4), given its poses in the base frame
    ``rel`` (n, 4, 4): :func:`base_from_feet`'s last step (the contact base reuses its sole poses)."""
    r_bs, p_bs = rel[:, :3, :3], rel[:, :3, 3]
    r_wb = np.matmul(target[:3, :3], np.transpose(r_bs, (0, 2, 1)))
    p_wb = target[:3, 3] - matvec_rows(r_wb, p_bs)
    return np.concatenate([p_wb, matrix_to_quat(r_wb)], axis=1)


def _sole_home(robot: RobotModel, frame: str) -> np.ndarray:
    cache = robot.__dict__.setdefault("_sole_home_cache", {})
    if frame not in cache:
        cache[frame] = frame_pose(robot, frame, robot.half_sitting()[None], robot.half_sitting_base()[None])[0]
    return cache[frame]


def base_twist_from_feet(
    robot: RobotModel, q: np.ndarray, dq: np.ndarray, base: np.ndarray, foot: str = "rsole"
) -> np.ndarray:
    """Base twists (n, 6) [v, w] (world axes, at the base origin) that keep sole ``foot`` still.

    With the base fixed, the sole moves at (v_s, w_s) (base axes); the world twist of the base that
    cancels it is w_b = -R w_s, v_b = -R v_s - w_b x (R p_s).
    """
    frame = robot.soles[foot].frame
    k, place = robot.frame_placement(frame)
    mask = ancestors(robot, k)
    out = np.empty((len(q), 6))
    ident = np.zeros((len(q), 7))
    ident[:, 6] = 1.0
    for sl in _chunks(len(q)):
        m = motion(robot, q[sl], ident[sl], dq=dq[sl], needed=mask)
        ps = m.point(k + 1, place[:3, 3])
        vs = m.v[k + 1] + cross_columns(m.w[k + 1], ps - m.p[k + 1])
        r_wb = samples_last(quat_to_matrix(base[sl, 3:7]))
        wb = -matvec_columns(r_wb, m.w[k + 1])
        vb = -matvec_columns(r_wb, vs) - cross_columns(wb, matvec_columns(r_wb, ps))
        out[sl, :3], out[sl, 3:] = vb.T, wb.T
    return out


def velocity_inputs(
    robot: RobotModel,
    q2: np.ndarray,
    b2: np.ndarray,
    dq: np.ndarray,
    base: np.ndarray | None,
    base_twist: np.ndarray | None,
    foot: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocities (n, nj) [rad/s] and base twists (n, 6) [v, w] for the samples ``q2``, ``b2``
    (``_inputs``): ``dq`` as given; the base twist as given, else zero when the caller gave ``base``, else
    the feet-flat twist that keeps sole ``foot`` still (:func:`base_twist_from_feet`).

    Raises:
        ModelError: ``dq`` or ``base_twist`` of the wrong shape, or ``dq`` with another number of samples.
    """
    d2, _ = as_samples(dq, robot.nj, "dq")
    if len(d2) != len(q2):
        raise ModelError(f"dq has {len(d2)} samples but q has {len(q2)}")
    if base_twist is not None:
        return d2, as_samples(base_twist, 6, "base_twist")[0]
    if base is None:
        return d2, base_twist_from_feet(robot, q2, d2, b2, foot)
    return d2, np.zeros((len(q2), 6))


def frame_velocity(
    robot: RobotModel,
    frame: str,
    q: np.ndarray,
    dq: np.ndarray,
    base: np.ndarray | None = None,
    base_twist: np.ndarray | None = None,
    *,
    foot: str = "rsole",
) -> np.ndarray:
    """Velocity (n, 6) ``[v, w]`` of a frame, world-aligned at the frame origin [m/s, rad/s].

    Args:
        robot: the model.
        frame: frame name (or sensor/sole/tool name).
        q: (n, nj) joint angles [rad].
        dq: (n, nj) joint velocities [rad/s] (see :func:`differentiate` to get them from ``q``).
        base: (n, 7) base poses or None (feet-flat: the base twist then keeps ``foot`` still).
        base_twist: (n, 6) base twists [v, w] in world axes at the base origin; None = zero
            (when ``base`` is given) or the feet-flat twist (when ``base`` is None).
    """
    k, place = robot.frame_placement(frame)
    q2, b2, single = _inputs(robot, q, base, foot)
    d2, bt = velocity_inputs(robot, q2, b2, dq, base, base_twist, foot)
    mask = ancestors(robot, k)
    out = np.empty((len(q2), 6))
    for sl in _chunks(len(q2)):
        m = motion(robot, q2[sl], b2[sl], dq=d2[sl], base_twist=bt[sl], needed=mask)
        pf = m.point(k + 1, place[:3, 3])
        out[sl, :3] = (m.v[k + 1] + cross_columns(m.w[k + 1], pf - m.p[k + 1])).T
        out[sl, 3:] = m.w[k + 1].T
    return out[0] if single else out


def frame_velocity_from_q(
    robot: RobotModel,
    frame: str,
    t_s: np.ndarray,
    q: np.ndarray,
    base: np.ndarray | None = None,
    *,
    cutoff_hz: float | None = None,
    foot: str = "rsole",
) -> np.ndarray:
    """Frame velocity (n, 6) ``[v, w]`` from joint angles alone (and base poses, if any).

    ``dq`` is :func:`differentiate` of ``q`` over ``t_s`` [s] (second-order central differences, after a
    zero-phase 4th-order Butterworth low-pass at ``cutoff_hz`` when given); the base twist is
    :func:`base_twist_from_poses` of ``base``, or the feet-flat twist when ``base`` is None.
    """
    q2, _ = as_samples(q, robot.nj, "q")
    if cutoff_hz is not None:
        q2 = lowpass(t_s, q2, cutoff_hz)
    dq = differentiate(t_s, q2)
    if base is None:
        return frame_velocity(robot, frame, q2, dq, foot=foot)
    b2, _ = as_samples(base, 7, "base")
    return frame_velocity(robot, frame, q2, dq, b2, base_twist_from_poses(t_s, b2, cutoff_hz=cutoff_hz), foot=foot)


def frame_jacobian(
    robot: RobotModel, frame: str, q: np.ndarray, base: np.ndarray | None = None, *, foot: str = "rsole"
) -> np.ndarray:
    """Jacobian (n, 6, 6 + nj) of a frame's world-aligned velocity ``[v, w]``.

    Columns: the base twist (``[v, w]`` of the base origin, world axes) then the joints in canonical
    order, so ``frame_velocity = J @ concat(base_twist, dq)``. Joint columns of joints that do not move
    the frame are zero. Select an arm's 6x6 block with ``J[:, :, 6 + robot.joint_index(names)]``.
    """
    k, place = robot.frame_placement(frame)
    q2, b2, single = _inputs(robot, q, base, foot)
    tree = robot.tree
    mask = ancestors(robot, k)
    out = np.zeros((len(q2), 6, 6 + robot.nj))
    for sl in _chunks(len(q2)):
        m = motion(robot, q2[sl], b2[sl], needed=mask)
        pf = m.point(k + 1, place[:3, 3])
        d = (pf - m.p[0]).T
        out[sl, 0, 0] = out[sl, 1, 1] = out[sl, 2, 2] = 1.0
        out[sl, 3, 3] = out[sl, 4, 4] = out[sl, 5, 5] = 1.0
        # v = v_b + w_b x d  ->  -[d]x w_b
        out[sl, 0, 4], out[sl, 0, 5] = d[:, 2], -d[:, 1]
        out[sl, 1, 3], out[sl, 1, 5] = -d[:, 2], d[:, 0]
        out[sl, 2, 3], out[sl, 2, 4] = d[:, 1], -d[:, 0]
        for j in np.nonzero(mask[1:])[0]:
            par = int(tree.parent[j]) + 1
            u = matvec_columns(m.R[par], tree.rot[j] @ tree.axis[j])
            col = 6 + int(tree.column[j])
            if tree.prismatic[j]:
                out[sl, :3, col] = u.T
            else:
                out[sl, :3, col] = cross_columns(u, pf - m.p[j + 1]).T
                out[sl, 3:, col] = u.T
    return out[0] if single else out


def base_twist_from_poses(t_s: np.ndarray, base: np.ndarray, *, cutoff_hz: float | None = None) -> np.ndarray:
    """Base twists (n, 6) [v, w] (world axes) by differentiating base poses (n, 7) over ``t_s`` [s].

    ``w`` is the axial vector of ``dR/dt R^T`` (dR/dt by :func:`differentiate`), robust to quaternion
    sign flips.
    """
    r = quat_to_matrix(np.asarray(base, dtype=float)[:, 3:7])
    v = differentiate(t_s, base[:, :3], cutoff_hz=cutoff_hz)
    rd = differentiate(t_s, r.reshape(-1, 9), cutoff_hz=cutoff_hz).reshape(-1, 3, 3)
    s = np.matmul(rd, np.transpose(r, (0, 2, 1)))
    w = 0.5 * np.stack([s[:, 2, 1] - s[:, 1, 2], s[:, 0, 2] - s[:, 2, 0], s[:, 1, 0] - s[:, 0, 1]], axis=1)
    return np.concatenate([v, w], axis=1)
