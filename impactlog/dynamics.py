"""Centre of mass, momentum, ZMP (multibody and from F/T), support polygon and stability margin.

Arrays as in :mod:`impactlog.kinematics`: ``q`` (n, nj) [rad] in the robot's canonical order,
``base`` (n, 7) ``x y z qx qy qz qw`` or None (feet-flat: the right sole, or ``foot=``, stays flat at its
half-sitting place). World frame Σb: x forward, y left, z up, floor at z = 0 unless ``floor_z``.

Wrench convention (hrpsys): a wrench ``fx fy fz tx ty tz`` [N, N m] is the force and moment that the
environment applies to the robot, at the sensor frame's origin, expressed in the sensor frame. A
standing robot's ankle sensors read fz > 0 (their frames are parallel to the sole, z up).

Momentum is ``[P, L]``: linear momentum and angular momentum about the CoM, world axes. The multibody
ZMP follows from the CoM acceleration and the rate of that angular momentum (computed analytically from
dq, ddq by a vectorised recursion equal to Pinocchio's centroidal dynamics, or from differentiated q).
The support polygon is the convex hull of the sole corners in contact; the margin is the signed distance
of a point to it (positive inside).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impactlog import names
from impactlog.errors import ModelError
from impactlog.kinematics import (
    _chunks,
    _inputs,
    ancestors,
    base_twist_from_feet,
    base_twist_from_poses,
    differentiate,
    link_poses,
    lowpass,
    motion,
)
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import trial_on_robot_clock
from impactlog.spatial import (
    as_samples,
    cross_columns,
    matvec_columns,
    matvec_rows,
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


def _twist_inputs(robot, q2, b2, dq, base, base_twist, foot):

    d2 = np.asarray(dq, dtype=float).reshape(len(q2), robot.nj)
    if base_twist is not None:
        bt = np.asarray(base_twist, dtype=float).reshape(len(q2), 6)
    elif base is None:
        bt = base_twist_from_feet(robot, q2, d2, b2, foot)
    else:
        bt = np.zeros((len(q2), 6))
    return d2, bt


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
    d2, bt = _twist_inputs(robot, q2, b2, dq, base, base_twist, foot)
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

    Missing derivatives are computed by :func:`kinematics.differentiate` over ``t_s`` [s] (second-order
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


def zmp_multibody(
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
    floor_z: float = 0.0,
    gravity: float = GRAVITY,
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
        dq, ddq: joint velocities [rad/s] and accelerations [rad/s^2]; None = differentiated from ``q``.
        base_twist, base_acc: (n, 6) base velocity/acceleration [v, w] / [a, dw], world axes at the
            base origin; None = differentiated from ``base`` (or from the feet-flat assumption).
        cutoff_hz: low-pass cutoff applied before numerical differentiation (None = no filter).
        floor_z: floor height [m]; gravity [m/s^2].
    """
    c = centroidal(
        robot, t_s, q, base, dq=dq, ddq=ddq, base_twist=base_twist, base_acc=base_acc, foot=foot,
        cutoff_hz=cutoff_hz,
    )  # fmt: skip
    out = zmp_from_centroidal(c["com"], c["ddcom"], c["dL"], robot.mass, floor_z=floor_z, gravity=gravity)
    return out[0] if np.ndim(q) == 1 else out


# --- ZMP from force/torque sensors ------------------------------------------------------------------
CONTACT_FZ_N = 20.0  # [N] vertical force above which a foot counts as in contact
CONTACT_HEIGHT_M = 0.005  # [m] sole corner height below which it counts as touching the floor


def _wrench_array(robot: RobotModel, name: str, w, n: int) -> np.ndarray:
    arr = np.asarray(getattr(w, "values", w), dtype=float)
    if arr.ndim != 2 or arr.shape != (n, 6):
        raise ModelError(f"wrench {name!r}: expected shape ({n}, 6) (fx fy fz tx ty tz per sample), found {arr.shape}")
    return arr


def _sensor_frame(robot: RobotModel, sensor: str) -> str:
    """The frame of sensor ``sensor`` (its name when the robot does not list it: a frame name)."""
    return robot.sensors[sensor].frame if sensor in robot.sensors else sensor


def _world_poses(
    robot: RobotModel, frames: list[str], q2: np.ndarray, b2: np.ndarray, poses: dict[str, np.ndarray] | None
) -> dict[str, np.ndarray]:
    """World poses (n, 4, 4) of ``frames``: those in ``poses`` as given, the others from one recursion
    over their chains (:func:`kinematics.link_poses`)."""

    given = poses or {}
    out = {f: np.asarray(given[f]) for f in frames if f in given}
    todo = [f for f in dict.fromkeys(frames) if f not in out]
    if todo:
        out.update(link_poses(robot, q2, b2, links=todo))
    for f, a in out.items():
        if a.shape != (len(q2), 4, 4):
            raise ModelError(
                f"poses[{f!r}]: expected shape ({len(q2)}, 4, 4) (one world pose per sample), found {a.shape}"
            )
    return out


def foot_cops(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray],
    *,
    fz_min: float = CONTACT_FZ_N,
    floor_z: float = 0.0,
    foot: str = "rsole",
    poses: dict[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Centre of pressure (n, 3) of each foot with a sensor in ``wrenches``, on the plane z = ``floor_z``.

    Wrench convention (hrpsys): the force and moment the environment applies to the robot, at the sensor
    frame origin, in the sensor frame (a standing robot's ankle sensors read fz > 0). Rotated to the world
    (f, τ at the sensor origin o), the CoP on the plane z = h is
    ``p_x = o_x - (τ_y + (o_z - h) f_x) / f_z``, ``p_y = o_y + (τ_x - (o_z - h) f_y) / f_z``.
    NaN where the world vertical force is below ``fz_min`` [N] (foot in the air). ``poses``: world poses
    (n, 4, 4) of frames already computed for these samples (e.g. by :func:`kinematics.link_poses`), used
    for the sensor frames they contain.

    Returns:
        dict sole name -> (n, 3), plus the world vertical force under ``"<sole>/fz"`` (n,).

    Raises:
        ModelError: no wrench of a foot sensor given (lists the foot sensors), wrong shapes.
    """
    q2, b2, _ = _inputs(robot, q, base, foot)
    n = len(q2)
    feet = {s.name: s.sensor for s in robot.soles.values() if s.sensor is not None and s.sensor in wrenches}
    if not feet:
        have = [s.sensor for s in robot.soles.values() if s.sensor is not None]
        raise ModelError(
            f"no foot wrench among {sorted(wrenches)}; expected at least one of: {', '.join(have) or '(none)'}"
        )
    out: dict[str, np.ndarray] = {}
    frame = {sensor: _sensor_frame(robot, sensor) for sensor in feet.values()}
    world = _world_poses(robot, list(frame.values()), q2, b2, poses)
    for sole, sensor in feet.items():
        w = _wrench_array(robot, sensor, wrenches[sensor], n)
        pose = world[frame[sensor]]
        r, o = pose[:, :3, :3], pose[:, :3, 3]
        f = matvec_rows(r, w[:, :3])
        tau = matvec_rows(r, w[:, 3:])
        fz = f[:, 2]
        ok = fz > fz_min
        den = np.where(ok, fz, np.nan)
        dz = o[:, 2] - floor_z
        p = np.empty((n, 3))
        p[:, 0] = o[:, 0] - (tau[:, 1] + dz * f[:, 0]) / den
        p[:, 1] = o[:, 1] + (tau[:, 0] - dz * f[:, 1]) / den
        p[:, 2] = np.where(ok, floor_z, np.nan)
        out[sole] = p
        out[f"{sole}/fz"] = fz
    return out


def zmp_from_wrenches(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray],
    *,
    fz_min: float = CONTACT_FZ_N,
    floor_z: float = 0.0,
    foot: str = "rsole",
    poses: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """ZMP (n, 3) [m] from the foot F/T sensors: per-foot CoP (:func:`foot_cops`), then their mean
    weighted by vertical force over the feet in contact (fz > ``fz_min`` [N]); NaN with no foot in contact.

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad]; base: (n, 7) or None (feet-flat on ``foot``).
        wrenches: sensor name -> (n, 6) ``fx fy fz tx ty tz`` [N, N m] (arrays or Signals); hand sensors
            are ignored (the ZMP is that of the foot reactions).
        poses: world poses (n, 4, 4) of frames already computed for these samples (see :func:`foot_cops`).
    """
    cops = foot_cops(robot, q, base, wrenches, fz_min=fz_min, floor_z=floor_z, foot=foot, poses=poses)
    soles = [k for k in cops if "/" not in k]
    num = np.zeros((len(cops[soles[0]]), 2))
    den = np.zeros(len(num))
    for s in soles:
        ok = np.isfinite(cops[s][:, 0])
        fz = np.where(ok, cops[s + "/fz"], 0.0)
        num += np.where(ok[:, None], cops[s][:, :2], 0.0) * fz[:, None]
        den += fz
    out = np.empty((len(num), 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        out[:, :2] = num / np.where(den > 0, den, np.nan)[:, None]
    out[:, 2] = np.where(den > 0, floor_z, np.nan)
    return out


# --- support polygon and margin ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SupportPolygon:
    """One convex support polygon per sample.

    Attributes:
        vertices: (n, K, 2) [m] hull vertices, counter-clockwise, NaN-padded after ``counts[i]``.
        counts: (n,) number of vertices (0 = no contact; 1 = a point; 2 = a segment).
        contact: sole name -> (n,) bool, the soles that contributed.
    """

    vertices: np.ndarray
    counts: np.ndarray
    contact: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.counts)

    def __getitem__(self, i: int) -> np.ndarray:
        """The hull of sample ``i`` as a (k, 2) array."""
        return self.vertices[i, : self.counts[i]]


_HULL_CHUNK = 16384  # samples per block (cache-sized; measured 1.5x faster than one block)
_EPS = 1e-12


def _half_hull(pts: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One monotone-chain pass (Andrew) over sorted points, vectorised across samples.

    Returns the chain (n, P, 2) and its length (n,); collinear and repeated points are popped.
    """
    n, npt, _ = pts.shape
    base = np.arange(n) * npt
    cx = np.zeros(n * npt)
    cy = np.zeros(n * npt)
    h = np.zeros(n, dtype=np.int64)
    px_all, py_all = pts[..., 0], pts[..., 1]
    for i in range(npt):
        px, py = px_all[:, i], py_all[:, i]
        active = valid[:, i]
        rows = np.nonzero(active & (h >= 2))[0]
        while rows.size:
            ia = base[rows] + h[rows] - 2
            ax, ay = cx[ia], cy[ia]
            abx, aby = cx[ia + 1] - ax, cy[ia + 1] - ay
            apx, apy = px[rows] - ax, py[rows] - ay
            cr = abx * apy - aby * apx
            tol = 1e-12 * np.hypot(abx, aby) * np.hypot(apx, apy)
            rows = rows[cr <= tol]  # these pop one point
            h[rows] -= 1
            rows = rows[h[rows] >= 2]
        act = np.nonzero(active)[0]
        k = base[act] + h[act]
        cx[k], cy[k] = px[act], py[act]
        h[act] += 1
    return np.stack([cx.reshape(n, npt), cy.reshape(n, npt)], axis=-1), h


def convex_hulls(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hulls of (n, P, 2) point sets (NaN = absent point), vectorised over n (P small).

    Andrew's monotone chain run on all samples at once (P steps, masked pops), in blocks of
    ``_HULL_CHUNK`` samples. Vertices are counter-clockwise from the lowest-x point, without collinear
    or repeated points: count 1 is a point, 2 a segment, 0 no point.

    Returns:
        vertices (n, P, 2) NaN-padded, counts (n,).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 3 or pts.shape[2] != 2:
        raise ModelError(f"convex_hulls: expected (n, P, 2) points, found shape {pts.shape}")
    if pts.shape[1] == 0:
        return np.full(pts.shape, np.nan), np.zeros(len(pts), dtype=np.int64)
    if len(pts) > 1:
        # a sample whose point set equals the previous one's (feet still, contacts unchanged: most of a
        # log) gets the previous hull: hulls are computed for the distinct runs only
        a, b = pts[1:], pts[:-1]
        new = np.ones(len(pts), dtype=bool)
        new[1:] = ~np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=(1, 2))
        if not new.all():
            verts, counts = convex_hulls(pts[new])
            run = np.cumsum(new) - 1
            return verts[run], counts[run]
    if len(pts) > _HULL_CHUNK:
        parts = [_convex_hulls(pts[i : i + _HULL_CHUNK]) for i in range(0, len(pts), _HULL_CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    return _convex_hulls(pts)


def _convex_hulls(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n, npt, _ = pts.shape
    present = np.isfinite(pts).all(axis=2)
    key_x = np.where(present, pts[..., 0], np.inf)
    key_y = np.where(present, pts[..., 1], np.inf)
    order = np.lexsort((key_y, key_x), axis=-1)
    srt = np.take_along_axis(np.where(present[..., None], pts, 0.0), order[..., None], axis=1)
    val = np.take_along_axis(present, order, axis=1)
    lower, hl = _half_hull(srt, val)
    # the upper chain: same pass over the points in reverse order (absent points stay last)
    cnt_p = val.sum(axis=1)
    idx = np.arange(npt)[None, :]
    rev = np.where(idx < cnt_p[:, None], cnt_p[:, None] - 1 - idx, idx)
    upper, hu = _half_hull(np.take_along_axis(srt, rev[..., None], axis=1), np.take_along_axis(val, rev, axis=1))
    # hull = lower[:-1] + upper[:-1]
    nl, nu = np.maximum(hl - 1, 0), np.maximum(hu - 1, 0)
    counts = nl + nu
    counts = np.where((cnt_p > 0) & (counts == 0), 1, counts)  # one distinct point
    from_upper = idx >= nl[:, None]
    src = np.where(from_upper, idx - nl[:, None], idx).clip(0, npt - 1)
    verts = np.where(
        from_upper[..., None],
        np.take_along_axis(upper, src[..., None], axis=1),
        np.take_along_axis(lower, src[..., None], axis=1),
    )
    verts = np.where((idx < counts[:, None])[..., None], verts, np.nan)
    # a set of one repeated point: lower = upper = [a, a] -> counts 2 of the same point
    same = (counts == 2) & np.all(np.abs(verts[:, 0] - verts[:, 1 % npt]) <= 0.0, axis=1)
    verts[same, 1:] = np.nan
    counts = np.where(same, 1, counts)
    return verts, counts


def support_polygon(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None = None,
    wrenches: dict[str, np.ndarray] | None = None,
    *,
    fz_min: float = CONTACT_FZ_N,
    height_tol: float = CONTACT_HEIGHT_M,
    floor_z: float = 0.0,
    foot: str = "rsole",
    poses: dict[str, np.ndarray] | None = None,
) -> SupportPolygon:
    """Support polygon per sample: convex hull of the sole corners in contact, projected on the floor.

    Contact: a sole whose F/T sensor is in ``wrenches`` is in contact (all four corners) when its world
    vertical force exceeds ``fz_min`` [N]; otherwise each corner is in contact when it is less than
    ``height_tol`` [m] above ``floor_z`` (a tilted foot contributes its touching edge). ``poses``: world
    poses (n, 4, 4) of frames already computed for these samples (sole and sensor frames), used as given;
    the missing ones come from one recursion over their chains.
    """
    if not robot.soles:
        raise ModelError(
            f"robot {robot.name} has no soles, so no support polygon; name them in the mapping file "
            f"([soles.rsole] frame = ...): {robot.urdf_path}"
        )
    q2, b2, _ = _inputs(robot, q, base, foot)
    n = len(q2)
    frames = [s.frame for s in robot.soles.values()]
    if wrenches:
        frames += [_sensor_frame(robot, s.sensor) for s in robot.soles.values() if s.sensor in wrenches]
    at = _world_poses(robot, frames, q2, b2, poses)
    forces = {}
    if wrenches:
        cops = foot_cops(robot, q2, b2, wrenches, fz_min=fz_min, floor_z=floor_z, poses=at)
        forces = {k: v for k, v in cops.items() if k.endswith("/fz")}
    pts = []
    contact: dict[str, np.ndarray] = {}
    for sole in robot.soles.values():
        pose = at[sole.frame]
        # R c for every corner: a batched matmul (4x faster than the equivalent einsum on strided poses)
        world = np.matmul(pose[:, :3, :3], np.asarray(sole.corners, dtype=float).T).transpose(0, 2, 1)
        world = world + pose[:, None, :3, 3]
        if f"{sole.name}/fz" in forces:
            on = np.broadcast_to((forces[f"{sole.name}/fz"] > fz_min)[:, None], (n, len(sole.corners)))
        else:
            on = world[..., 2] - floor_z < height_tol
        pts.append(np.where(on[..., None], world[..., :2], np.nan))
        contact[sole.name] = np.asarray(on.any(axis=1))
    allp = np.concatenate(pts, axis=1) if pts else np.full((n, 0, 2), np.nan)
    verts, counts = convex_hulls(allp)
    return SupportPolygon(verts, counts, contact)


def zmp_margin(point_xy: np.ndarray, polygon: SupportPolygon | np.ndarray) -> np.ndarray:
    """Signed distance (n,) [m] from points to the support polygon: positive inside (distance to the
    nearest edge), zero on the boundary, negative outside (minus the distance to the polygon); NaN where
    there is no polygon or the point is NaN.

    Args:
        point_xy: (n, 2) or (n, 3) points (only x, y are used).
        polygon: a :class:`SupportPolygon` with n samples, or one (k, 2) polygon for all points (its
            convex hull is used).
    """
    p = np.asarray(point_xy, dtype=float)
    p = p[None] if p.ndim == 1 else p
    p = p[:, :2]
    n = len(p)
    if isinstance(polygon, SupportPolygon):
        if len(polygon) != n:
            raise ModelError(f"zmp_margin: {n} points but the polygon has {len(polygon)} samples")
        verts, counts = polygon.vertices, polygon.counts
    else:
        poly = np.asarray(polygon, dtype=float)
        if poly.ndim != 2 or poly.shape[1] < 2:
            raise ModelError(f"zmp_margin: expected a (k, 2) polygon, found shape {poly.shape}")
        v1, c1 = convex_hulls(poly[None, :, :2])
        verts = np.broadcast_to(v1, (n, *v1.shape[1:]))
        counts = np.broadcast_to(c1, (n,))
    out = np.full(n, np.nan)
    kmax = verts.shape[1]
    for s in range(0, n, _HULL_CHUNK):
        sl = slice(s, min(n, s + _HULL_CHUNK))
        v, c, x = verts[sl], counts[sl], p[sl]
        if kmax == 0:
            continue
        idx = np.arange(kmax)[None, :]
        nxt = np.where(c[:, None] > 0, (idx + 1) % np.maximum(c[:, None], 1), 0)
        valid = idx < c[:, None]
        a = v
        b = np.take_along_axis(v, nxt[..., None], axis=1)
        e = b - a
        length = np.hypot(e[..., 0], e[..., 1])
        rel = x[:, None, :] - a
        real_edge = valid & (length > _EPS)
        with np.errstate(invalid="ignore", divide="ignore"):
            line = (e[..., 0] * rel[..., 1] - e[..., 1] * rel[..., 0]) / length
            t = np.clip((rel * e).sum(-1) / (length**2), 0.0, 1.0)
        t = np.where(real_edge, t, 0.0)
        near = a + t[..., None] * e
        seg = np.hypot(x[:, None, 0] - near[..., 0], x[:, None, 1] - near[..., 1])
        seg = np.where(valid, seg, np.inf)
        area = c >= 3
        inside = area & np.all(np.where(real_edge, line >= 0, True), axis=1)
        line_min = np.min(np.where(real_edge, line, np.inf), axis=1)
        res = np.where(inside, line_min, -np.min(seg, axis=1))
        res = np.where(c > 0, res, np.nan)
        out[sl] = res
    return out


# --- whole trials ---------------------------------------------------------------------------------------
DERIVED_PREFIX = "derived/"


def trial_dynamics(
    robot: RobotModel,
    trial,
    *,
    joints: str = "q",
    cutoff_hz: float | None = None,
    foot: str = "rsole",
    fz_min: float = CONTACT_FZ_N,
    floor_z: float = 0.0,
) -> list:
    """Derived signals of a whole trial, on its joint clock, named ``derived/<quantity>``.

    ``derived/com`` and ``derived/gcom`` (x y z), ``derived/zmp_multibody`` (from q, with logged dq when
    on the same clock, else differentiated, low-passed at ``cutoff_hz`` when given; base from the
    ``base`` signal or feet-flat on ``foot``), ``derived/margin_multibody``; with foot wrenches also
    ``derived/zmp_ft`` and ``derived/margin_ft``. Margins are against the support polygon by force
    contact when wrenches exist, by sole height otherwise. Add them with ``trial.with_signals(...)``.

    Returns:
        list of :class:`~impactlog.store.Signal`.
    """
    # here, not at the top: the store loads pandas and pyarrow (1.0-1.7 s here, measured with -X importtime),
    # which the array functions above (the benchmarks, the simulator) never need
    from impactlog.store import Signal

    inp = trial_on_robot_clock(robot, trial, joints=joints)
    t_s = (inp.t_ns - inp.t_ns[0]) / names.NS_PER_S
    frame = "world"

    def sig(name: str, values: np.ndarray, columns, kind: str, note: str) -> Signal:
        return Signal(
            DERIVED_PREFIX + name, inp.t_ns, np.ascontiguousarray(values, dtype=np.float64), tuple(columns),
            unit="m", frame=frame, kind=kind, attrs={"source": joints, "method": note},
        )  # fmt: skip

    base = inp.base
    c = com(robot, inp.q, base, foot=foot)
    g = c.copy()
    g[:, 2] = 0.0
    how = f"dq {'logged' if inp.dq is not None else 'differentiated'}"
    how += f", low-pass {cutoff_hz} Hz" if cutoff_hz else ""
    how += ", base from signal" if base is not None else f", feet-flat on {foot}"
    zmp = zmp_multibody(robot, t_s, inp.q, base, dq=inp.dq, foot=foot, cutoff_hz=cutoff_hz, floor_z=floor_z)
    poly = support_polygon(robot, inp.q, base, inp.wrenches or None, fz_min=fz_min, floor_z=floor_z, foot=foot)
    out = [
        sig("com", c, names.XYZ, names.KIND_POINT, "kinematics"),
        sig("gcom", g, names.XYZ, names.KIND_POINT, "kinematics"),
        sig("zmp_multibody", zmp, names.XYZ, names.KIND_POINT, how),
        sig("margin_multibody", zmp_margin(zmp, poly)[:, None], ("margin",), names.KIND_SCALAR, how),
    ]
    if inp.wrenches:
        zft = zmp_from_wrenches(robot, inp.q, base, inp.wrenches, fz_min=fz_min, floor_z=floor_z, foot=foot)
        feet = "+".join(inp.wrenches)
        out.append(sig("zmp_ft", zft, names.XYZ, names.KIND_POINT, f"F/T {feet}"))
        out.append(sig("margin_ft", zmp_margin(zft, poly)[:, None], ("margin",), names.KIND_SCALAR, f"F/T {feet}"))
    return out
