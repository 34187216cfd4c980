"""The scene-rate rule: the 3-D scene (and what is computed from the motion) at most at a rate.

Faster logs are shown at exact samples (no resampling) picked by time: the sample nearest each
multiple of the scene period, so a clock whose stamps jitter around 1 kHz still gets a 200 Hz scene
(a stride chosen from the median step gave every 6th sample, 166.7 Hz, once the median step was a hair
under 1 ms). On an exact clock that is every k-th sample, as a stride. The logged signals are plotted at
their full rate.
"""

from __future__ import annotations

import math

import numpy as np

from impactlog import names
from impactlog.errors import ViewerError

SCENE_RATE_HZ = 200.0
"""Default highest rate of the 3-D scene [Hz] (hrpsys' control rate; 1 kHz logs: every 5th sample)."""


CLOCK_TOLERANCE = 1e-3
"""Relative rate error taken as clock jitter or drift when counting steps per scene period (1000 ppm:
a 1 kHz log whose median step is 999,936 ns is 5 steps per 200 Hz period, not 6)."""


SceneClock = tuple[int, float]
"""``(origin_ns, step_ns)`` of a signal's whole clock: its first sample and its median step. A windowed
conversion (``impactlog.stream.windows``) passes the first window's to every window, so that each window
picks the samples the whole log would (the scene marks stay multiples of one period from one origin)."""


def scene_step(t_ns: np.ndarray, max_rate_hz: float | None, *, step_ns: float | None = None) -> int:
    """Whole median sample steps per period of ``max_rate_hz`` for a signal sampled at ``t_ns`` (1: every
    sample); a rate within ``CLOCK_TOLERANCE`` above a multiple of ``max_rate_hz`` counts as that multiple.
    ``step_ns``: the median step, if known (else taken from ``t_ns``)."""
    if max_rate_hz is None or (step_ns is None and t_ns.shape[0] < 3):
        return 1
    h = float(np.median(np.diff(t_ns))) if step_ns is None else float(step_ns)
    rate = names.NS_PER_S / h
    return max(1, int(np.ceil(rate / max_rate_hz / (1.0 + CLOCK_TOLERANCE))))


def scene_clock(t_ns: np.ndarray) -> SceneClock | None:
    """The ``SceneClock`` of samples ``t_ns`` (None for fewer than 3)."""
    if t_ns.shape[0] < 3:
        return None
    return int(t_ns[0]), float(np.median(np.diff(t_ns)))


def scene_samples(
    t_ns: np.ndarray, max_rate_hz: float | None, *, clock: SceneClock | None = None
) -> slice | np.ndarray:
    """The samples of a signal sampled at ``t_ns`` that the scene shows at most at ``max_rate_hz``, picked by
    time: for each multiple of the period (``scene_step`` median steps, and no less than 1/``max_rate_hz``)
    from the first sample, the first sample at or after it less half a median step (the nearest one, so
    jitter never pushes the pick to the next sample). A numpy index: ``slice(i0, None, k)`` when that is
    every k-th sample (exact clocks: views, as a stride always was), else the sorted sample indices.

    ``clock``: the origin and median step of the signal's whole clock when ``t_ns`` is a stretch of it (a
    window): the marks are then the whole clock's, and a mark whose pick may lie before ``t_ns[0]`` is
    left out (a window's margin, never sent), so a window picks exactly the whole clock's samples.
    """
    n = t_ns.shape[0]
    if max_rate_hz is None or n == 0:
        return slice(None)
    if clock is None:
        if n < 3:
            return slice(None)
        t0, h = int(t_ns[0]), float(np.median(np.diff(t_ns)))
    else:
        t0, h = int(clock[0]), float(clock[1])
    k = scene_step(t_ns, max_rate_hz, step_ns=h)
    if k == 1:
        return slice(None)
    period = max(k * h, names.NS_PER_S / max_rate_hz)
    first = 0
    if clock is not None and int(t_ns[0]) > t0:  # a later stretch: marks from the first after t_ns[0]
        first = max(0, int((int(t_ns[0]) - (t0 - 0.5 * h)) // period))
    last = int((int(t_ns[-1]) - (t0 - 0.5 * h)) // period)  # every mark up to the last sample
    marks = np.arange(first, last + 1, dtype=np.float64) * period + (t0 - 0.5 * h)
    ceil = np.ceil(marks).astype(np.int64)
    if clock is not None and int(t_ns[0]) > t0:
        ceil = ceil[ceil >= t_ns[0]]  # a mark before it: its pick could be a sample before this stretch
    idx = np.searchsorted(t_ns, ceil, side="left")
    idx = np.unique(idx[idx < n])
    if idx.shape[0] == 0:
        return idx
    i0 = int(idx[0])
    stride = np.arange(i0, n, k)
    if idx.shape == stride.shape and np.array_equal(idx, stride):
        return slice(None, None, k) if i0 == 0 else slice(i0, None, k)
    return idx


def scene_rate_hz(requested_hz: float | None) -> float | None:
    """``stream_trials``' ``scene_rate_hz`` from a requested rate (``--scene-rate HZ``): None (not
    given) = the default ``SCENE_RATE_HZ``, 0 = every sample (None).

    Raises:
        ViewerError: a negative or non-finite rate.
    """
    if requested_hz is None:
        return SCENE_RATE_HZ
    if not (requested_hz >= 0 and math.isfinite(requested_hz)):
        raise ViewerError(f"--scene-rate must be a rate in Hz >= 0 (0 = every sample), found {requested_hz}")
    return None if requested_hz == 0 else float(requested_hz)
