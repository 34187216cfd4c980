"""Rotations, quaternions, roll-pitch-yaw and the two sample layouts: the one copy (layer 0).

Conventions, everywhere in impactlog:

- quaternions are scalar-last ``qx qy qz qw`` (the store's ``base`` columns, ROS, scipy); a quaternion
  made here has ``qw >= 0``;
- roll-pitch-yaw is the URDF / hrpsys convention ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (fixed axes x, y, z);
- a batch of samples is **sample-first** ("rows": ``(n, 3)``, ``(n, 3, 3)``, what the store and the
  parsers hold) or **sample-last** ("columns": ``(3, n)``, ``(3, 3, n)``, one sample a column, what the
  kinematic recursion uses because contiguous rows make numpy's element-wise kernels fast).

The per-sample conversions are written out in numpy; ``benchmarks/bench_spatial.py`` measures scipy
1.17's ``Rotation`` 2.4x (matrix -> quaternion) to 10x (roll-pitch-yaw, both ways) slower on 600k
samples, and 2.5x faster only for quaternion -> matrix, whose last-bit rounding differs from the
formula the committed samples were made with (figures in the benchmark's docstring). Rotation vectors
come from scipy. The tests check every function against scipy or Pinocchio as the independent oracle.

Nothing here imports anything of impactlog but :mod:`impactlog.errors`.
"""

from __future__ import annotations

import numpy as np

from impactlog.errors import ModelError

GIMBAL_TOL = 1e-12
"""|sin(pitch)| above ``1 - GIMBAL_TOL`` is gimbal lock for :func:`matrix_to_rpy` (roll and yaw share one axis)."""


# --- sample shapes ---------------------------------------------------------------------------------
def as_samples(a: np.ndarray, width: int, what: str) -> tuple[np.ndarray, bool]:
    """``a`` as a float (n, width) array, and whether it was one sample (1-D).

    Raises:
        ModelError: ``a`` is neither (n, width) nor (width,); the message names ``what``.
    """
    arr = np.asarray(a, dtype=float)
    single = arr.ndim == 1
    if single:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ModelError(f"{what}: expected shape (n, {width}) or ({width},), found {np.shape(a)}")
    return arr, single


def as_poses(base: np.ndarray, n: int) -> np.ndarray:
    """Base poses ``x y z qx qy qz qw`` as a float (n, 7) array: one pose (7,) or (1, 7) serves all ``n``.

    Raises:
        ModelError: not (n, 7), (1, 7) or (7,).
    """
    b2, _ = as_samples(base, 7, "base")
    if len(b2) == 1 and n > 1:
        return np.broadcast_to(b2, (n, 7))
    if len(b2) != n:
        raise ModelError(f"base has {len(b2)} samples but q has {n}; expected one pose per sample")
    return b2


def samples_last(x: np.ndarray) -> np.ndarray:
    """Sample-first (n, ...) -> contiguous sample-last (..., n)."""
    return np.ascontiguousarray(np.moveaxis(x, 0, -1))


# --- sample-first products: (n, 3) vectors, (n, 3, 3) matrices -------------------------------------
def row_norms(v: np.ndarray) -> np.ndarray:
    """(n,) Euclidean norm of each row of (n, k) ``v``: ``np.linalg.norm(v, axis=1)`` bit for bit (the
    same squares summed column after column), without its (n, k) temporary and strided reduction (2.5x
    faster on a 600k x 3 force: the analysis takes a dozen such norms of a long log)."""
    v = np.asarray(v, dtype=np.float64)
    if v.ndim != 2:
        raise ValueError(f"row_norms: expected an (n, k) array, found shape {v.shape}")
    if v.shape[1] == 0:
        return np.zeros(v.shape[0])
    s = v[:, 0] * v[:, 0]
    for j in range(1, v.shape[1]):
        s += v[:, j] * v[:, j]
    return np.sqrt(s, out=s)


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (faster than np.cross for large n)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def matvec_rows(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``R @ v``: (n, 3, 3) x (n, 3), or x a constant (3,) -> (n, 3)."""
    if v.ndim == 1:
        return r @ v
    return np.einsum("nij,nj->ni", r, v)


# --- sample-last products: (3, n) vectors, (3, 3, n) matrices --------------------------------------
def cross_columns(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of (3, n) vectors (either may be a constant (3,) or (3, 1))."""
    shape = a.shape if a.ndim == 2 and a.shape[1] > 1 else b.shape
    out = np.empty(shape if len(shape) == 2 else np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a[1] * b[2], a[2] * b[1], out=out[0])
    np.subtract(a[2] * b[0], a[0] * b[2], out=out[1])
    np.subtract(a[0] * b[1], a[1] * b[0], out=out[2])
    return out


def matvec_columns(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3, n) matrices times (3, n) vectors, or times a constant (3,) vector: ``M v``."""
    return m[:, 0] * v[0] + m[:, 1] * v[1] + m[:, 2] * v[2]


def transposed_matvec_columns(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Transposed (3, 3, n) matrices times (3, n) vectors: ``M^T v``."""
    return m[0] * v[0] + m[1] * v[1] + m[2] * v[2]


def matmul_columns(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3, n) @ (3, 3, n), or (3, 3, n) @ a constant (3, 3)."""
    if b.ndim == 2:
        return np.einsum("ijn,jk->ikn", a, b)
    return np.einsum("ijn,jkn->ikn", a, b)


# --- rotations, sample-first -----------------------------------------------------------------------
def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from quaternions (..., 4) ``qx qy qz qw`` (normalised here).

    Raises:
        ModelError: a quaternion of zero norm.
    """
    qq = np.asarray(quat, dtype=float)
    norm = np.linalg.norm(qq, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise ModelError("base quaternion of zero norm (expected qx qy qz qw with norm 1)")
    x, y, z, w = np.moveaxis(qq / norm, -1, 0)
    out = np.empty((*qq.shape[:-1], 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) ``qx qy qz qw`` with qw >= 0 from rotation matrices (..., 3, 3).

    Shepperd's method: of the four candidate magnitudes the largest is used per sample (stable for
    180-degree turns); the result is normalised, so a slightly non-orthogonal matrix still gives a unit
    quaternion.
    """
    r = np.asarray(rot, dtype=float)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    cand = np.stack([1 + (m00 + m11 + m22), 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    k = np.argmax(cand, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], -1)[..., 0], 1e-300)) * 2
    q = np.empty((*r.shape[:-2], 4))
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s21, s02, s10 = r[..., 2, 1] + r[..., 1, 2], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 0] + r[..., 0, 1]
    q[..., 3] = np.select([k == 0, k == 1, k == 2], [s / 4, d21 / s, d02 / s], d10 / s)
    q[..., 0] = np.select([k == 0, k == 1, k == 2], [d21 / s, s / 4, s10 / s], s02 / s)
    q[..., 1] = np.select([k == 0, k == 1, k == 2], [d02 / s, s10 / s, s / 4], s21 / s)
    q[..., 2] = np.select([k == 0, k == 1, k == 2], [d10 / s, s02 / s, s21 / s], s / 4)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q *= np.where(q[..., 3:] < 0, -1.0, 1.0)
    return q


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) ``R = Rz(yaw) Ry(pitch) Rx(roll)`` from (..., 3) roll pitch yaw [rad]."""
    a = np.asarray(rpy, dtype=np.float64)
    r, p, y = np.moveaxis(a, -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    m = np.empty((*a.shape[:-1], 3, 3))
    m[..., 0, 0] = cp * cy
    m[..., 0, 1] = sr * sp * cy - cr * sy
    m[..., 0, 2] = cr * sp * cy + sr * sy
    m[..., 1, 0] = cp * sy
    m[..., 1, 1] = sr * sp * sy + cr * cy
    m[..., 1, 2] = cr * sp * sy - sr * cy
    m[..., 2, 0] = -sp
    m[..., 2, 1] = sr * cp
    m[..., 2, 2] = cr * cp
    return m


def matrix_to_rpy(m: np.ndarray) -> np.ndarray:
    """Roll pitch yaw (..., 3) [rad] of rotation matrices (..., 3, 3), the inverse of :func:`rpy_to_matrix`.

    Roll and yaw in (-pi, pi], pitch in [-pi/2, pi/2]. At gimbal lock (pitch = +-90 deg, see
    :data:`GIMBAL_TOL`) only roll -+ yaw is defined: it is all put in roll, yaw = 0, so the matrix is
    still reproduced exactly.
    """
    m = np.asarray(m, dtype=np.float64)
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    pitch = np.arctan2(-m[..., 2, 0], np.hypot(m[..., 2, 1], m[..., 2, 2]))
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    locked = np.abs(m[..., 2, 0]) >= 1.0 - GIMBAL_TOL
    if np.any(locked):
        sign = -np.sign(m[..., 2, 0])
        pitch = np.where(locked, sign * (np.pi / 2), pitch)
        roll = np.where(locked, np.arctan2(sign * m[..., 0, 1], m[..., 1, 1]), roll)
        yaw = np.where(locked, 0.0, yaw)
    return np.stack([roll, pitch, yaw], axis=-1)


def axis_angle_to_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about one unit ``axis`` (3,) by ``angle`` (n,) [rad] (Rodrigues)."""
    angle = np.asarray(angle, dtype=np.float64)
    x, y, z = np.asarray(axis, dtype=np.float64)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s = np.sin(angle)[:, None, None]
    c = np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def axis_angle_to_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(n, 4) quaternions ``qx qy qz qw`` of turns about one unit ``axis`` (3,) by ``angle`` (n,) [rad]."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)
    out = np.empty((half.size, 4))
    out[:, :3] = np.sin(half).reshape(-1, 1) * np.asarray(axis, dtype=np.float64)
    out[:, 3] = np.cos(half).reshape(-1)
    return out


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products ``a b`` of (..., 4) quaternions ``qx qy qz qw`` (rotation ``b`` first, then ``a``)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def rotate_rows(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors (n, 3) turned by quaternions (n, 4) ``qx qy qz qw``: ``R(q) v``."""
    return matvec_rows(quat_to_matrix(quat), np.asarray(v, dtype=np.float64))


def quat_conjugate(quat: np.ndarray) -> np.ndarray:
    """Conjugates (..., 4) of quaternions ``qx qy qz qw``: the inverse turns of unit quaternions."""
    out = np.array(quat, dtype=np.float64)
    out[..., :3] *= -1.0
    return out


def matrix_to_rotvec(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) [rad] (axis times angle, angle in [0, pi]) of rotation matrices (n, 3, 3)."""
    # here, not at the top: scipy.spatial.transform takes 0.6-1.0 s to import (-X importtime), which every
    # command that loads kinematics would pay without ever asking for a rotation vector
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(rot, dtype=np.float64)).as_rotvec()


def quat_to_rotvec(quat: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) [rad] of quaternions (n, 4) ``qx qy qz qw`` (normalised here)."""
    from scipy.spatial.transform import Rotation  # deferred: see matrix_to_rotvec

    return Rotation.from_quat(np.asarray(quat, dtype=np.float64)).as_rotvec()


def quat_turn_rotvec(quat_from: np.ndarray, quat_to: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) [rad, world axes] of the turns ``R_to R_from^T`` between (n, 4) quaternions."""
    from scipy.spatial.transform import Rotation  # deferred: see matrix_to_rotvec

    a, b = (
        Rotation.from_quat(np.asarray(quat_from, dtype=np.float64)),
        Rotation.from_quat(np.asarray(quat_to, dtype=np.float64)),
    )
    return (b * a.inv()).as_rotvec()
