"""The filters of the analysis without ``scipy.signal`` nor ``scipy.ndimage``: Savitzky-Golay
(``mode="interp"``), the running median of the detection (``scipy.ndimage.median_filter`` along axis 0,
``mode="nearest"``) and the 2nd-order Butterworth low-pass, run forward or backward.

Neither SciPy module is imported by ``impactlog analyze``: ``scipy.signal``'s import costs 1.1 s and
108 MB alone (`python -c 'import scipy.signal'` at load 1.2 on 2 cores), ``scipy.ndimage``'s 0.25-0.3
CPU-s (with ``scipy._lib`` and ``scipy.special``, which nothing else of the command loads), against the
3-s budget of a 10-min analysis (issue 22).
:func:`savgol_filter` follows ``scipy.signal.savgol_filter`` step by step (the same least-squares
coefficients, the same correlation, by ``numpy.convolve``, the same polynomial fits at both ends) and
agrees with it to 1e-12; :func:`median_filter` takes the same element of each window as
``scipy.ndimage.median_filter`` (rank ``size // 2``, the window's first sample ``size // 2`` before its
own), so it equals it exactly (``tests/test_analysis_windows.py``). :func:`lowpass2` runs the
Butterworth section ``scipy.signal.butter(2, ..., output="sos")`` designs, from the steady state of
the first sample (``sosfilt_zi``), as a loop over the samples: in C (``_lowpass.c``, built once into
the cache by ``impactlog._native.shared_library``; ``IMPACTLOG_KERNELS=numba`` or no C compiler: the
same loop in NumPy, vectorised over the columns, bit for bit the same). The C loop takes any length (a whole
log's joint velocities: :func:`lowpass2_columns`, block by block with the filter's state carried, so
without the whole copy); the NumPy loop is for short spans (a 10-min log with 60 blows filters 722
spans: 9.5 CPU-s in it, about 3 us a sample), and from ``LOOP_MAX`` samples without the C loop
``scipy.signal.sosfilt`` does it (imported then, when its import is small beside the work).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from impactlog._native import c_kernels_wanted, load_once, shared_library

LOOP_MAX = 20_000  # samples up to which the low-pass runs as a NumPy loop (about 3 us a sample)
MEDIAN_CHUNK = 1 << 22  # window elements partitioned at once by median_filter (32 MB of float64)


def median_filter(x: np.ndarray, size: int) -> np.ndarray:
    """``scipy.ndimage.median_filter(x, size=(size, 1), mode="nearest")`` of (n,) or (n, k) ``x``: at each
    sample the element of rank ``size // 2`` of the ``size`` samples from ``size // 2`` before it (the
    ends repeat the first and last samples), column by column; O(n size), in chunks of rows."""
    xf = np.asarray(x, dtype=np.float64)
    if size < 1:
        raise ValueError("size must be at least 1")
    n = xf.shape[0]
    x2 = xf.reshape(n, -1)
    out = np.empty_like(x2)
    if n == 0:
        return out.reshape(xf.shape)
    left = size // 2
    right = size - 1 - left
    pad = np.concatenate([np.repeat(x2[:1], left, axis=0), x2, np.repeat(x2[-1:], right, axis=0)])
    windows = np.lib.stride_tricks.sliding_window_view(pad, size, axis=0)  # (n, k, size), a view
    rows = max(1, MEDIAN_CHUNK // max(1, size * x2.shape[1]))
    for a in range(0, n, rows):
        out[a : a + rows] = np.partition(windows[a : a + rows], left, axis=-1)[..., left]
    return out.reshape(xf.shape)


def _correlate(x: np.ndarray, coeffs: np.ndarray) -> np.ndarray:
    """``scipy.ndimage.convolve1d(x, coeffs, axis=0, mode="constant")`` for an odd number of coefficients:
    ``y[i] = sum_j coeffs[j] x[i + half - j]``, zero outside ``x``."""
    n = x.shape[0]
    x2 = x.reshape(n, -1)
    y = np.empty_like(x2)
    for j in range(x2.shape[1]):  # columns, not samples
        y[:, j] = np.convolve(x2[:, j], coeffs, mode="same")
    return y.reshape(x.shape)


def savgol_coeffs(window_length: int, polyorder: int, deriv: int = 0, delta: float = 1.0) -> np.ndarray:
    """Savitzky-Golay convolution coefficients of an odd window (``scipy.signal.savgol_coeffs``)."""
    if polyorder >= window_length:
        raise ValueError("polyorder must be less than window_length.")
    if deriv > polyorder:
        return np.zeros(window_length)
    pos = window_length // 2
    x = np.arange(-pos, window_length - pos, dtype=np.float64)[::-1]
    a = x ** np.arange(polyorder + 1, dtype=np.float64).reshape(-1, 1)
    y = np.zeros(polyorder + 1)
    y[deriv] = math.factorial(deriv) / (delta**deriv)
    coeffs, *_ = np.linalg.lstsq(a, y, rcond=None)
    return np.asarray(coeffs)


def _fit_edge(
    x2: np.ndarray, w0: int, w1: int, i0: int, i1: int, polyorder: int, deriv: int, delta: float
) -> np.ndarray:
    coeffs = np.polyfit(np.arange(0, w1 - w0, dtype=np.float64), x2[w0:w1], polyorder)
    if deriv > 0:
        m = coeffs.shape[0]
        if m <= deriv:
            coeffs = np.zeros_like(coeffs[:1])
        else:
            dp = coeffs[:-deriv].copy()
            for k in range(deriv):
                dp *= np.arange(m - k - 1, deriv - k - 1, -1, dtype=np.float64).reshape(
                    (m - deriv,) + (1,) * (dp.ndim - 1)
                )
            coeffs = dp
    i = np.arange(i0 - w0, i1 - w0, dtype=np.float64).reshape(-1, 1)
    return np.asarray(np.polyval(coeffs, i) / (delta**deriv))


def savgol_filter(
    x: np.ndarray, window_length: int, polyorder: int, *, deriv: int = 0, delta: float = 1.0, axis: int = 0
) -> np.ndarray:
    """``scipy.signal.savgol_filter(x, window_length, polyorder, deriv, delta, axis=axis, mode="interp")``
    for an odd ``window_length`` and ``axis`` 0 (or a 1-D ``x``)."""
    if axis != 0:
        raise ValueError("savgol_filter here filters along axis 0")
    if window_length % 2 == 0:
        raise ValueError("window_length must be odd")
    xf = np.asarray(x, dtype=np.float64)
    n = xf.shape[0]
    if window_length > n:
        raise ValueError("If mode is 'interp', window_length must be less than or equal to the size of x.")
    coeffs = savgol_coeffs(window_length, polyorder, deriv, delta)
    y = _correlate(xf, coeffs)
    x2 = xf.reshape(n, -1)
    y2 = y.reshape(n, -1)
    half = window_length // 2
    y2[0:half] = _fit_edge(x2, 0, window_length, 0, half, polyorder, deriv, delta)
    y2[n - half : n] = _fit_edge(x2, n - window_length, n, n - half, n, polyorder, deriv, delta)
    return y


def butter2_sos(cutoff_hz: float, fs: float) -> np.ndarray:
    """(1, 6) ``[b0 b1 b2 1 a1 a2]`` of the 2nd-order Butterworth low-pass (``butter(2, cutoff, fs=fs,
    output="sos")``: bilinear transform of the analog prototype with the cut-off pre-warped)."""
    k = math.tan(math.pi * cutoff_hz / fs)
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    b0 = k * k * norm
    return np.array([[b0, 2.0 * b0, b0, 1.0, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm]])


def _zi(sos: np.ndarray) -> np.ndarray:
    """Steady-state state (2,) of one section for a unit step input (``scipy.signal.sosfilt_zi``, one section)."""
    b0, b1, b2, _, a1, a2 = sos[0]
    # lfilter_zi: solve (I - A^T-companion) zi = B for the transposed direct form II
    companion = np.array([[-a1, 1.0], [-a2, 0.0]])
    rhs = np.array([b1 - a1 * b0, b2 - a2 * b0])
    return np.asarray(np.linalg.solve(np.eye(2) - companion, rhs))


def lowpass2(x: np.ndarray, fs: float, cutoff_hz: float, *, backward: bool = False) -> np.ndarray:
    """2nd-order Butterworth low-pass along axis 0, forward (causal) or backward in time, started from
    the steady state of the first sample it meets (``sosfilt`` with ``sosfilt_zi * x[0]``); ``x`` itself
    when the cut-off is not below the Nyquist frequency."""
    if cutoff_hz <= 0 or cutoff_hz >= 0.5 * fs:
        return x
    sos = butter2_sos(cutoff_hz, fs)
    y_in = np.asarray(x, dtype=np.float64)
    y_in = y_in[::-1] if backward else y_in
    n = y_in.shape[0]
    if n == 0:
        return np.array(x, dtype=np.float64, copy=True)
    zi = _zi(sos)
    flat = y_in.reshape(n, -1)
    c_loop = _c_sos2()
    if c_loop is not None:
        src = np.ascontiguousarray(flat, dtype=np.float64)
        res = np.empty_like(src)
        z0 = np.ascontiguousarray(zi[0] * src[0])
        z1 = np.ascontiguousarray(zi[1] * src[0])
        coef = np.ascontiguousarray(sos[0, [0, 1, 2, 4, 5]], dtype=np.float64)
        ptr = ctypes.c_void_p
        c_loop(
            ptr(src.ctypes.data),
            n,
            src.shape[1],
            ptr(coef.ctypes.data),
            ptr(z0.ctypes.data),
            ptr(z1.ctypes.data),
            ptr(res.ctypes.data),
        )
        out = res.reshape(y_in.shape)
    elif n > LOOP_MAX:
        from scipy.signal import sosfilt  # a long span: its import is small beside the work

        res, _ = sosfilt(sos, flat, axis=0, zi=zi[None, :, None] * flat[0][None, None, :])
        out = res.reshape(y_in.shape)
    else:
        b0, b1, b2, _, a1, a2 = (float(v) for v in sos[0])
        z0 = zi[0] * flat[0]
        z1 = zi[1] * flat[0]
        res = np.empty_like(flat)
        for i in range(n):  # transposed direct form II, as scipy's sosfilt
            xi = flat[i]
            yi = b0 * xi + z0
            z0 = b1 * xi - a1 * yi + z1
            z1 = b2 * xi - a2 * yi
            res[i] = yi
        out = res.reshape(y_in.shape)
    return out[::-1] if backward else out


def lowpass2_blocks(
    x: np.ndarray, cols: np.ndarray, fs: float, cutoff_hz: float, *, backward: bool = False, block: int = 1 << 16
) -> Iterator[tuple[int, int, np.ndarray]]:
    """:func:`lowpass2` of the columns ``cols`` of (n, m) ``x`` (any memory order), ``block`` rows at a time:
    ``(a, b, y)`` with ``y`` the (b - a, len(cols)) C-contiguous filtered rows ``[a, b)``, in time order (from
    the last block back with ``backward``), the filter's state carried from block to block (the bits of one
    :func:`lowpass2` of the gathered columns: the C loop's; without it, that one call in one block)."""
    xs = np.asarray(x)
    c = np.asarray(cols, dtype=np.int64)
    n = xs.shape[0]
    c_loop = _c_sos2()
    if c_loop is None or n == 0 or cutoff_hz <= 0 or cutoff_hz >= 0.5 * fs:
        yield 0, n, np.ascontiguousarray(lowpass2(xs[:, c], fs, cutoff_hz, backward=backward), dtype=np.float64)
        return
    sos = butter2_sos(cutoff_hz, fs)
    zi = _zi(sos)
    coef = np.ascontiguousarray(sos[0, [0, 1, 2, 4, 5]], dtype=np.float64)
    first = np.asarray(xs[n - 1 if backward else 0, c], dtype=np.float64)
    z0 = np.ascontiguousarray(zi[0] * first)
    z1 = np.ascontiguousarray(zi[1] * first)
    ptr = ctypes.c_void_p
    starts = range(0, n, block)
    for a in reversed(starts) if backward else starts:
        b = min(a + block, n)
        src = np.ascontiguousarray(xs[a:b][::-1][:, c] if backward else xs[a:b, c], dtype=np.float64)
        res = np.empty_like(src)
        c_loop(
            ptr(src.ctypes.data),
            b - a,
            c.size,
            ptr(coef.ctypes.data),
            ptr(z0.ctypes.data),
            ptr(z1.ctypes.data),
            ptr(res.ctypes.data),
        )
        yield a, b, res[::-1] if backward else res


def lowpass2_columns(
    x: np.ndarray, cols: np.ndarray, fs: float, cutoff_hz: float, *, backward: bool = False, block: int = 1 << 16
) -> np.ndarray:
    """:func:`lowpass2` of the columns ``cols`` of (n, m) ``x`` (any memory order), as a new C-contiguous
    (n, len(cols)) array, block by block (:func:`lowpass2_blocks`: the same bits as one call)."""
    c = np.asarray(cols, dtype=np.int64)
    out = np.empty((np.asarray(x).shape[0], c.size))
    for a, b, y in lowpass2_blocks(x, c, fs, cutoff_hz, backward=backward, block=block):
        out[a:b] = y
    return out


_SOS2_SOURCE = Path(__file__).with_name("_lowpass.c")


def _c_sos2() -> Any:
    """The C section loop ``il_sos2`` (built and loaded once a process), or None: no working C compiler
    here, or ``IMPACTLOG_KERNELS=numba`` (the NumPy loop then, as for the pose loops' numba route)."""
    return load_once("lowpass", _load_sos2) if c_kernels_wanted() else None


def _load_sos2() -> Any:
    lib = shared_library(_SOS2_SOURCE, "kernels")
    if lib is None:
        return None
    fn = lib.il_sos2
    i64, ptr = ctypes.c_int64, ctypes.c_void_p
    fn.argtypes, fn.restype = [ptr, i64, i64, ptr, ptr, ptr, ptr], None
    return fn
