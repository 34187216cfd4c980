"""The compiled loop of :func:`impactlog.analysis.rotations.frame_rotations` (numba, cached per install).

A module of its own so that numba is imported only when the loop is used.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from impactlog._contacts_kernel import axis_angle


@nb.njit(cache=True, nogil=True)
def chain(qi, cols, rot0, axes, rev, r):  # r = r @ rot0[j] @ Rodrigues(axes[j], q[cols[j]]) along the chain
    a = np.empty((3, 3))
    m = np.empty((3, 3))
    for j in range(cols.shape[0]):
        for x in range(3):
            for y in range(3):
                a[x, y] = r[x, 0] * rot0[j, 0, y] + r[x, 1] * rot0[j, 1, y] + r[x, 2] * rot0[j, 2, y]
        if rev[j]:
            th = qi[cols[j]]
            axis_angle(axes[j, 0], axes[j, 1], axes[j, 2], np.sin(th), np.cos(th), m)
            for x in range(3):
                for y in range(3):
                    r[x, y] = a[x, 0] * m[0, y] + a[x, 1] * m[1, y] + a[x, 2] * m[2, y]
        else:
            r[:, :] = a


@nb.njit(cache=True, nogil=True)
def mul(a, b, out, bt):  # out = a @ b (bt: a @ b^T), 3 x 3, no BLAS call nor allocation
    for x in range(3):
        for y in range(3):
            if bt:
                out[x, y] = a[x, 0] * b[y, 0] + a[x, 1] * b[y, 1] + a[x, 2] * b[y, 2]
            else:
                out[x, y] = a[x, 0] * b[0, y] + a[x, 1] * b[1, y] + a[x, 2] * b[2, y]


@nb.njit(cache=True, nogil=True)
def kernel(q, cols, rot0, axes, rev, place, s_cols, s_rot0, s_axes, s_rev, s_place, target, base_r, out):
    feet_flat = base_r.shape[0] == 0
    r = np.empty((3, 3))
    rs = np.empty((3, 3))
    sp = np.empty((3, 3))
    for i in range(q.shape[0]):
        if feet_flat:  # base rotation that puts the sole at its half-sitting orientation: target @ sole^T
            for x in range(3):
                for y in range(3):
                    rs[x, y] = 1.0 if x == y else 0.0
            chain(q[i], s_cols, s_rot0, s_axes, s_rev, rs)
            mul(rs, s_place, sp, False)
            mul(target, sp, r, True)
        else:
            r[:, :] = base_r[i]
        chain(q[i], cols, rot0, axes, rev, r)
        mul(r, place, out[i], False)
