"""The compiled loops of :mod:`impactlog.contacts` and :mod:`impactlog.analysis.rotations` (numba,
cached per install): a frame's pose in the base frame along its chain only, sample by sample, without
(n, 4, 4) temporaries.

:func:`chain` walks the joints exactly as ``kinematics.motion`` (p += R trans; R = R rot0 Rot(axis, q);
a prismatic joint slides along R rot0 axis; an axis along +-e_i with rot0 the identity turns two
columns) with the rotation and the position held in 12 scalars (registers), not in scratch arrays: on
the 10-min benchmark set (600k samples) the two soles' relative pose takes 0.24 CPU-s against 0.49-0.62
for the same recursion written over (3, 3) scratch arrays, with the same results bit for bit.

A module of its own so that numba is imported only when the loops are used.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True, inline="always")
def axis_angle(u0, u1, u2, s, c):  # I + sin K + (1 - cos) K^2, K = [u]x (K^2 = u u^T - |u|^2 I)
    """The rotation (9 scalars, row-major) about the axis ``u`` by the angle whose sine and cosine are
    ``s c`` (``kinematics.motion``'s rule for an axis not along a base axis)."""
    v = 1.0 - c
    uu = u0 * u0 + u1 * u1 + u2 * u2
    return (
        1.0 + v * (u0 * u0 - uu),
        -s * u2 + v * u0 * u1,
        s * u1 + v * u0 * u2,
        s * u2 + v * u1 * u0,
        1.0 + v * (u1 * u1 - uu),
        -s * u0 + v * u1 * u2,
        -s * u1 + v * u2 * u0,
        s * u0 + v * u2 * u1,
        1.0 + v * (u2 * u2 - uu),
    )


@nb.njit(cache=True, nogil=True, inline="always")
def chain(q, i, cols, rot0, axes, rev, trans, aligned):
    """The pose of a chain's last joint in the base frame at sample ``i`` of ``q``: 12 scalars, the
    rotation row-major then the position (``kinematics.ChainArrays``' arrays; ``aligned`` (k, 3): the
    axis index or -1, its sign, 1.0 when rot0 is the identity)."""
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    for j in range(cols.shape[0]):
        th = q[i, cols[j]]
        t0, t1, t2 = trans[j, 0], trans[j, 1], trans[j, 2]
        p0 += r00 * t0 + r01 * t1 + r02 * t2
        p1 += r10 * t0 + r11 * t1 + r12 * t2
        p2 += r20 * t0 + r21 * t1 + r22 * t2
        if aligned[j, 2] == 0.0:  # R rot0
            f = rot0[j]
            a00 = r00 * f[0, 0] + r01 * f[1, 0] + r02 * f[2, 0]
            a01 = r00 * f[0, 1] + r01 * f[1, 1] + r02 * f[2, 1]
            a02 = r00 * f[0, 2] + r01 * f[1, 2] + r02 * f[2, 2]
            a10 = r10 * f[0, 0] + r11 * f[1, 0] + r12 * f[2, 0]
            a11 = r10 * f[0, 1] + r11 * f[1, 1] + r12 * f[2, 1]
            a12 = r10 * f[0, 2] + r11 * f[1, 2] + r12 * f[2, 2]
            a20 = r20 * f[0, 0] + r21 * f[1, 0] + r22 * f[2, 0]
            a21 = r20 * f[0, 1] + r21 * f[1, 1] + r22 * f[2, 1]
            a22 = r20 * f[0, 2] + r21 * f[1, 2] + r22 * f[2, 2]
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = a00, a01, a02, a10, a11, a12, a20, a21, a22
        if rev[j] and aligned[j, 0] >= 0.0:  # kinematics.motion's aligned rule: columns c1 c2 turn
            s, c = np.sin(th * aligned[j, 1]), np.cos(th)
            k = int(aligned[j, 0])
            if k == 0:
                r01, r02 = c * r01 + s * r02, c * r02 - s * r01
                r11, r12 = c * r11 + s * r12, c * r12 - s * r11
                r21, r22 = c * r21 + s * r22, c * r22 - s * r21
            elif k == 1:
                r02, r00 = c * r02 + s * r00, c * r00 - s * r02
                r12, r10 = c * r12 + s * r10, c * r10 - s * r12
                r22, r20 = c * r22 + s * r20, c * r20 - s * r22
            else:
                r00, r01 = c * r00 + s * r01, c * r01 - s * r00
                r10, r11 = c * r10 + s * r11, c * r11 - s * r10
                r20, r21 = c * r20 + s * r21, c * r21 - s * r20
        elif rev[j]:
            m00, m01, m02, m10, m11, m12, m20, m21, m22 = axis_angle(
                axes[j, 0], axes[j, 1], axes[j, 2], np.sin(th), np.cos(th)
            )
            a00 = r00 * m00 + r01 * m10 + r02 * m20
            a01 = r00 * m01 + r01 * m11 + r02 * m21
            a02 = r00 * m02 + r01 * m12 + r02 * m22
            a10 = r10 * m00 + r11 * m10 + r12 * m20
            a11 = r10 * m01 + r11 * m11 + r12 * m21
            a12 = r10 * m02 + r11 * m12 + r12 * m22
            a20 = r20 * m00 + r21 * m10 + r22 * m20
            a21 = r20 * m01 + r21 * m11 + r22 * m21
            a22 = r20 * m02 + r21 * m12 + r22 * m22
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = a00, a01, a02, a10, a11, a12, a20, a21, a22
        else:  # prismatic: slides along R rot0 axis
            u0, u1, u2 = axes[j, 0], axes[j, 1], axes[j, 2]
            p0 += th * (r00 * u0 + r01 * u1 + r02 * u2)
            p1 += th * (r10 * u0 + r11 * u1 + r12 * u2)
            p2 += th * (r20 * u0 + r21 * u1 + r22 * u2)
    return r00, r01, r02, r10, r11, r12, r20, r21, r22, p0, p1, p2


@nb.njit(cache=True, nogil=True, inline="always")
def placed(q, i, cols, rot0, axes, rev, trans, aligned, place_r, place_p, r, p):
    """A frame's pose in the base frame at sample ``i``: its chain's, then its placement ``place_r``
    (3, 3), ``place_p`` (3,) in its joint; into ``r`` (3, 3) and ``p`` (3,)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22, p0, p1, p2 = chain(q, i, cols, rot0, axes, rev, trans, aligned)
    p[0] = p0 + r00 * place_p[0] + r01 * place_p[1] + r02 * place_p[2]
    p[1] = p1 + r10 * place_p[0] + r11 * place_p[1] + r12 * place_p[2]
    p[2] = p2 + r20 * place_p[0] + r21 * place_p[1] + r22 * place_p[2]
    for y in range(3):
        r[0, y] = r00 * place_r[0, y] + r01 * place_r[1, y] + r02 * place_r[2, y]
        r[1, y] = r10 * place_r[0, y] + r11 * place_r[1, y] + r12 * place_r[2, y]
        r[2, y] = r20 * place_r[0, y] + r21 * place_r[1, y] + r22 * place_r[2, y]


@nb.njit(cache=True, nogil=True)
def poses(q, cols, rot0, axes, rev, trans, aligned, place_r, place_p, out):
    """``out`` (n, 4, 4): the frame's pose in the base frame at every row of ``q``."""
    r = np.empty((3, 3))
    p = np.empty(3)
    for i in range(q.shape[0]):
        placed(q, i, cols, rot0, axes, rev, trans, aligned, place_r, place_p, r, p)
        for x in range(3):
            for y in range(3):
                out[i, x, y] = r[x, y]
            out[i, x, 3] = p[x]
            out[i, 3, x] = 0.0
        out[i, 3, 3] = 1.0


@nb.njit(cache=True, nogil=True)
def relative(q, ca, ra, xa, va, ta, la, pra, ppa, cb, rb, xb, vb, tb, lb, prb, ppb, dp, d22, turn_cos):
    """Sole b in sole a's frame at every sample: its translation ``dp`` (n, 3), ``d22`` (n,) = its z axis'
    z, and ``turn_cos`` (n - 1,) = (trace(D_i^T D_{i-1}) - 1) / 2 between consecutive samples."""
    r_a = np.empty((3, 3))
    p_a = np.empty(3)
    r_b = np.empty((3, 3))
    p_b = np.empty(3)
    d = np.empty((3, 3))
    prev = np.empty((3, 3))
    for i in range(q.shape[0]):
        placed(q, i, ca, ra, xa, va, ta, la, pra, ppa, r_a, p_a)
        placed(q, i, cb, rb, xb, vb, tb, lb, prb, ppb, r_b, p_b)
        for x in range(3):  # D = R_a^T [R_b | p_b - p_a]
            dp[i, x] = r_a[0, x] * (p_b[0] - p_a[0]) + r_a[1, x] * (p_b[1] - p_a[1]) + r_a[2, x] * (p_b[2] - p_a[2])
            for y in range(3):
                d[x, y] = r_a[0, x] * r_b[0, y] + r_a[1, x] * r_b[1, y] + r_a[2, x] * r_b[2, y]
        d22[i] = d[2, 2]
        if i > 0:
            s = 0.0
            for x in range(3):
                for y in range(3):
                    s += d[x, y] * prev[x, y]
            turn_cos[i - 1] = (s - 1.0) / 2.0
        for x in range(3):
            for y in range(3):
                prev[x, y] = d[x, y]


@nb.njit(cache=True, nogil=True)
def bases(q, cols, rot0, axes, rev, trans, aligned, place_r, place_p, world, out):
    """``out`` (n, 7) ``x y z qx qy qz qw``: the base that puts the sole at ``world`` (4, 4), i.e.
    ``world @ inv(sole in base)``; the quaternion by ``spatial.matrix_to_quat``'s rule (Shepperd, the
    largest candidate, normalised, qw >= 0)."""
    r = np.empty((3, 3))
    p = np.empty(3)
    w = np.empty((3, 3))
    cand = np.empty(4)
    qq = np.empty(4)
    for i in range(q.shape[0]):
        placed(q, i, cols, rot0, axes, rev, trans, aligned, place_r, place_p, r, p)
        for x in range(3):  # W_R R^T
            for y in range(3):
                w[x, y] = world[x, 0] * r[y, 0] + world[x, 1] * r[y, 1] + world[x, 2] * r[y, 2]
        for x in range(3):
            out[i, x] = world[x, 3] - (w[x, 0] * p[0] + w[x, 1] * p[1] + w[x, 2] * p[2])
        m00, m11, m22 = w[0, 0], w[1, 1], w[2, 2]
        cand[0] = 1 + (m00 + m11 + m22)
        cand[1] = 1 + m00 - m11 - m22
        cand[2] = 1 - m00 + m11 - m22
        cand[3] = 1 - m00 - m11 + m22
        k = 0
        for c in range(1, 4):
            if cand[c] > cand[k]:
                k = c
        s = np.sqrt(max(cand[k], 1e-300)) * 2
        d21, d02, d10 = w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]
        s21, s02, s10 = w[2, 1] + w[1, 2], w[0, 2] + w[2, 0], w[1, 0] + w[0, 1]
        if k == 0:
            qq[3], qq[0], qq[1], qq[2] = s / 4, d21 / s, d02 / s, d10 / s
        elif k == 1:
            qq[3], qq[0], qq[1], qq[2] = d21 / s, s / 4, s10 / s, s02 / s
        elif k == 2:
            qq[3], qq[0], qq[1], qq[2] = d02 / s, s10 / s, s / 4, s21 / s
        else:
            qq[3], qq[0], qq[1], qq[2] = d10 / s, s02 / s, s21 / s, s / 4
        nrm = np.sqrt(qq[0] * qq[0] + qq[1] * qq[1] + qq[2] * qq[2] + qq[3] * qq[3])
        sign = -1.0 if qq[3] / nrm < 0 else 1.0
        for c in range(4):
            out[i, 3 + c] = qq[c] / nrm * sign


@nb.njit(cache=True, nogil=True)
def rotations(q, cols, rot0, axes, rev, trans, aligned, place_r, s_chain, s_place_r, target, base_r, out):
    """``out`` (n, 3, 3): the world orientation of a frame (chain ``cols ... aligned``, placement
    ``place_r``) at every row of ``q``, on the base rotations ``base_r`` (n, 3, 3), or, when ``base_r``
    is empty, on the feet-flat base that puts the sole (chain ``s_chain``, placement ``s_place_r``) at
    the orientation ``target`` (3, 3): ``target (sole in base)^T``. The chains' positions are not used
    (numba drops their arithmetic once :func:`chain` is inlined)."""
    sc, sr, sx, sv, st, sl = s_chain
    feet_flat = base_r.shape[0] == 0
    b = np.empty((3, 3))
    sp = np.empty((3, 3))
    for i in range(q.shape[0]):
        if feet_flat:
            s00, s01, s02, s10, s11, s12, s20, s21, s22, _, _, _ = chain(q, i, sc, sr, sx, sv, st, sl)
            for y in range(3):  # sole in base = S s_place
                sp[0, y] = s00 * s_place_r[0, y] + s01 * s_place_r[1, y] + s02 * s_place_r[2, y]
                sp[1, y] = s10 * s_place_r[0, y] + s11 * s_place_r[1, y] + s12 * s_place_r[2, y]
                sp[2, y] = s20 * s_place_r[0, y] + s21 * s_place_r[1, y] + s22 * s_place_r[2, y]
            for x in range(3):  # target sp^T
                for y in range(3):
                    b[x, y] = target[x, 0] * sp[y, 0] + target[x, 1] * sp[y, 1] + target[x, 2] * sp[y, 2]
        else:
            for x in range(3):
                for y in range(3):
                    b[x, y] = base_r[i, x, y]
        r00, r01, r02, r10, r11, r12, r20, r21, r22, _, _, _ = chain(q, i, cols, rot0, axes, rev, trans, aligned)
        for y in range(3):  # chain R place
            c0 = r00 * place_r[0, y] + r01 * place_r[1, y] + r02 * place_r[2, y]
            c1 = r10 * place_r[0, y] + r11 * place_r[1, y] + r12 * place_r[2, y]
            c2 = r20 * place_r[0, y] + r21 * place_r[1, y] + r22 * place_r[2, y]
            for x in range(3):  # B (chain R place)
                out[i, x, y] = b[x, 0] * c0 + b[x, 1] * c1 + b[x, 2] * c2
