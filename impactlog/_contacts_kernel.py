"""The compiled loops of :mod:`impactlog.contacts` (numba, cached per install): the soles' poses in the
base frame along their leg chains only, sample by sample, without (n, 4, 4) temporaries.

A module of its own so that numba is imported only when the loops are used.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def axis_angle(u0, u1, u2, s, c, m):  # m = I + sin K + (1 - cos) K^2, K = [u]x (K^2 = u u^T - |u|^2 I)
    """The rotation (3, 3) about the axis ``u`` by the angle whose sine and cosine are ``s c``, into
    ``m`` (``kinematics.motion``'s rule; the analysis' rotation kernel uses it too)."""
    v = 1.0 - c
    uu = u0 * u0 + u1 * u1 + u2 * u2
    m[0, 0] = 1.0 + v * (u0 * u0 - uu)
    m[0, 1] = -s * u2 + v * u0 * u1
    m[0, 2] = s * u1 + v * u0 * u2
    m[1, 0] = s * u2 + v * u1 * u0
    m[1, 1] = 1.0 + v * (u1 * u1 - uu)
    m[1, 2] = -s * u0 + v * u1 * u2
    m[2, 0] = -s * u1 + v * u2 * u0
    m[2, 1] = s * u0 + v * u2 * u1
    m[2, 2] = 1.0 + v * (u2 * u2 - uu)


@nb.njit(cache=True, nogil=True)
def sole_in_base(qi, cols, rot0, axes, rev, trans, aligned, place_r, place_p, r, p, a, m, rr, pp):
    """Pose (r (3, 3), p (3,)) of a sole in the base frame at joints ``qi``: ``kinematics.motion``'s
    recursion along the chain (p += R trans; R = R rot0 Rot(axis, q); a prismatic joint slides along
    R rot0 axis; an axis along +-e_i (``aligned`` (k, 3): i or -1, its sign, rot0 is the identity) turns
    two columns), then the sole's placement. ``a m rr`` (3, 3), ``pp`` (3,): scratch."""
    for x in range(3):
        pp[x] = 0.0
        for y in range(3):
            rr[x, y] = 1.0 if x == y else 0.0
    for j in range(cols.shape[0]):
        th = qi[cols[j]]
        for x in range(3):
            pp[x] += rr[x, 0] * trans[j, 0] + rr[x, 1] * trans[j, 1] + rr[x, 2] * trans[j, 2]
        if aligned[j, 2] == 0.0:
            for x in range(3):
                for y in range(3):
                    a[x, y] = rr[x, 0] * rot0[j, 0, y] + rr[x, 1] * rot0[j, 1, y] + rr[x, 2] * rot0[j, 2, y]
        else:
            a[:, :] = rr
        if rev[j] and aligned[j, 0] >= 0.0:  # kinematics.motion's aligned rule, column by column
            c0 = int(aligned[j, 0])
            c1, c2 = (c0 + 1) % 3, (c0 + 2) % 3
            s, c = np.sin(th * aligned[j, 1]), np.cos(th)
            for x in range(3):
                rr[x, c0] = a[x, c0]
                rr[x, c1] = c * a[x, c1] + s * a[x, c2]
                rr[x, c2] = c * a[x, c2] - s * a[x, c1]
        elif rev[j]:
            axis_angle(axes[j, 0], axes[j, 1], axes[j, 2], np.sin(th), np.cos(th), m)
            for x in range(3):
                for y in range(3):
                    rr[x, y] = a[x, 0] * m[0, y] + a[x, 1] * m[1, y] + a[x, 2] * m[2, y]
        else:
            for x in range(3):
                pp[x] += th * (a[x, 0] * axes[j, 0] + a[x, 1] * axes[j, 1] + a[x, 2] * axes[j, 2])
                for y in range(3):
                    rr[x, y] = a[x, y]
    for x in range(3):
        p[x] = pp[x] + rr[x, 0] * place_p[0] + rr[x, 1] * place_p[1] + rr[x, 2] * place_p[2]
        for y in range(3):
            r[x, y] = rr[x, 0] * place_r[0, y] + rr[x, 1] * place_r[1, y] + rr[x, 2] * place_r[2, y]


@nb.njit(cache=True, nogil=True)
def poses(q, cols, rot0, axes, rev, trans, aligned, place_r, place_p, out):
    """``out`` (n, 4, 4): the sole's pose in the base frame at every row of ``q``."""
    r = np.empty((3, 3))
    p = np.empty(3)
    a, m, rr, pp = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for i in range(q.shape[0]):
        sole_in_base(q[i], cols, rot0, axes, rev, trans, aligned, place_r, place_p, r, p, a, m, rr, pp)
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
    a, m, rr, pp = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for i in range(q.shape[0]):
        sole_in_base(q[i], ca, ra, xa, va, ta, la, pra, ppa, r_a, p_a, a, m, rr, pp)
        sole_in_base(q[i], cb, rb, xb, vb, tb, lb, prb, ppb, r_b, p_b, a, m, rr, pp)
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
        prev[:, :] = d


@nb.njit(cache=True, nogil=True)
def bases(q, cols, rot0, axes, rev, trans, aligned, place_r, place_p, world, out):
    """``out`` (n, 7) ``x y z qx qy qz qw``: the base that puts the sole at ``world`` (4, 4), i.e.
    ``world @ inv(sole in base)``; the quaternion by ``spatial.matrix_to_quat``'s rule (Shepperd, the
    largest candidate, normalised, qw >= 0)."""
    r = np.empty((3, 3))
    p = np.empty(3)
    a, m, rr, pp = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    w = np.empty((3, 3))
    cand = np.empty(4)
    qq = np.empty(4)
    for i in range(q.shape[0]):
        sole_in_base(q[i], cols, rot0, axes, rev, trans, aligned, place_r, place_p, r, p, a, m, rr, pp)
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
