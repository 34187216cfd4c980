"""Centre of mass, momentum and the multibody ZMP, from the motion (``q``, ``dq``, ``ddq``, the base).

Momentum is ``[P, L]``: linear momentum and angular momentum about the CoM, world axes. The multibody
ZMP follows from the CoM acceleration and the rate of that angular momentum (computed analytically from
dq, ddq by a vectorised recursion equal to Pinocchio's centroidal dynamics, or from differentiated q).
Array conventions: :mod:`impactlog.dynamics`.
"""

from __future__ import annotations

from typing import TypedDict, Unpack

import numpy as np

from impactlog import names
from impactlog.derivatives import differentiate, lowpass
from impactlog.errors import ModelError
from impactlog.kinematics import (
    _chunks,
    _inputs,
    ancestors,
    base_twist_from_feet,
    base_twist_from_poses,
    motion,
    velocity_inputs,
)
from impactlog.robot.model import RobotModel
from impactlog.spatial import (
    as_samples,
    cross_columns,
    matvec_columns,
    transposed_matvec_columns,
)

GRAVITY = names.GRAVITY  # [m/s^2], the one constant (impactlog.names)


def _body_com_world(robot: RobotModel, m) -> list[np.ndarray]:
    """World CoM (3, n) of each body (base first) of a :class:`kinematics.Motion`."""
    tree = robot.tree
    return [m.point(i, tree.lever[i]) for i in range(len(tree.mass))]


def com(robot: RobotModel, q: np.ndarray, base: np.ndarray | None = None, *, foot: str = "rsole") -> np.ndarray:
    """Centre of mass (n, 3) [m] in the world.

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad].
        base: (n, 7) base poses, or None for the feet-flat assumption on ``foot``.
    """
    q2, b2, single = _inputs(robot, q, base, foot)
    tree = robot.tree
    total = tree.mass.sum()
    out = np.zeros((len(q2), 3))
    for sl in _chunks(len(q2)):
        m = motion(robot, q2[sl], b2[sl])
        acc = np.zeros((3, sl.stop - sl.start))
        for i, c in enumerate(_body_com_world(robot, m)):
            if tree.mass[i] > 0:
                acc += tree.mass[i] * c
        out[sl] = (acc / total).T
    return out[0] if single else out


def gcom(robot: RobotModel, q: np.ndarray, base: np.ndarray | None = None, *, foot: str = "rsole") -> np.ndarray:
    """Ground projection of the CoM (n, 3) [m]: CoM x, y and z = 0."""
    c = np.array(com(robot, q, base, foot=foot))
    c[..., 2] = 0.0
    return c


# --- momentum and multibody ZMP -----------------------------------------------------------------
def _inertia_times(r: np.ndarray, inertia: np.ndarray, w: np.ndarray) -> np.ndarray:
    """World inertia times a world vector: R I R^T w, for (3, 3, n) R, (3, 3) I, (3, n) w."""
    local = transposed_matvec_columns(r, w)
    return matvec_columns(r, inertia @ local)


def _centroidal_chunk(robot: RobotModel, m, with_acc: bool) -> dict[str, np.ndarray]:
    """CoM, its velocity/acceleration, momentum and its rate (each (3, n)) for one Motion block."""
    tree = robot.tree
    total = tree.mass.sum()
    n = m.p[0].shape[1]
    mc = np.zeros((3, n))
    p_lin = np.zeros((3, n))
    l_o = np.zeros((3, n))  # sum of I w + m c_i x v_i (about the world origin)
    f_lin = np.zeros((3, n))
    dl_o = np.zeros((3, n))
    for i in range(len(tree.mass)):
        mi = tree.mass[i]
        if mi <= 0:
            continue
        d = matvec_columns(m.R[i], tree.lever[i])
        c = m.p[i] + d
        w = m.w[i]
        vc = m.v[i] + cross_columns(w, d)
        iw = _inertia_times(m.R[i], tree.inertia[i], w)
        mc += mi * c
        p_lin += mi * vc
        l_o += iw + mi * cross_columns(c, vc)
        if with_acc:
            dw = m.dw[i]
            ac = m.a[i] + cross_columns(dw, d) + cross_columns(w, cross_columns(w, d))
            f_lin += mi * ac
            dl_o += _inertia_times(m.R[i], tree.inertia[i], dw) + cross_columns(w, iw) + mi * cross_columns(c, ac)
    c = mc / total
    out = {"com": c, "dcom": p_lin / total, "P": p_lin, "L": l_o - cross_columns(c, p_lin)}
    if with_acc:
        out["ddcom"] = f_lin / total
        out["dL"] = dl_o - cross_columns(c, f_lin)
    return out


def momentum(
    robot: RobotModel,
    q: np.ndarray,
    dq: np.ndarray,
    base: np.ndarray | None = None,
    base_twist: np.ndarray | None = None,
    *,
    foot: str = "rsole",
) -> np.ndarray:
    """Linear momentum [kg m/s] and angular momentum about the CoM [kg m^2/s], world axes: (n, 6).

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad]; dq: (n, nj) joint velocities [rad/s].
        base: (n, 7) base poses or None (feet-flat on ``foot``; the base twist then keeps it still).
        base_twist: (n, 6) [v, w] of the base origin, world axes; None = zero, or feet-flat when
            ``base`` is None.
    """
    q2, b2, single = _inputs(robot, q, base, foot)
    d2, bt = velocity_inputs(robot, q2, b2, dq, base, base_twist, foot)
    out = np.empty((len(q2), 6))
    for sl in _chunks(len(q2)):
        m = motion(robot, q2[sl], b2[sl], dq=d2[sl], base_twist=bt[sl])
        res = _centroidal_chunk(robot, m, with_acc=False)
        out[sl, :3], out[sl, 3:] = res["P"].T, res["L"].T
    return out[0] if single else out


def _base_acc_from_feet(robot, q, dq, ddq, base, bt, foot) -> np.ndarray:
    """Base accelerations (n, 6) [a, dw] (world axes, base origin) that keep sole ``foot`` still.

    Accelerations are affine in the base acceleration: with it zero the sole accelerates at
    (a_s0, dw_s0); the base acceleration alpha = -dw_s0, a_b = -a_s0 - alpha x (p_s - p_b) cancels it.
    """

    k, place = robot.frame_placement(robot.soles[foot].frame)
    mask = ancestors(robot, k)
    m = motion(robot, q, base, dq=dq, base_twist=bt, ddq=ddq, needed=mask)
    r = matvec_columns(m.R[k + 1], place[:3, 3])
    a_s = m.a[k + 1] + cross_columns(m.dw[k + 1], r) + cross_columns(m.w[k + 1], cross_columns(m.w[k + 1], r))
    alpha = -m.dw[k + 1]
    a_b = -a_s - cross_columns(alpha, m.p[k + 1] + r - m.p[0])
    return np.concatenate([a_b, alpha], axis=0).T


def centroidal(
    robot: RobotModel,
    t_s: np.ndarray,
    q: np.ndarray,
    base: np.ndarray | None = None,
    *,
    dq: np.ndarray | None = None,
    ddq: np.ndarray | None = None,
    base_twist: np.ndarray | None = None,
    base_acc: np.ndarray | None = None,
    foot: str = "rsole",
    cutoff_hz: float | None = None,
) -> dict[str, np.ndarray]:
    """CoM ``com`` ``dcom`` ``ddcom`` (n, 3), linear momentum ``P``, angular momentum about the CoM ``L``
    and its rate ``dL`` (n, 3), world axes, over a whole trial.

    Missing derivatives are computed by :func:`derivatives.differentiate` over ``t_s`` [s] (second-order
    central differences, optionally after a zero-phase Butterworth low-pass at ``cutoff_hz``): ``dq``
    from ``q`` (with a cutoff, the filtered ``q`` is used for the positions too); the base twist from
    ``base`` poses, or, when ``base`` is None, analytically from the feet-flat assumption (the sole
    ``foot`` does not move). Without ``ddq`` and ``base_acc``, ``ddcom`` and ``dL`` are the differences
    of the CoM velocity and of ``L``; with them, everything is analytic (a vectorised recursion equal
    to Pinocchio's centroidal dynamics; a missing one of the two is differentiated).
    """

    t = np.asarray(t_s, dtype=float)
    if len(t) != len(np.atleast_2d(q)):
        raise ModelError(f"t_s has {len(t)} samples but q has {len(np.atleast_2d(q))}; expected one time per sample")
    if dq is None and cutoff_hz is not None:
        # filter q once; positions, velocities and accelerations all come from the filtered q
        q = lowpass(t, as_samples(q, robot.nj, "q")[0], cutoff_hz)
    q2, b2, _ = _inputs(robot, q, base, foot)
    numeric = ddq is None and base_acc is None
    if dq is None:
        dq = differentiate(t, q2)
    elif numeric and cutoff_hz is not None:
        dq = lowpass(t, np.asarray(dq, dtype=float).reshape(len(q2), robot.nj), cutoff_hz)
    d2 = np.asarray(dq, dtype=float).reshape(len(q2), robot.nj)
    if numeric:
        # no accelerations given: the momentum-level quantities are differentiated instead of ddq
        # (same second-order differences, half the work of the acceleration recursion)
        if base is not None:
            bt = base_twist_from_poses(t, b2, cutoff_hz=cutoff_hz) if base_twist is None else np.asarray(base_twist)
        else:
            bt = base_twist_from_feet(robot, q2, d2, b2, foot) if base_twist is None else np.asarray(base_twist)
        bt = bt.reshape(-1, 6)
        out = {k: np.empty((len(q2), 3)) for k in ("com", "dcom", "P", "L")}
        for sl in _chunks(len(q2)):
            m = motion(robot, q2[sl], b2[sl], dq=d2[sl], base_twist=bt[sl])
            res = _centroidal_chunk(robot, m, with_acc=False)
            for k in out:
                out[k][sl] = res[k].T
        out["ddcom"] = differentiate(t, out["dcom"])
        out["dL"] = differentiate(t, out["L"])
        return out
    if ddq is None:
        ddq = differentiate(t, d2, cutoff_hz=cutoff_hz)
    dd2 = np.asarray(ddq, dtype=float).reshape(len(q2), robot.nj)
    ba: np.ndarray | None
    if base is not None:
        bt = base_twist_from_poses(t, b2, cutoff_hz=cutoff_hz) if base_twist is None else np.asarray(base_twist)
        ba = differentiate(t, bt) if base_acc is None else np.asarray(base_acc)
        bt, ba = bt.reshape(-1, 6), ba.reshape(-1, 6)
    else:
        bt = base_twist_from_feet(robot, q2, d2, b2, foot) if base_twist is None else np.asarray(base_twist)
        ba = None if base_acc is None else np.asarray(base_acc)
    keys = ("com", "dcom", "ddcom", "P", "L", "dL")
    out = {k: np.empty((len(q2), 3)) for k in keys}
    for sl in _chunks(len(q2)):
        a_sl = _base_acc_from_feet(robot, q2[sl], d2[sl], dd2[sl], b2[sl], bt[sl], foot) if ba is None else ba[sl]
        m = motion(robot, q2[sl], b2[sl], dq=d2[sl], base_twist=bt[sl], ddq=dd2[sl], base_acc=a_sl)
        res = _centroidal_chunk(robot, m, with_acc=True)
        for k in keys:
            out[k][sl] = res[k].T
    return out


def zmp_from_centroidal(
    com_m: np.ndarray, ddcom: np.ndarray, dl: np.ndarray, mass: float, *, floor_z: float = 0.0, gravity: float = GRAVITY
) -> np.ndarray:
    """ZMP (n, 3) on the plane z = ``floor_z`` from CoM, CoM acceleration and the rate of the angular
    momentum about the CoM (world axes): with f = m (c̈ + g e_z),
    ``p_x = c_x - (c_z - h) f_x / f_z - L̇_y / f_z``, ``p_y = c_y - (c_z - h) f_y / f_z + L̇_x / f_z``.
    NaN where f_z <= 0 (no support force: flight or free fall)."""
    f = mass * (ddcom + np.array([0.0, 0.0, gravity]))
    fz = np.where(f[:, 2] > 0, f[:, 2], np.nan)
    h = com_m[:, 2] - floor_z
    out = np.empty_like(com_m)
    out[:, 0] = com_m[:, 0] - h * f[:, 0] / fz - dl[:, 1] / fz
    out[:, 1] = com_m[:, 1] - h * f[:, 1] / fz + dl[:, 0] / fz
    out[:, 2] = floor_z
    return out


class CentroidalInputs(TypedDict, total=False):
    """The optional keywords of :func:`centroidal`, which :func:`zmp_multibody` passes on.

    Args:
        dq, ddq: joint velocities [rad/s] and accelerations [rad/s^2]; None = differentiated from ``q``.
        base_twist, base_acc: (n, 6) base velocity/acceleration [v, w] / [a, dw], world axes at the
            base origin; None = differentiated from ``base`` (or from the feet-flat assumption).
        foot: the sole that stays still when ``base`` is None (default ``"rsole"``).
        cutoff_hz: low-pass cutoff applied before numerical differentiation (None = no filter).
    """

    dq: np.ndarray | None
    ddq: np.ndarray | None
    base_twist: np.ndarray | None
    base_acc: np.ndarray | None
    foot: str
    cutoff_hz: float | None


def zmp_multibody(
    robot: RobotModel,
    t_s: np.ndarray,
    q: np.ndarray,
    base: np.ndarray | None = None,
    *,
    floor_z: float = 0.0,
    gravity: float = GRAVITY,
    **inputs: Unpack[CentroidalInputs],
) -> np.ndarray:
    """ZMP (n, 3) [m] of the whole multibody system on the floor plane, from its motion.

    The ZMP is where the ground reaction moment has no horizontal component; it follows from the CoM
    acceleration and the rate of the angular momentum about the CoM (:func:`centroidal`,
    :func:`zmp_from_centroidal`). In a static pose it is the GCoM.

    Args:
        robot: the model.
        t_s: (n,) sample times [s] (used for the derivatives that are not given).
        q: (n, nj) joint angles [rad].
        base: (n, 7) base poses; None = the feet-flat assumption on ``foot``.
        floor_z: floor height [m]; gravity [m/s^2].
        inputs: ``dq``, ``ddq``, ``base_twist``, ``base_acc``, ``foot``, ``cutoff_hz``: what is given of
            the motion's derivatives, passed to :func:`centroidal` (:class:`CentroidalInputs`).
    """
    c = centroidal(robot, t_s, q, base, **inputs)
    out = zmp_from_centroidal(c["com"], c["ddcom"], c["dL"], robot.mass, floor_z=floor_z, gravity=gravity)
    return out[0] if np.ndim(q) == 1 else out
