"""Time derivatives of sampled signals, and the zero-phase low-pass that may precede them.

``differentiate`` (second-order central differences over the samples' own times) and ``lowpass`` (a
zero-phase 4th-order Butterworth, scipy's ``filtfilt`` computed with numpy FFTs) work along axis 0 of
any (n, ...) array; the kinematics and dynamics take the derivatives of a trial's motion with them.
"""

from __future__ import annotations

import numpy as np

from impactlog.errors import ModelError


def _check_times(t: np.ndarray, n: int, what: str) -> None:
    """A ModelError naming ``what`` (the caller) unless ``t`` holds >= 3 increasing times, one per sample."""
    if len(t) < 3 or n != len(t):
        raise ModelError(f"{what}: need >= 3 samples with one time each; found {len(t)} times, {n} samples")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ModelError(f"{what}: times must increase strictly; sample {int(np.argmin(dt)) + 1} does not")


def _butter_lowpass(order: int, wn: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Digital Butterworth low-pass (as ``scipy.signal.butter(order, wn)``: analog prototype, pre-warped,
    bilinear transform; ``wn`` = cutoff / Nyquist): poles, gain (zeros all at -1), and ``(b, a)``."""
    k = np.arange(1, order + 1)
    proto = np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))  # left half-plane unit circle
    warped = 4.0 * np.tan(np.pi * wn / 2.0)  # scipy's fs = 2 convention: 2 fs tan(pi wn / fs)
    pa = warped * proto
    gain = warped**order
    poles = (4.0 + pa) / (4.0 - pa)
    gain = gain / np.real(np.prod(4.0 - pa))
    b = gain * np.real(np.poly(-np.ones(order)))
    a = np.real(np.poly(poles))
    return poles, float(gain), b, a


def _fast_len(n: int) -> int:
    """The smallest 2^i 3^j 5^k >= n (a length numpy's FFT handles fast)."""
    best = 1 << max(0, (n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35 << max(0, (-(-n // p35) - 1).bit_length())
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


def _iir_from_rest(poles: np.ndarray, gain: float, x: np.ndarray, settle: int) -> np.ndarray:
    """``lfilter(b, a, x, zi=lfilter_zi(b, a) * x[:, 0])`` of the Butterworth ``poles``/``gain`` along the
    last axis of (m, n) ``x``: the filter at steady state on the first sample, i.e. fed ``settle`` copies
    of it first (``settle`` samples bring the impulse response below 1e-17). One FFT product: the
    response on a grid longer than the input plus its settling, so nothing wraps around; evaluated as
    products over the poles (the polynomial form loses digits at low cutoffs)."""
    m, n = x.shape
    size = _fast_len(n + 2 * settle)
    ext = np.empty((m, settle + n))
    ext[:, :settle] = x[:, :1]
    ext[:, settle:] = x
    zinv = np.exp(-2j * np.pi * np.arange(size // 2 + 1) / size)
    h = np.full(zinv.shape, gain, dtype=complex)
    for p in poles:  # H = gain prod (1 + z^-1) / (1 - p z^-1)
        h *= (1.0 + zinv) / (1.0 - p * zinv)
    return np.fft.irfft(np.fft.rfft(ext, n=size, axis=-1) * h, n=size, axis=-1)[:, settle : settle + n]


def lowpass(t_s: np.ndarray, x: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass of samples ``x`` (n, ...) along axis 0.

    The same result as ``scipy.signal.filtfilt(*butter(4, cutoff / nyquist), x, padlen=...)`` (odd
    extension over three cutoff periods, each pass started at steady state; equal within 1e-12 of the
    signal's range), computed with numpy FFTs (no scipy.signal: its import alone takes 0.7 s). The first
    and last ~2 / cutoff_hz seconds carry edge transients. Needs uniform sampling (within 1 %).

    Raises:
        ModelError: non-uniform times, cutoff not below the Nyquist frequency.
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(x, dtype=float)
    _check_times(t, len(y), "lowpass")
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 0.01 * h:
        raise ModelError("lowpass: a cutoff needs uniform sampling (within 1 %); resample first")
    nyq = 0.5 / h
    if not 0 < cutoff_hz < nyq:
        raise ModelError(f"lowpass: cutoff {cutoff_hz} Hz must be in (0, {nyq:g}) Hz (Nyquist)")
    poles, gain, b, a = _butter_lowpass(4, cutoff_hz / nyq)
    radius = float(np.max(np.abs(poles)))
    pad = min(len(y) - 1, max(3 * max(len(a), len(b)), int(round(3.0 / (cutoff_hz * h)))))
    settle = int(np.ceil(np.log(1e-17) / np.log(radius) * 1.5)) + 64 if radius > 0 else 64
    flat = y.reshape(len(y), -1).T  # (m, n): filter along rows
    if pad > 0:  # odd extension, as filtfilt's padtype="odd"
        flat = np.concatenate(
            [2 * flat[:, :1] - flat[:, pad:0:-1], flat, 2 * flat[:, -1:] - flat[:, -2 : -pad - 2 : -1]], axis=1
        )
    fwd = _iir_from_rest(poles, gain, flat, settle)
    out = _iir_from_rest(poles, gain, fwd[:, ::-1], settle)[:, ::-1]
    if pad > 0:
        out = out[:, pad:-pad]
    return np.ascontiguousarray(out.T).reshape(y.shape)


def differentiate(t_s: np.ndarray, x: np.ndarray, *, cutoff_hz: float | None = None, order: int = 1) -> np.ndarray:
    """Time derivative of samples ``x`` (n, ...) at times ``t_s`` (n,) [s], along axis 0.

    Second-order central differences (``np.gradient``, exact for quadratics, non-uniform times allowed),
    one-sided second order at the ends. With ``cutoff_hz`` the samples are first low-pass filtered
    (:func:`lowpass`: zero-phase 4th-order Butterworth; uniform sampling needed; the first and last
    ~2 / cutoff_hz seconds carry edge transients). ``order`` 2 gives the second derivative (differences
    applied twice).

    Raises:
        ModelError: fewer than 3 samples, times not increasing, non-uniform times with a cutoff.
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(x, dtype=float)
    _check_times(t, len(y), "differentiate")
    if cutoff_hz is not None:
        y = lowpass(t, y, cutoff_hz)
    for _ in range(order):
        y = np.gradient(y, t, axis=0, edge_order=2)
    return y
