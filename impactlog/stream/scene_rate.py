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


def scene_step(t_ns: np.ndarray, max_rate_hz: float | None) -> int:
    """Whole median sample steps per period of ``max_rate_hz`` for a signal sampled at ``t_ns`` (1: every
    sample); a rate within ``CLOCK_TOLERANCE`` above a multiple of ``max_rate_hz`` counts as that multiple."""
    if max_rate_hz is None or t_ns.shape[0] < 3:
        return 1
    rate = names.NS_PER_S / float(np.median(np.diff(t_ns)))
    return max(1, int(np.ceil(rate / max_rate_hz / (1.0 + CLOCK_TOLERANCE))))


def scene_samples(t_ns: np.ndarray, max_rate_hz: float | None) -> slice | np.ndarray:
    """The samples of a signal sampled at ``t_ns`` that the scene shows at most at ``max_rate_hz``, picked by
    time: for each multiple of the period (``scene_step`` median steps, and no less than 1/``max_rate_hz``)
    from the first sample, the first sample at or after it less half a median step (the nearest one, so
    jitter never pushes the pick to the next sample). A numpy index: ``slice(None, None, k)`` when that is
    every k-th sample (exact clocks: views, as a stride always was), else the sorted sample indices."""
    n = t_ns.shape[0]
    k = scene_step(t_ns, max_rate_hz)
    if k == 1 or max_rate_hz is None:
        return slice(None)
    h = float(np.median(np.diff(t_ns)))
    period = max(k * h, names.NS_PER_S / max_rate_hz)
    t0 = int(t_ns[0])
    marks = np.arange(int((int(t_ns[-1]) - t0) // period) + 1, dtype=np.float64) * period + (t0 - 0.5 * h)
    idx = np.searchsorted(t_ns, np.ceil(marks).astype(np.int64), side="left")
    idx = np.unique(idx[idx < n])
    stride = np.arange(0, n, k)
    if idx.shape == stride.shape and np.array_equal(idx, stride):
        return slice(None, None, k)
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
