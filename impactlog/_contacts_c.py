"""The pose loops of :mod:`impactlog._contacts_kernel` from C (``_contacts_kernel.c``, built once into
the cache by :func:`impactlog._native.shared_library`, loaded with ``ctypes``), with the same calls.

The same arithmetic operation for operation as the numba loops (``tests/test_analysis_filters.py``:
bit for bit, and against Pinocchio), without numba's cost: importing numba and loading its cached
loops took 0.8 CPU-s of every long analysis (0.3 import, 0.5 the first dispatch, which imports
``scipy.linalg``), and the first run after an install or an edit compiled them for 9-15 CPU-s; the C
file builds in about 0.3 CPU-s once. :func:`kernel` is None without a working C compiler (the callers
then take the numba loops) or with ``IMPACTLOG_KERNELS=numba`` (for benchmarks and tests).
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from impactlog._native import c_kernels_wanted, load_once, shared_library

JOINT = 20  # doubles per joint in a packed chain (see _contacts_kernel.c)
_SOURCE = Path(__file__).with_name("_contacts_kernel.c")


def pack_chain(cols, rot0, axes, rev, trans, aligned, place_r=None, place_p=None) -> np.ndarray:  # noqa: ANN001
    """``kinematics.ChainArrays``' arrays as the C loops take them: JOINT doubles a joint, then the placement."""
    k = len(cols)
    out = np.zeros(k * JOINT + 12)
    j = out[: k * JOINT].reshape(k, JOINT)
    j[:, 0] = cols
    j[:, 1] = rev
    j[:, 2:5] = aligned
    j[:, 5:8] = axes
    j[:, 8:11] = trans
    j[:, 11:20] = np.asarray(rot0, dtype=np.float64).reshape(k, 9)
    if place_r is not None:
        out[k * JOINT : k * JOINT + 9] = np.asarray(place_r, dtype=np.float64).reshape(9)
    if place_p is not None:
        out[k * JOINT + 9 :] = place_p
    return out


def _q(q: np.ndarray) -> tuple[int, int, int]:
    """Pointer and row / column strides (in doubles) of a float64 (n, nj) array in any memory order."""
    if q.dtype != np.float64 or q.ndim != 2 or q.strides[0] % 8 or q.strides[1] % 8:
        raise ValueError("q: expected a float64 (n, nj) array")
    return q.ctypes.data, q.strides[0] // 8, q.strides[1] // 8


def _out(a: np.ndarray) -> int:
    if a.dtype != np.float64 or not a.flags.c_contiguous:
        raise ValueError("output: expected a C-contiguous float64 array")
    return a.ctypes.data


def _load() -> Any:
    lib = shared_library(_SOURCE, "kernels")
    if lib is None:
        return None
    i64, ptr = ctypes.c_int64, ctypes.c_void_p
    for name, args in {
        "il_poses": [ptr, i64, i64, i64, ptr, i64, ptr],
        "il_relative": [ptr, i64, i64, i64, ptr, i64, ptr, i64, ptr, ptr, ptr],
        "il_bases": [ptr, i64, i64, i64, ptr, i64, ptr, ptr],
        "il_rotations": [ptr, i64, i64, i64, ptr, i64, ptr, i64, ptr, ptr, ptr],
        "il_velocities": [ptr, i64, i64, i64, ptr, i64, ptr, i64, ptr, ptr, i64, ptr, i64, i64, ptr, ptr],
    }.items():
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = args, None

    def poses(q, cols, rot0, axes, rev, trans, aligned, place_r, place_p, out):  # noqa: ANN001, ANN202
        c = pack_chain(cols, rot0, axes, rev, trans, aligned, place_r, place_p)
        lib.il_poses(*_q(q), len(q), c.ctypes.data, len(cols), _out(out))

    def relative(q, ca, ra, xa, va, ta, la, pra, ppa, cb, rb, xb, vb, tb, lb, prb, ppb, dp, d22, turn_cos):  # noqa: ANN001, ANN202
        a = pack_chain(ca, ra, xa, va, ta, la, pra, ppa)
        b = pack_chain(cb, rb, xb, vb, tb, lb, prb, ppb)
        if len(turn_cos) != max(0, len(q) - 1) or len(dp) != len(q) or len(d22) != len(q):
            raise ValueError("relative: dp (n, 3), d22 (n,), turn_cos (n - 1,) for n rows of q")
        lib.il_relative(
            *_q(q), len(q), a.ctypes.data, len(ca), b.ctypes.data, len(cb), _out(dp), _out(d22), _out(turn_cos)
        )

    def bases(q, cols, rot0, axes, rev, trans, aligned, place_r, place_p, world, out):  # noqa: ANN001, ANN202
        c = pack_chain(cols, rot0, axes, rev, trans, aligned, place_r, place_p)
        w = np.ascontiguousarray(world, dtype=np.float64)
        lib.il_bases(*_q(q), len(q), c.ctypes.data, len(cols), w.ctypes.data, _out(out))

    def rotations(q, cols, rot0, axes, rev, trans, aligned, place_r, s_chain, s_place_r, target, base_r, out):  # noqa: ANN001, ANN202
        c = pack_chain(cols, rot0, axes, rev, trans, aligned, place_r)
        s = pack_chain(*s_chain, s_place_r)
        t = np.ascontiguousarray(target, dtype=np.float64)
        br = None
        if base_r.shape[0]:
            br = np.ascontiguousarray(base_r, dtype=np.float64)
            if br.shape != (len(q), 3, 3):
                raise ValueError("rotations: base_r (n, 3, 3) for n rows of q, or empty (feet flat)")
        lib.il_rotations(
            *_q(q),
            len(q),
            c.ctypes.data,
            len(cols),
            s.ctypes.data,
            len(s_chain[0]),
            t.ctypes.data,
            None if br is None else br.ctypes.data,
            _out(out),
        )

    def velocities(q, chain, sole, base, dqs, base_twists, outs):  # noqa: ANN001, ANN202
        """``outs[s]`` (n, 6): the frame's (``chain``, a ChainArrays) world velocity for the joint velocities
        ``dqs[s]`` (n, nj, all of one memory layout). ``sole`` = (ChainArrays, world orientation (3, 3)):
        feet flat on that sole; else on the base poses ``base`` (n, 7) with ``base_twists`` (one (n, 6)
        per set, or None: the base still)."""
        n, m = len(q), len(dqs)
        if len(outs) != m or (base_twists is not None and len(base_twists) != m):
            raise ValueError("velocities: one output (and base twist) per joint-velocity set")
        strides = {_q(d)[1:] for d in dqs}
        if len(strides) != 1 or any(d.shape != q.shape for d in dqs):
            raise ValueError("velocities: every dq (n, nj) like q, all of one memory layout")
        (drs, dcs) = strides.pop()
        if any(o.shape != (n, 6) for o in outs):
            raise ValueError("velocities: outputs (n, 6)")
        keep = []  # the arrays the pointers point into, alive until the call returns
        s = target = b = twists = None
        if sole is not None:
            s = pack_chain(*sole[0])
            target = np.ascontiguousarray(sole[1], dtype=np.float64)
            if target.shape != (3, 3):
                raise ValueError("velocities: the sole's world orientation (3, 3)")
        else:
            b = np.ascontiguousarray(base, dtype=np.float64)
            if b.shape != (n, 7):
                raise ValueError("velocities: base (n, 7) for n rows of q")
            if base_twists is not None:
                keep = [np.ascontiguousarray(t, dtype=np.float64) for t in base_twists]
                if any(t.shape != (n, 6) for t in keep):
                    raise ValueError("velocities: base twists (n, 6)")
                twists = (ctypes.c_void_p * m)(*[t.ctypes.data for t in keep])
        c = pack_chain(*chain)
        lib.il_velocities(
            *_q(q),
            n,
            c.ctypes.data,
            len(chain.cols),
            None if s is None else s.ctypes.data,
            0 if sole is None else len(sole[0].cols),
            None if target is None else target.ctypes.data,
            None if b is None else b.ctypes.data,
            m,
            (ctypes.c_void_p * m)(*[d.ctypes.data for d in dqs]),
            drs,
            dcs,
            twists,
            (ctypes.c_void_p * m)(*[_out(o) for o in outs]),
        )

    return SimpleNamespace(
        name="c", poses=poses, relative=relative, bases=bases, rotations=rotations, velocities=velocities
    )


def kernel() -> Any:
    """The C loops (built on first use), None without a working C compiler or with ``IMPACTLOG_KERNELS=numba``."""
    return load_once("contacts", _load) if c_kernels_wanted() else None
