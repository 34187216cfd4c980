"""The scene-rate rule: the 3-D scene (and what is computed from the motion) at most at a rate.

Faster logs are shown at every k-th sample (exact samples, no resampling); the logged signals are
plotted at their full rate.
"""

from __future__ import annotations

import math

import numpy as np

from impactlog import names
from impactlog.errors import ViewerError

SCENE_RATE_HZ = 200.0
"""Default highest rate of the 3-D scene [Hz] (hrpsys' control rate; 1 kHz logs: every 5th sample)."""


def scene_step(t_ns: np.ndarray, max_rate_hz: float | None) -> int:
    """Sample step that keeps a signal sampled at ``t_ns`` at or under ``max_rate_hz`` (1: every sample)."""
    if max_rate_hz is None or t_ns.shape[0] < 3:
        return 1
    rate = names.NS_PER_S / float(np.median(np.diff(t_ns)))
    return max(1, int(np.ceil(rate / max_rate_hz - 1e-9)))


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
